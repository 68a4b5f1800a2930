// The images' tone curve against the tags' edge profiles (encoding_check.h).
//
// Per refined side, profiles perpendicular to it are sampled bilinearly in
// each candidate's linear image over [-1.5 w, 1.5 w] (w half a border cell,
// as refinement's window). Per profile and curve:
//  - oriented dark -> bright (the ends compared);
//  - the area edge e: on a window [e - w, e + w] re-centred on the previous
//    estimate (three rounds, whole samples), with the plateaus read at the
//    window ends, e = centre + w - integral(f) (refine.cpp's estimate);
//  - the crossing c of f = 1/2 nearest to e, interpolated between samples;
//  - A = c - e.
// A profile's A is phase-dependent at the 0.01 px level (bilinear samples of
// a pixel-filtered edge), so per side the median over its profiles is taken
// and sides (whose phases differ) are pooled by a trimmed mean.
#include "lfsim/calib/internal/encoding_check.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"

namespace lfsim::calib {

namespace fs = std::filesystem;

const char* tone_curve_name(ToneCurve c) {
  switch (c) {
    case ToneCurve::kSrgb: return "srgb";
    case ToneCurve::kLinear: return "linear";
    case ToneCurve::kGamma22: return "gamma2.2";
  }
  return "?";
}

CodeImage codes_of(const cv::Mat& m, const fs::path& path) {
  check_decoded_image(m, path);
  const int ch = m.channels();
  CodeImage out;
  out.width = m.cols;
  out.height = m.rows;
  out.channels = ch == 1 ? 1 : 3;
  out.bits = m.depth() == CV_8U ? 8 : 16;
  out.codes.resize(static_cast<std::size_t>(out.width) * out.height * out.channels);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x)
      for (int c = 0; c < out.channels; ++c) {
        const int src = ch == 1 ? 0 : 2 - c;  // OpenCV stores BGR(A)
        const int code = out.bits == 8 ? m.ptr<std::uint8_t>(y)[x * ch + src] : m.ptr<std::uint16_t>(y)[x * ch + src];
        out.codes[(static_cast<std::size_t>(y) * out.width + x) * out.channels + c] = static_cast<std::uint16_t>(code);
      }
  return out;
}

CodeImage load_codes(const fs::path& path) { return codes_of(read_dataset_image(path), path); }

namespace {
double curve_value(ToneCurve c, double v) {
  switch (c) {
    case ToneCurve::kSrgb: return srgb_to_linear(v);
    case ToneCurve::kLinear: return v;
    case ToneCurve::kGamma22: return std::pow(v, 2.2);
  }
  return v;
}
}  // namespace

std::vector<float> linearise(const CodeImage& im, ToneCurve curve) {
  const double code_max = std::ldexp(1.0, im.bits) - 1.0;
  std::vector<float> lut(static_cast<std::size_t>(code_max) + 1);
  for (std::size_t c = 0; c < lut.size(); ++c) lut[c] = static_cast<float>(curve_value(curve, c / code_max));
  const std::size_t n = static_cast<std::size_t>(im.width) * im.height;
  std::vector<float> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (im.channels == 1) {
      out[i] = lut[im.codes[i]];
    } else {
      const std::uint16_t* p = &im.codes[i * 3];
      out[i] = static_cast<float>(0.2126 * lut[p[0]] + 0.7152 * lut[p[1]] + 0.0722 * lut[p[2]]);
    }
  }
  return out;
}

namespace {

constexpr double kStep = 0.25;  // px between samples along a profile, as refinement
constexpr int kEnd = 2;         // samples averaged for a plateau level at each window end

bool sample(const std::vector<float>& im, int width, int height, const Vec2& p, double* v) {
  const double x = p.x(), y = p.y();
  if (!(x >= 0 && y >= 0 && x < width - 1 && y < height - 1)) return false;
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double fx = x - x0, fy = y - y0;
  const float* r0 = &im[static_cast<std::size_t>(y0) * width + x0];
  const float* r1 = r0 + width;
  *v = (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
  return true;
}

// Width (px) across side k of the border cells on either side of it, the
// smallest at three points along it; 1/8 of the quad (tag36h11's border,
// the narrowest of the families), through the quad's homography.
double border_cell_px(const std::array<Vec2, 4>& q, int k) {
  const cv::Point2f unit[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  cv::Point2f quad[4];
  for (int i = 0; i < 4; ++i) quad[i] = cv::Point2f(static_cast<float>(q[i].x()), static_cast<float>(q[i].y()));
  Mat3 H;
  cv::cv2eigen(cv::getPerspectiveTransform(unit, quad), H);
  if (!H.allFinite()) return 0;
  static const double u[4] = {0, 1, 1, 0}, v[4] = {0, 0, 1, 1};
  const Vec2 a(u[k], v[k]), b(u[(k + 1) % 4], v[(k + 1) % 4]);
  const Vec2 along = b - a, inward(-along.y(), along.x());
  auto to_px = [&](const Vec2& s) -> std::optional<Vec2> {
    const Vec3 h = H * Vec3(s.x(), s.y(), 1.0);
    if (!(std::abs(h.z()) > 1e-12)) return std::nullopt;
    return Vec2(h.x() / h.z(), h.y() / h.z());
  };
  const Vec2 tangent = (q[(k + 1) % 4] - q[k]).normalized();
  double cell = 1e300;
  for (double t : {0.2, 0.5, 0.8}) {
    const Vec2 s = a + t * along;
    const auto c = to_px(s), in = to_px(s + inward / 8.0), out = to_px(s - inward / 8.0);
    if (!c || !in || !out) return 0;
    auto across = [&](const Vec2& d) { return std::abs(tangent.x() * d.y() - tangent.y() * d.x()); };
    cell = std::min({cell, across(*in - *c), across(*out - *c)});
  }
  return cell;
}

// A of one oriented profile v (dark -> bright; samples at s_j = (j - mid)
// kStep), window half-width nw samples, re-centring by at most `slack`
// samples. False: no usable edge (faint, no crossing, ends off the window).
bool profile_asymmetry(const std::vector<double>& v, int nw, int slack, double* A) {
  const int mid = static_cast<int>(v.size()) / 2;
  int shift = 0;
  double e = 0, dark = 0, bright = 0;
  for (int round = 0; round < 3; ++round) {
    const int lo = mid + shift - nw, hi = mid + shift + nw;
    dark = bright = 0;
    for (int i = 0; i < kEnd; ++i) dark += v[lo + i], bright += v[hi - i];
    dark /= kEnd;
    bright /= kEnd;
    const double contrast = bright - dark;
    if (!(contrast > 0.05 * std::max(std::abs(bright), 1e-6))) return false;
    double area = 0;
    for (int j = lo; j < hi; ++j) area += 0.5 * (v[j] + v[j + 1]);
    area = (area * kStep - 2 * nw * kStep * dark) / contrast;
    e = shift * kStep + nw * kStep - area;
    const int next = std::clamp(static_cast<int>(std::lround(e / kStep)), -slack, slack);
    if (next == shift && round > 0) break;
    shift = next;
  }
  const int lo = mid + shift - nw, hi = mid + shift + nw;
  const double half = 0.5 * (dark + bright);
  double best = NAN;
  for (int j = lo; j < hi; ++j) {
    if (!(v[j] <= half && v[j + 1] > half)) continue;
    const double c = (j - mid + (half - v[j]) / (v[j + 1] - v[j])) * kStep;
    if (std::isnan(best) || std::abs(c - e) < std::abs(best - e)) best = c;
  }
  if (std::isnan(best) || !(std::abs(e - shift * kStep) < nw * kStep - 0.5)) return false;
  *A = best - e;
  return true;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// 20 % trimmed mean and its standard error (1.4826 MAD / sqrt(n), times the
// trimmed mean's efficiency loss against the mean for normal data, 1.06).
void pool(std::vector<double> v, double* mean, double* se) {
  std::sort(v.begin(), v.end());
  const std::size_t cut = v.size() / 5;
  double s = 0;
  for (std::size_t i = cut; i < v.size() - cut; ++i) s += v[i];
  *mean = s / static_cast<double>(v.size() - 2 * cut);
  const double med = median(v);
  std::vector<double> dev(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) dev[i] = std::abs(v[i] - med);
  *se = 1.06 * 1.4826 * median(dev) / std::sqrt(static_cast<double>(v.size()));
}

std::string fmt(const char* f, double a, double b) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, a, b);
  return buf;
}

}  // namespace

std::array<std::vector<double>, 3> side_asymmetries(const std::array<std::vector<float>, 3>& linear, int width,
                                                    int height, const std::array<Vec2, 4>& corners,
                                                    const EncodingCheckOptions& o) {
  std::array<std::vector<double>, 3> out;
  for (int k = 0; k < 4; ++k) {
    const Vec2 a = corners[k], b = corners[(k + 1) % 4];
    const double len = (b - a).norm();
    if (!(len >= o.min_side_px)) continue;
    const double w = std::floor(std::min(0.5 * border_cell_px(corners, k), 3.0) / kStep + 1e-9) * kStep;
    if (!(w >= 1.25)) continue;
    const int nw = static_cast<int>(std::lround(w / kStep));
    const int slack = std::max(1, nw / 2);
    const int nb = 2 * (nw + slack) + 1, mid = nb / 2;
    const double reach = (mid + 0.5) * kStep;
    const Vec2 tangent = (b - a) / len, normal(-tangent.y(), tangent.x());
    // The edge spread function from the pixels themselves (the slanted-edge
    // method): each pixel centre near the middle 60 % of the side, binned by
    // its distance across the line. A side slanted against the pixel grid
    // fills every bin; one within a few degrees of a row or column does not
    // and is skipped (bilinear profiles there mix the tone curve with the
    // edge's phase).
    std::array<std::vector<double>, 3> sum;
    for (auto& s : sum) s.assign(static_cast<std::size_t>(nb), 0.0);
    std::vector<int> count(static_cast<std::size_t>(nb), 0);
    const Vec2 p0 = a + 0.2 * (b - a), p1 = a + 0.8 * (b - a);
    const int x0 = static_cast<int>(std::floor(std::min(p0.x(), p1.x()) - reach - 1));
    const int x1 = static_cast<int>(std::ceil(std::max(p0.x(), p1.x()) + reach + 1));
    const int y0 = static_cast<int>(std::floor(std::min(p0.y(), p1.y()) - reach - 1));
    const int y1 = static_cast<int>(std::ceil(std::max(p0.y(), p1.y()) + reach + 1));
    if (x0 < 0 || y0 < 0 || x1 >= width || y1 >= height) continue;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const Vec2 q = Vec2(x, y) - a;
        const double t = tangent.dot(q) / len, d = normal.dot(q);
        if (t < 0.2 || t > 0.8 || !(std::abs(d) < reach)) continue;
        const int bin = mid + static_cast<int>(std::lround(d / kStep));
        if (bin < 0 || bin >= nb) continue;
        const std::size_t i = static_cast<std::size_t>(y) * width + x;
        for (std::size_t c = 0; c < 3; ++c) sum[c][static_cast<std::size_t>(bin)] += linear[c][i];
        ++count[static_cast<std::size_t>(bin)];
      }
    int filled = 0;
    for (int n : count) filled += n > 0;
    if (filled < nb - 1 || count[0] == 0 || count[nb - 1] == 0) continue;
    std::array<double, 3> A;
    bool ok = true;
    for (std::size_t c = 0; c < 3 && ok; ++c) {
      std::vector<double> v(static_cast<std::size_t>(nb));
      for (int j = 0; j < nb; ++j) v[j] = count[j] > 0 ? sum[c][j] / count[j] : NAN;
      for (int j = 1; j + 1 < nb; ++j)
        if (std::isnan(v[j])) v[j] = 0.5 * (v[j - 1] + v[j + 1]);
      if (v[nb - 1] < v[0]) std::reverse(v.begin(), v.end());  // dark -> bright (every curve increases)
      ok = profile_asymmetry(v, nw, slack, &A[c]);
    }
    if (!ok) continue;
    for (std::size_t c = 0; c < 3; ++c) out[c].push_back(A[c]);
  }
  return out;
}

namespace {

// Homography from tag-plane cell coordinates (X right, Y down the printed
// pattern, origin at its centre; the detected quad spans +-width_at_border / 2)
// to pixels, through the four detected corners (tag_corners order).
std::optional<Mat3> cells_to_px(const std::array<Vec2, 4>& px, double half) {
  const cv::Point2f cells[4] = {{static_cast<float>(-half), static_cast<float>(half)},
                                {static_cast<float>(half), static_cast<float>(half)},
                                {static_cast<float>(half), static_cast<float>(-half)},
                                {static_cast<float>(-half), static_cast<float>(-half)}};
  cv::Point2f quad[4];
  for (int k = 0; k < 4; ++k) quad[k] = cv::Point2f(static_cast<float>(px[k].x()), static_cast<float>(px[k].y()));
  Mat3 H;
  cv::cv2eigen(cv::getPerspectiveTransform(cells, quad), H);
  if (!H.allFinite() || H.topRows<2>().isZero(0)) return std::nullopt;
  return H;
}
std::optional<Vec2> apply(const Mat3& H, const Vec2& X) {
  const Vec3 h = H * Vec3(X.x(), X.y(), 1.0);
  if (!(std::abs(h.z()) > 1e-12)) return std::nullopt;
  return Vec2(h.x() / h.z(), h.y() / h.z());
}

// The quad with side k (corner k to k + 1) moved outward by 1 px.
std::array<Vec2, 4> moved_side(const std::array<Vec2, 4>& c, int k) {
  Vec2 centre = Vec2::Zero();
  for (const Vec2& q : c) centre += 0.25 * q;
  const Vec2 d = (c[(k + 1) % 4] - c[k]).normalized();
  Vec2 n(-d.y(), d.x());
  if (n.dot(c[k] - centre) < 0) n = -n;
  std::array<Vec2, 4> out = c;
  // Corners k and k + 1 slide along their other sides until the moved line.
  for (int j : {k, (k + 1) % 4}) {
    const int other = j == k ? (k + 3) % 4 : (k + 2) % 4;  // the corner across the neighbouring side
    const Vec2 along = c[j] - c[other];
    const double dn = along.dot(n);
    if (std::abs(dn) > 1e-9 * along.norm()) out[j] = c[j] + along / dn;
  }
  return out;
}

}  // namespace

std::optional<std::array<double, 3>> tag_edge_bias(const std::array<std::vector<float>, 3>& linear, int width,
                                                   int height, const TagDetection& d,
                                                   const EncodingCheckOptions& o) {
  const TagFamilyInfo& fam = tag_family(d.family);
  const std::vector<std::uint8_t>& pattern = tag_pattern(d.family, d.id);
  const int n = fam.total_width;
  const double half = 0.5 * fam.width_at_border, o_cell = 0.5 * n;
  const std::optional<Mat3> H = cells_to_px(d.corners, half);
  if (!H) return std::nullopt;
  std::array<Mat3, 4> Hk;
  for (int k = 0; k < 4; ++k) {
    const std::optional<Mat3> h = cells_to_px(moved_side(d.corners, k), half);
    if (!h) return std::nullopt;
    Hk[k] = *h;
  }
  auto white = [&](int r, int c) { return pattern[static_cast<std::size_t>(r) * n + c] != 0; };
  // Rows: offset b and one offset per quad side; o_i = b + sum_k q_ik g_k.
  std::array<std::vector<double>, 3> obs;
  std::vector<std::array<double, 4>> q;
  auto measure = [&](const Vec2& X, const Vec2& normal_cells) {  // normal dark -> bright, cell units
    const std::optional<Vec2> P = apply(*H, X), Pn = apply(*H, X + 0.5 * normal_cells);
    if (!P || !Pn) return;
    const Vec2 step = *Pn - *P;  // half a cell across, in pixels
    const double w = std::floor(std::min(step.norm(), 3.0) / kStep + 1e-9) * kStep;
    if (!(w >= 1.25)) return;
    const Vec2 nrm = step.normalized();
    const int nw = static_cast<int>(std::lround(w / kStep)), ns = 2 * nw + 1;
    std::array<double, 3> e;
    for (std::size_t c = 0; c < 3; ++c) {
      std::vector<double> v(static_cast<std::size_t>(ns));
      for (int i = 0; i < ns; ++i)
        if (!sample(linear[c], width, height, *P + ((i - nw) * kStep) * nrm, &v[i])) return;
      double dark = 0, bright = 0;
      for (int i = 0; i < kEnd; ++i) dark += v[i], bright += v[ns - 1 - i];
      dark /= kEnd;
      bright /= kEnd;
      const double contrast = bright - dark;
      if (!(contrast > 0.1 * std::max(std::abs(bright), 1e-6))) return;  // not the expected edge
      double area = 0;
      for (int j = 0; j + 1 < ns; ++j) area += 0.5 * (v[j] + v[j + 1]);
      area = (area * kStep - 2 * w * dark) / contrast;
      e[c] = w - area;  // px along nrm from the predicted boundary
      if (!(std::abs(e[c]) < w - 0.5)) return;
    }
    std::array<double, 4> qi;
    for (int k = 0; k < 4; ++k) {
      const std::optional<Vec2> Pk = apply(Hk[k], X);
      if (!Pk) return;
      qi[k] = nrm.dot(*Pk - *P);
    }
    for (std::size_t c = 0; c < 3; ++c) obs[c].push_back(e[c]);
    q.push_back(qi);
  };
  // Every boundary between a black and a white cell of the printed pattern,
  // at 30, 50 and 70 % of its length (away from the junctions at its ends).
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      if (c + 1 < n && white(r, c) != white(r, c + 1)) {
        const Vec2 nrm(white(r, c + 1) ? 1.0 : -1.0, 0.0);
        for (double t : {0.3, 0.5, 0.7}) measure(Vec2(c + 1 - o_cell, r + t - o_cell), nrm);
      }
      if (r + 1 < n && white(r, c) != white(r + 1, c)) {
        const Vec2 nrm(0.0, white(r + 1, c) ? 1.0 : -1.0);
        for (double t : {0.3, 0.5, 0.7}) measure(Vec2(c + t - o_cell, r + 1 - o_cell), nrm);
      }
    }
  if (static_cast<int>(q.size()) < o.min_boundaries) return std::nullopt;
  // Least squares for (b, g_0..g_3), one round of rejection at 4 robust sigmas.
  std::array<double, 3> out;
  for (std::size_t c = 0; c < 3; ++c) {
    std::vector<bool> use(q.size(), true);
    Eigen::Matrix<double, 5, 1> x = Eigen::Matrix<double, 5, 1>::Zero();
    for (int pass = 0; pass < 2; ++pass) {
      Eigen::Matrix<double, 5, 5> A = Eigen::Matrix<double, 5, 5>::Zero();
      Eigen::Matrix<double, 5, 1> rhs = Eigen::Matrix<double, 5, 1>::Zero();
      for (std::size_t i = 0; i < q.size(); ++i) {
        if (!use[i]) continue;
        Eigen::Matrix<double, 5, 1> phi;
        phi << 1.0, q[i][0], q[i][1], q[i][2], q[i][3];
        A += phi * phi.transpose();
        rhs += phi * obs[c][i];
      }
      const Eigen::LDLT<Eigen::Matrix<double, 5, 5>> ldlt(A);
      if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-8)) return std::nullopt;
      x = ldlt.solve(rhs);
      std::vector<double> res(q.size());
      for (std::size_t i = 0; i < q.size(); ++i)
        res[i] = std::abs(obs[c][i] - x[0] - q[i][0] * x[1] - q[i][1] * x[2] - q[i][2] * x[3] - q[i][3] * x[4]);
      const double thr = std::max(0.02, 4 * 1.4826 * median(res));
      for (std::size_t i = 0; i < q.size(); ++i) use[i] = res[i] <= thr;
    }
    if (!std::isfinite(x[0])) return std::nullopt;
    out[c] = x[0];
  }
  return out;
}

EncodingCheck decide_encoding(const std::string& declared, const EdgeSamples& samples, const EncodingCheckOptions& o) {
  EncodingCheck out;
  out.declared = declared;
  out.sides = static_cast<int>(samples.side_asymmetry[0].size());
  out.tags = static_cast<int>(samples.tag_bias[0].size());
  if (out.tags == 0) {
    out.summary = "no refined tag to measure";
    return out;
  }
  for (std::size_t c = 0; c < 3; ++c) {
    CurveMeasures a;
    a.curve = kToneCurves[c];
    pool(samples.tag_bias[c], &a.bias_px, &a.bias_stderr_px);
    if (out.sides > 0) pool(samples.side_asymmetry[c], &a.asymmetry_px, &a.asymmetry_stderr_px);
    out.curves.push_back(a);
  }
  out.summary = "edge bias over " + std::to_string(out.tags) + " tags:";
  for (const CurveMeasures& a : out.curves)
    out.summary += std::string(" ") + tone_curve_name(a.curve) + fmt(" %+.3f +- %.3f px", a.bias_px, a.bias_stderr_px);
  if (out.sides > 0) {
    out.summary += "; profile asymmetry over " + std::to_string(out.sides) + " sides:";
    for (const CurveMeasures& a : out.curves)
      out.summary +=
          std::string(" ") + tone_curve_name(a.curve) + fmt(" %+.3f +- %.3f px", a.asymmetry_px, a.asymmetry_stderr_px);
  }
  if (out.tags < o.min_tags) {
    out.summary += " (too few tags to decide)";
    return out;
  }
  const bool srgb_better = std::abs(out.curves[0].bias_px) <= std::abs(out.curves[1].bias_px);
  out.likely = srgb_better ? "srgb" : "linear";
  if ((declared == "srgb" || declared == "linear") && declared != out.likely) {
    // Standard error of the difference, from the per-tag differences.
    const std::size_t d = declared == "srgb" ? 0 : 1, l = 1 - d;
    std::vector<double> diff(samples.tag_bias[d].size());
    for (std::size_t i = 0; i < diff.size(); ++i) diff[i] = std::abs(samples.tag_bias[d][i]) - std::abs(samples.tag_bias[l][i]);
    double m = 0, se = 0;
    pool(diff, &m, &se);
    const double gap = std::abs(out.curves[d].bias_px) - std::abs(out.curves[l].bias_px);
    out.contradicted = gap > std::max(o.z_margin * se, o.floor_px);
  }
  return out;
}

void measure_detection(const std::array<std::vector<float>, 3>& linear, int width, int height, const TagDetection& d,
                       const EncodingCheckOptions& o, EdgeSamples* samples) {
  if (const auto b = tag_edge_bias(linear, width, height, d, o))
    for (std::size_t c = 0; c < 3; ++c) samples->tag_bias[c].push_back((*b)[c]);
  const auto s = side_asymmetries(linear, width, height, d.corners, o);
  for (std::size_t c = 0; c < 3; ++c)
    samples->side_asymmetry[c].insert(samples->side_asymmetry[c].end(), s[c].begin(), s[c].end());
}

EncodingCheck check_encoding(const Dataset& ds, const std::vector<ViewDetections>& dets, const EncodingCheckOptions& o,
                             ViewImages* images) {
  LFSIM_CHECK_EQ(dets.size(), ds.views.size());
  std::vector<std::size_t> candidates;
  for (std::size_t v = 0; v < dets.size(); ++v)
    if (std::any_of(dets[v].tags.begin(), dets[v].tags.end(), [](const TagDetection& d) { return d.refined; }))
      candidates.push_back(v);
  std::vector<std::size_t> chosen;
  const std::size_t n = std::min<std::size_t>(candidates.size(), static_cast<std::size_t>(std::max(1, o.max_views)));
  for (std::size_t i = 0; i < n; ++i) chosen.push_back(candidates[i * candidates.size() / n]);

  // The views measured and how many of their refined detections (o.max_tags
  // in all, in view order); each view is then decoded and measured on its
  // own, the views in parallel, and the samples joined in view order.
  std::vector<std::pair<std::size_t, int>> used;
  int tags = 0;
  for (std::size_t v : chosen) {
    if (tags >= o.max_tags) break;
    const int refined = static_cast<int>(
        std::count_if(dets[v].tags.begin(), dets[v].tags.end(), [](const TagDetection& d) { return d.refined; }));
    const int take = std::min(refined, o.max_tags - tags);
    used.emplace_back(v, take);
    tags += take;
  }
  std::vector<EdgeSamples> per_view(used.size());
  tbb::task_arena arena(o.threads > 0 ? o.threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, used.size(), [&](std::size_t i) {
      const auto [v, take] = used[i];
      const CodeImage codes = images ? codes_of(images->get(v), ds.views[v].image) : load_codes(ds.views[v].image);
      std::array<std::vector<float>, 3> linear;
      for (std::size_t c = 0; c < 3; ++c) linear[c] = linearise(codes, kToneCurves[c]);
      int measured = 0;
      for (const TagDetection& d : dets[v].tags) {
        if (!d.refined || measured >= take) continue;
        measure_detection(linear, codes.width, codes.height, d, o, &per_view[i]);
        ++measured;
      }
    });
  });
  EdgeSamples samples;
  for (const EdgeSamples& s : per_view)
    for (std::size_t c = 0; c < 3; ++c) {
      samples.tag_bias[c].insert(samples.tag_bias[c].end(), s.tag_bias[c].begin(), s.tag_bias[c].end());
      samples.side_asymmetry[c].insert(samples.side_asymmetry[c].end(), s.side_asymmetry[c].begin(),
                                       s.side_asymmetry[c].end());
    }
  EncodingCheck out = decide_encoding(ds.images.encoding, samples, o);
  out.views = static_cast<int>(used.size());
  return out;
}

std::string encoding_warning(const EncodingCheck& c, const std::string& source) {
  if (!c.contradicted) return "";
  return source + " = \"" + c.declared + "\" is contradicted by the images, which are likely \"" +
         c.likely + "\": under \"" + c.declared +
         "\" the tags' black cells and white cells do not have the widths of their printed pattern, as they do under \"" +
         c.likely + "\" (" + c.summary + "); set " + source + " to \"" + c.likely +
         "\" or \"auto\" (a wrong encoding biases every refined corner although the reprojection RMS looks fine)";
}

}  // namespace lfsim::calib
