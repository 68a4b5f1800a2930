// Sub-pixel corner refinement from the quad's four edges (refine.h).
//
// Per side, two stages on the LINEAR image, sampled bilinearly along
// profiles perpendicular to the side over its middle 80 %:
//  1. coarse: the 50 % crossing between the profile's min and max nearest to
//     its steepest dark-to-bright step (+-search_px around the library side);
//     a total-least-squares line through those points.
//  2. fine (four rounds, profiles re-centred on the previous line each
//     time): the edge position from the area under the normalised profile.
//     With f(s) = (I(s) - dark) / (white - dark) on a window [-w, w] whose
//     ends lie on the two plateaus, a step at e gives integral(f) = w - e for
//     any pixel filter or blur that conserves area (box, Gaussian, bilinear
//     reconstruction all do), so e = w - integral(f). Unlike a 50 % crossing
//     interpolated between samples this has no dependence on the edge's
//     phase against the pixel grid (a crossing is biased by up to 0.08 px on
//     an axis-aligned box-filtered edge).
//     - w is half the border cell across the side, measured through the
//       quad's homography (a foreshortened side has narrow cells).
//     - The levels follow the side: a line in the position along it, fitted
//       to every profile's dark and bright readings (which averages the
//       noise); a profile whose readings disagree with it (occluder, a
//       neighbouring cell inside the window) is dropped. Each reading is
//       whole pixels, the ones nearest to mid-cell on its side (one to three
//       rows, as the cell allows), not bilinear samples: those mix in pixels
//       up to 1 px nearer the edge, the edge's own pixel on small tags. A level constant per side turned the few-%
//       illumination change along a lit tag into rotated edges (0.2 px
//       corner errors on rendered rooms).
//     - From the second round, a plane fitted to all four sides' bright
//       levels gives the illumination gradient g across each side, whose
//       bias g w (w / 2 - delta) is removed (levels read delta inside the
//       window ends).
// Lines are fitted with one round of outlier rejection (3 robust sigmas);
// adjacent lines are intersected. With RefineOptions::camera the edge points
// are unprojected first and the lines fitted in normalised undistorted
// coordinates, where the sides of the printed square are straight.
#include "lfsim/calib/refine.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "lfsim/calib/dataset.h"
#include "lfsim/core/error.h"

namespace lfsim::calib {

void RefineOptions::Check() const {
  auto bad = [](const std::string& what) { throw InputError("refine options: " + what); };
  if (profiles_per_side < 0) bad("profiles_per_side must be >= 0 (0: one per pixel of side length)");
  if (!(search_px >= 1.25 && search_px <= 50.0)) bad("search_px must lie in [1.25, 50] px (the narrowest fine window)");
  if (!(max_shift_px > 0) || !std::isfinite(max_shift_px)) bad("max_shift_px must be a positive number of px");
  if (!(min_side_px >= 4.0) || !std::isfinite(min_side_px)) bad("min_side_px must be >= 4 px");
  if (!(max_edge_rms_px > 0) || !std::isfinite(max_edge_rms_px)) bad("max_edge_rms_px must be positive");
  if (!(min_contrast > 0 && min_contrast < 1)) bad("min_contrast must lie in (0, 1)");
  if (camera) camera->Check();
}

namespace {

constexpr double kStep = 0.25;  // px between samples along a profile
constexpr double kMaxWindowPx = 2.0;  // largest half-width of the fine window

// Bilinear sample of the linear image; false outside the pixel-centre hull.
bool sample(const GreyImage& im, const Vec2& p, double* v) {
  const double x = p.x(), y = p.y();
  if (!(x >= 0 && y >= 0 && x <= im.width - 1 && y <= im.height - 1)) return false;
  const int x0 = std::min(static_cast<int>(x), im.width - 2 < 0 ? 0 : im.width - 2);
  const int y0 = std::min(static_cast<int>(y), im.height - 2 < 0 ? 0 : im.height - 2);
  const double fx = x - x0, fy = y - y0;
  const int x1 = std::min(x0 + 1, im.width - 1), y1 = std::min(y0 + 1, im.height - 1);
  *v = (1 - fy) * ((1 - fx) * im.at(x0, y0) + fx * im.at(x1, y0)) + fy * ((1 - fx) * im.at(x0, y1) + fx * im.at(x1, y1));
  return true;
}

// The pixel whose centre is nearest to p (its value and centre); false outside
// the image. A plateau level is read from one pixel, not interpolated: a
// bilinear sample mixes pixels up to 1 px closer to the edge than itself.
bool nearest_pixel(const GreyImage& im, const Vec2& p, double* v, Vec2* centre) {
  const double x = std::round(p.x()), y = std::round(p.y());
  if (!(x >= 0 && y >= 0 && x <= im.width - 1 && y <= im.height - 1)) return false;
  *v = im.at(static_cast<int>(x), static_cast<int>(y));
  *centre = Vec2(x, y);
  return true;
}

// Fit space: pixels, or normalised undistorted coordinates with a camera.
struct Space {
  const CameraModel* cam = nullptr;
  double px_per_unit() const { return cam ? 0.5 * (cam->fx + cam->fy) : 1.0; }
  std::optional<Vec2> from_px(const Vec2& px) const { return cam ? cam->unproject_normalized(px) : std::optional<Vec2>(px); }
  std::optional<Vec2> to_px(const Vec2& q) const { return cam ? cam->project(Vec3(q.x(), q.y(), 1.0)) : std::optional<Vec2>(q); }
};

struct Line {
  Vec2 n = Vec2::UnitX();  // unit normal
  double c = 0;            // n . x = c
};

// Total least squares with one round of rejection beyond 3 robust sigmas
// (at least `floor` in fit units). Returns false with fewer than min_points inliers.
bool fit_line(const std::vector<Vec2>& pts, double floor, std::size_t min_points, Line* line, double* rms,
              std::size_t* inliers, std::vector<bool>* kept_mask = nullptr) {
  auto tls = [](const std::vector<Vec2>& p, Line* l) {
    Vec2 mean = Vec2::Zero();
    for (const Vec2& q : p) mean += q;
    mean /= static_cast<double>(p.size());
    Mat2 cov = Mat2::Zero();
    for (const Vec2& q : p) cov += (q - mean) * (q - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Mat2> es(cov);
    l->n = es.eigenvectors().col(0).normalized();
    l->c = l->n.dot(mean);
  };
  if (pts.size() < min_points || pts.size() < 2) return false;
  tls(pts, line);
  std::vector<double> r(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) r[i] = std::abs(line->n.dot(pts[i]) - line->c);
  std::vector<double> sorted = r;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double thr = std::max(floor, 3.0 * 1.4826 * sorted[sorted.size() / 2]);
  std::vector<Vec2> kept;
  if (kept_mask) kept_mask->assign(pts.size(), false);
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (r[i] <= thr) {
      kept.push_back(pts[i]);
      if (kept_mask) (*kept_mask)[i] = true;
    }
  *inliers = kept.size();
  if (kept.size() < min_points || kept.size() < 2) return false;
  tls(kept, line);
  double ss = 0;
  for (const Vec2& q : kept) ss += std::pow(line->n.dot(q) - line->c, 2);
  *rms = std::sqrt(ss / static_cast<double>(kept.size()));
  return true;
}

struct Profile {
  Vec2 centre, normal;  // pixels; normal points from dark to bright once oriented
  double t = 0;         // position along the side, 0..1
  std::vector<double> v;
};

// Least-squares line a + b (t - 1/2) through (t, y) where use[i]; falls
// back to a constant when the points do not determine it. A line follows the
// illumination across a tag; a constant averages more noise (measured: 15 %
// less edge noise on uniformly lit synthetic tags) but tilts the sides under
// uneven light.
struct LevelFit {
  Vec2 q = Vec2::Zero();       // a, b: level a + b (t - 1/2)
  Mat2 inv = Mat2::Zero();     // (Phi^T Phi)^-1 of the fit (zero-padded for a constant)
};
LevelFit fit_level(const std::vector<double>& t, const std::vector<double>& y, const std::vector<bool>& use) {
  Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
  Vec2 rhs = Vec2::Zero();
  std::size_t n = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (!use[i]) continue;
    const Vec2 phi(1.0, t[i] - 0.5);
    A += phi * phi.transpose();
    rhs += phi * y[i];
    ++n;
  }
  for (int order = 2; order >= 1; --order) {
    if (n < static_cast<std::size_t>(2 * order)) continue;
    const Eigen::MatrixXd a = A.topLeftCorner(order, order);
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(a);
    if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-9)) continue;
    const Eigen::VectorXd x = ldlt.solve(rhs.head(order));
    LevelFit out;
    out.q.head(order) = x;
    out.inv.topLeftCorner(order, order) = ldlt.solve(Eigen::MatrixXd::Identity(order, order));
    if (out.q.allFinite() && out.inv.allFinite()) return out;
  }
  return LevelFit{};
}
double eval_level(const Vec2& q, double t) { return q[0] + (t - 0.5) * q[1]; }
double eval_level(const LevelFit& f, double t) { return eval_level(f.q, t); }

// The white level around the tag as a plane in pixels, L(x) = level + grad.(x - origin),
// fitted to the bright ends of all four sides' profiles. Its gradient across
// a side biases that side's edge (below); along a side the linear level
// fits take care of it.
struct Illumination {
  Vec2 origin = Vec2::Zero(), grad = Vec2::Zero();
  double level = 0;
  bool valid = false;
};
struct LevelSample {
  Vec2 px;
  double value;
};
Illumination fit_illumination(const std::vector<LevelSample>& s) {
  Illumination out;
  if (s.size() < 12) return out;
  for (const LevelSample& q : s) out.origin += q.px;
  out.origin /= static_cast<double>(s.size());
  Mat3 A = Mat3::Zero();
  Vec3 rhs = Vec3::Zero();
  for (const LevelSample& q : s) {
    const Vec3 phi(1.0, q.px.x() - out.origin.x(), q.px.y() - out.origin.y());
    A += phi * phi.transpose();
    rhs += phi * q.value;
  }
  const Eigen::LDLT<Mat3> ldlt(A);
  if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-12)) return out;
  const Vec3 x = ldlt.solve(rhs);
  if (!x.allFinite() || !(x[0] > 0)) return out;
  out.level = x[0];
  out.grad = Vec2(x[1], x[2]);
  out.valid = true;
  return out;
}

// printf into a std::string (the reasons of a refinement that gave up).
std::string format(const char* f, ...) {
  char buf[256];
  va_list ap;
  va_start(ap, f);
  std::vsnprintf(buf, sizeof buf, f, ap);
  va_end(ap);
  return buf;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// A side's line error from the image noise (SideRefiner::propagate_noise):
// the covariance of its offset along the normal at `ref` (px) and its angle
// (rad) for pixel noise of unit sigma relative to the contrast, and that
// relative noise as the plateaus show it.
struct SideNoise {
  Mat2 cov = Mat2::Zero();
  Vec2 ref = Vec2::Zero();
  double relative_noise = 0;
  bool valid = false;
};
// An edge point of the fine fit: its profile (index into the valid ones),
// its position before the illumination correction, and the contrast there.
struct EdgePoint {
  std::size_t profile;
  double e, contrast;
};
// The plateau readings of a side and their fits.
struct LevelReadings {
  const std::vector<double>& t;
  const std::vector<double>& darks;
  const std::vector<double>& brights;
  const std::vector<bool>& use;
  const std::vector<std::vector<Vec2>>& dark_pixels;
  const std::vector<std::vector<Vec2>>& bright_pixels;
  const LevelFit& dark;
  const LevelFit& bright;
};

// Sums of 2-vectors per pixel (its index in the image), in the order the
// pixels are first met: an open-addressing table, so no sort of every
// coefficient read. The same additions in the same order for the same
// input, whatever the thread.
class PixelSums {
 public:
  PixelSums() : table_(1024, -1), mask_(1023) {}
  void add(std::size_t key, const Vec2& c) {
    for (std::size_t h = slot_of(key);; h = (h + 1) & mask_) {
      const int s = table_[h];
      if (s < 0) {
        table_[h] = static_cast<int>(keys_.size());
        keys_.push_back(key);
        sums_.push_back(c);
        if (2 * keys_.size() > table_.size()) grow();
        return;
      }
      if (keys_[static_cast<std::size_t>(s)] == key) {
        sums_[static_cast<std::size_t>(s)] += c;
        return;
      }
    }
  }
  // The sum over pixels of c c^T, c a pixel's sum.
  Mat2 sum_of_outer_products() const {
    Mat2 cov = Mat2::Zero();
    for (const Vec2& c : sums_) cov += c * c.transpose();
    return cov;
  }

 private:
  std::size_t slot_of(std::size_t key) const { return (key * 0x9E3779B97F4A7C15ull >> 20) & mask_; }
  void grow() {
    table_.assign(2 * table_.size(), -1);
    mask_ = table_.size() - 1;
    for (std::size_t i = 0; i < keys_.size(); ++i) {
      std::size_t h = slot_of(keys_[i]);
      while (table_[h] >= 0) h = (h + 1) & mask_;
      table_[h] = static_cast<int>(i);
    }
  }
  std::vector<int> table_;
  std::size_t mask_;
  std::vector<std::size_t> keys_;
  std::vector<Vec2> sums_;
};

class SideRefiner {
 public:
  SideRefiner(const GreyImage& im, const Space& space, const RefineOptions& o) : im_(im), space_(space), o_(o) {}

  // Profiles centred on the segment a-b of fit space, half-length `half`.
  // Invalid profiles (outside the image) are left empty.
  std::vector<Profile> profiles(const Vec2& a, const Vec2& b, int count, double half) const {
    std::vector<Profile> out(static_cast<std::size_t>(count));
    const int ns = static_cast<int>(std::lround(2 * half / kStep)) + 1;
    for (int k = 0; k < count; ++k) {
      const double t = 0.1 + 0.8 * (k + 0.5) / count;
      const Vec2 q = a + t * (b - a), dq = 1e-3 * (b - a);
      const std::optional<Vec2> c = space_.to_px(q), c0 = space_.to_px(q - dq), c1 = space_.to_px(q + dq);
      if (!c || !c0 || !c1) continue;
      const Vec2 tangent = (*c1 - *c0).normalized();
      Profile& p = out[static_cast<std::size_t>(k)];
      p.centre = *c;
      p.t = t;
      p.normal = Vec2(-tangent.y(), tangent.x()) * polarity_;
      p.v.resize(static_cast<std::size_t>(ns));
      for (int i = 0; i < ns; ++i)
        if (!sample(im_, p.centre + (-half + i * kStep) * p.normal, &p.v[static_cast<std::size_t>(i)])) {
          p.v.clear();
          break;
        }
    }
    return out;
  }

  // Stage 1 on the side a-b (fit space); sets the polarity. False: no side found.
  bool coarse(const Vec2& a, const Vec2& b, int count, Line* line) {
    polarity_ = 1;
    std::vector<Profile> prof = profiles(a, b, count, o_.search_px);
    double balance = 0;
    for (const Profile& p : prof)
      for (std::size_t i = 0, n = p.v.size(); i < n / 2; ++i) balance += p.v[n - 1 - i] - p.v[i];
    if (balance < 0) {
      polarity_ = -1;
      for (Profile& p : prof) {
        p.normal = -p.normal;
        std::reverse(p.v.begin(), p.v.end());
      }
    }
    std::vector<Vec2> pts;
    const double half = o_.search_px;
    int outside = 0, flat = 0;
    for (const Profile& p : prof) {
      const std::size_t n = p.v.size();
      if (n < 5) {
        ++outside;
        continue;
      }
      const double lo = *std::min_element(p.v.begin(), p.v.end()), hi = *std::max_element(p.v.begin(), p.v.end());
      if (hi - lo < o_.min_contrast) {
        ++flat;
        continue;
      }
      std::size_t best = 1;
      for (std::size_t i = 1; i + 1 < n; ++i)
        if (p.v[i + 1] - p.v[i - 1] > p.v[best + 1] - p.v[best - 1]) best = i;
      const double thr = 0.5 * (lo + hi);
      double s = NAN;
      for (std::size_t d = 0; d < n && std::isnan(s); ++d)
        for (int sign : {-1, 1}) {
          const long j = static_cast<long>(best) + sign * static_cast<long>(d);
          if (j < 0 || j + 1 >= static_cast<long>(n)) continue;
          const double v0 = p.v[static_cast<std::size_t>(j)], v1 = p.v[static_cast<std::size_t>(j) + 1];
          if (v0 <= thr && v1 > thr) {
            s = -half + (j + (thr - v0) / (v1 - v0)) * kStep;
            break;
          }
        }
      if (std::isnan(s)) continue;
      if (std::optional<Vec2> q = space_.from_px(p.centre + s * p.normal)) pts.push_back(*q);
    }
    double rms = 0;
    std::size_t inl = 0;
    if (fit_line(pts, 0.1 / space_.px_per_unit(), min_points(count), line, &rms, &inl)) return true;
    const std::size_t need = min_points(count);
    if (pts.size() >= need)
      failure_ = format("coarse search: its edge points scatter too much (%zu of %zu left after outlier rejection, "
                        "%zu needed)", inl, pts.size(), need);
    else if (static_cast<std::size_t>(count - outside) < need)
      failure_ = format("at the image border: %d of %d profiles (+-%.2g px across) leave the image, %zu inside needed",
                        outside, count, o_.search_px, need);
    else if (flat > 0 && static_cast<std::size_t>(count - outside - flat) < need)
      failure_ = format("too little contrast: %d of %d profiles span less than min_contrast %.2g", flat, count,
                        o_.min_contrast);
    else
      failure_ = format("coarse search: a dark-to-bright step on only %zu of %d profiles, %zu needed", pts.size(),
                        count, need);
    return false;
  }

  // Stage 2 on the side a-b, window half-width w, plateau levels read at
  // the distances `level_at` (px) from the edge. False: unreliable.
  // Bright ends of the accepted profiles are appended to `bright_out`; with a
  // valid `illum`, each edge is corrected for the illumination gradient
  // across it.
  bool fine(const Vec2& a, const Vec2& b, int count, double w, const std::vector<double>& level_at, const Illumination& illum,
            std::vector<LevelSample>* bright_out, Line* line, double* rms_px, std::size_t* points, SideNoise* noise) {
    const std::vector<Profile> prof = profiles(a, b, count, w);
    // Plateau levels along the side: the mean of the pixels nearest to the
    // points `level_at` px from the edge on either side (mid-cell, and 1 px
    // either side of it in wide cells), of every profile, fitted by a line in the position along the side. Illumination varies
    // along a side (a few % over a tag is common); one level for the whole
    // side would turn that into an edge shift growing along it, a rotated
    // line. The fit still averages the noise of single profiles.
    // Bilinear samples at the window ends (as before) mix in pixels up to
    // 1 px nearer the edge: with a window of 1.25 px (tags of 20-27 px) the
    // edge's own pixel, by an amount that depends on where the edge crosses
    // it. Along an axis-aligned side that phase is the same for every
    // profile, so the level error moved the whole side (0.06 px median
    // corner error on 22 px tags under a box filter, 0.0015-0.0017 px now).
    std::vector<double> ts, darks, brights;
    std::vector<Vec2> bright_px;
    std::vector<const Profile*> valid;
    std::vector<std::vector<Vec2>> dark_pixels, bright_pixels;  // the pixels of each reading
    for (const Profile& p : prof) {
      if (p.v.empty()) continue;
      double d = 0, b2 = 0;
      Vec2 bpx = Vec2::Zero();
      bool inside = true;
      std::vector<Vec2> dpx, bpxs;
      for (double at : level_at) {
        double vd = 0, vb = 0;
        Vec2 cd = Vec2::Zero(), cb = Vec2::Zero();
        inside = inside && nearest_pixel(im_, p.centre - at * p.normal, &vd, &cd) &&
                 nearest_pixel(im_, p.centre + at * p.normal, &vb, &cb);
        d += vd / static_cast<double>(level_at.size());
        b2 += vb / static_cast<double>(level_at.size());
        bpx += cb / static_cast<double>(level_at.size());
        dpx.push_back(cd);
        bpxs.push_back(cb);
      }
      if (!inside) continue;
      ts.push_back(p.t);
      darks.push_back(d);
      brights.push_back(b2);
      bright_px.push_back(bpx);
      valid.push_back(&p);
      dark_pixels.push_back(std::move(dpx));
      bright_pixels.push_back(std::move(bpxs));
    }
    if (darks.size() < min_points(count))
      return fail(format("at the image border: %zu of %d profiles (+-%.2f px across, and the pixels their levels are "
                         "read from) inside the image, %zu needed",
                         darks.size(), count, w, min_points(count)));
    const double contrast0 = median(brights) - median(darks);
    if (!(contrast0 >= o_.min_contrast))
      return fail(format("too little contrast: %.3g between the plateaus, min_contrast %.2g", contrast0, o_.min_contrast));
    // Profiles whose ends are off the levels (an occluder, a neighbouring
    // cell inside the window) are left out of the fit and of the edge.
    std::vector<bool> use(ts.size(), true);
    LevelFit dark_fit, bright_fit;
    dark_fit.q[0] = median(darks);
    bright_fit.q[0] = median(brights);
    for (int pass = 0; pass < 2; ++pass) {
      for (std::size_t i = 0; i < ts.size(); ++i)
        use[i] = std::abs(darks[i] - eval_level(dark_fit, ts[i])) <= 0.25 * contrast0 &&
                 std::abs(brights[i] - eval_level(bright_fit, ts[i])) <= 0.25 * contrast0;
      if (static_cast<std::size_t>(std::count(use.begin(), use.end(), true)) < min_points(count))
        return fail(format("plateaus uneven: %td of %zu profiles have both ends on the fitted levels, %zu needed "
                           "(an occluder or a neighbouring cell inside the window)",
                           std::count(use.begin(), use.end(), true), use.size(), min_points(count)));
      dark_fit = fit_level(ts, darks, use);
      bright_fit = fit_level(ts, brights, use);
    }
    // The levels are read delta inside the window ends (on average over the
    // profiles; negative: outside).
    double mean_at = 0;
    for (double at : level_at) mean_at += at / static_cast<double>(level_at.size());
    const double delta = w - mean_at;
    std::vector<Vec2> pts;
    std::vector<EdgePoint> used_points;  // per entry of pts
    for (std::size_t k = 0; k < valid.size(); ++k) {
      if (!use[k]) continue;
      const Profile& p = *valid[k];
      const double dark = eval_level(dark_fit, p.t), contrast = eval_level(bright_fit, p.t) - dark;
      if (!(contrast >= o_.min_contrast)) continue;
      double area = 0;
      for (std::size_t i = 0; i + 1 < p.v.size(); ++i) area += 0.5 * (p.v[i] + p.v[i + 1]);
      area = (area * kStep - 2 * w * dark) / contrast;
      double e = w - area;
      const double e_raw = e;
      // Illumination L(s) = L(0) (1 + g s) across the edge scales the bright
      // plateau up and the dark one down; the area estimate then reads
      // e + g w^2 / 2 (to first order in g, for |e| << w, levels at +-w).
      if (illum.valid) {
        const double level = illum.level + illum.grad.dot(p.centre - illum.origin);
        // With the levels read delta inside the ends the bias is g w (w / 2 - delta).
        if (level > 0) e -= illum.grad.dot(p.normal) / level * w * (0.5 * w - delta);
      }
      if (!(std::abs(e) < w - 0.5)) continue;
      bright_out->push_back({bright_px[k], brights[k]});
      if (std::optional<Vec2> q = space_.from_px(p.centre + e * p.normal)) {
        pts.push_back(*q);
        used_points.push_back({k, e_raw, contrast});
      }
    }
    std::size_t inl = 0;
    double rms = 0;
    std::vector<bool> kept;
    if (!fit_line(pts, 0.05 / space_.px_per_unit(), min_points(count), line, &rms, &inl, &kept))
      return fail(format("fine fit failed: %zu edge points (%zu after outlier rejection), %zu needed", pts.size(), inl,
                         min_points(count)));
    *rms_px = rms * space_.px_per_unit();
    *points = inl;
    std::vector<EdgePoint> kept_points;
    for (std::size_t i = 0; i < used_points.size(); ++i)
      if (kept[i]) kept_points.push_back(used_points[i]);
    LevelReadings lv{ts, darks, brights, use, dark_pixels, bright_pixels, dark_fit, bright_fit};
    *noise = propagate_noise(a, b, w, valid, kept_points, lv);
    return true;
  }


  // First-order propagation of independent pixel noise (unit variance) into
  // the fitted line: its offset at `ref` along the normal and its angle.
  // Each edge point is a linear function of the pixels it reads, the
  // profile's bilinear samples (area) and the fitted plateau levels, and the
  // level fits pool the readings of every profile: their errors are common to
  // the whole side (a dark level off by dL moves every edge point by
  // (w + e) dL / contrast), so they do not average out along it as the
  // profiles' own noise does. Profiles 0.8 px apart share pixels; the
  // propagation counts that too.
  SideNoise propagate_noise(const Vec2& a, const Vec2& b, double w, const std::vector<const Profile*>& valid,
                            const std::vector<EdgePoint>& kept, const LevelReadings& lv) const {
    SideNoise out;
    const std::optional<Vec2> pa = space_.to_px(a), pb = space_.to_px(b);
    if (!pa || !pb || kept.size() < 2) return out;
    const Vec2 tangent = (*pb - *pa).normalized();
    out.ref = Vec2::Zero();
    for (const EdgePoint& e : kept) out.ref += valid[e.profile]->centre / static_cast<double>(kept.size());
    std::vector<double> s(kept.size());
    double s2 = 0;
    for (std::size_t i = 0; i < kept.size(); ++i) {
      s[i] = tangent.dot(valid[kept[i].profile]->centre - out.ref);
      s2 += s[i] * s[i];
    }
    if (!(s2 > 0)) return out;
    // Coefficients of every pixel read in (offset, angle), summed per pixel.
    PixelSums coef;
    auto add_pixel = [&](const Vec2& px, const Vec2& c) {
      coef.add(static_cast<std::size_t>(px.y()) * static_cast<std::size_t>(im_.width) + static_cast<std::size_t>(px.x()),
               c);
    };
    Vec2 u_dark_o = Vec2::Zero(), u_dark_a = Vec2::Zero(), u_bright_o = Vec2::Zero(), u_bright_a = Vec2::Zero();
    const double n = static_cast<double>(kept.size());
    const int ns = static_cast<int>(std::lround(2 * w / kStep)) + 1;
    for (std::size_t i = 0; i < kept.size(); ++i) {
      const EdgePoint& e = kept[i];
      const Profile& p = *valid[e.profile];
      const Vec2 g(1.0 / n, s[i] / s2);  // d(offset, angle) / d(edge point)
      // e = w - (area - 2 w dark) / C: de/darea = -1 / C, de/ddark = (w + e) / C, de/dbright = (w - e) / C.
      const double da = -kStep / e.contrast;
      for (int j = 0; j < ns; ++j) {
        const double tw = (j == 0 || j == ns - 1) ? 0.5 : 1.0;
        const Vec2 x = p.centre + (-w + j * kStep) * p.normal;
        int x0, y0;
        double fx, fy;
        if (!bilinear_cell(x, &x0, &y0, &fx, &fy)) continue;
        const double wts[4] = {(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy};
        const int dx[4] = {0, 1, 0, 1}, dy[4] = {0, 0, 1, 1};
        for (int c = 0; c < 4; ++c)
          if (wts[c] != 0) add_pixel(Vec2(x0 + dx[c], y0 + dy[c]), g * (da * tw * wts[c]));
      }
      const Vec2 phi(1.0, p.t - 0.5);
      const double kd = (w + e.e) / e.contrast, kb = (w - e.e) / e.contrast;
      u_dark_o += g[0] * kd * phi, u_dark_a += g[1] * kd * phi;
      u_bright_o += g[0] * kb * phi, u_bright_a += g[1] * kb * phi;
    }
    // Each reading enters every edge point through the level fits.
    for (std::size_t j = 0; j < lv.t.size(); ++j) {
      if (!lv.use[j]) continue;
      const Vec2 phi(1.0, lv.t[j] - 0.5);
      const Vec2 cd(phi.dot(lv.dark.inv * u_dark_o), phi.dot(lv.dark.inv * u_dark_a));
      const Vec2 cb(phi.dot(lv.bright.inv * u_bright_o), phi.dot(lv.bright.inv * u_bright_a));
      for (const Vec2& px : lv.dark_pixels[j]) add_pixel(px, cd / static_cast<double>(lv.dark_pixels[j].size()));
      for (const Vec2& px : lv.bright_pixels[j]) add_pixel(px, cb / static_cast<double>(lv.bright_pixels[j].size()));
    }
    const Mat2 cov = coef.sum_of_outer_products();
    // Pixel noise relative to the contrast: the covariance per unit sigma / contrast.
    double contrast = 0;
    for (const EdgePoint& e : kept) contrast += e.contrast / n;
    out.cov = cov * contrast * contrast;
    // The plateau noise: robust scatter of the readings about the level fits,
    // per pixel, relative to the contrast.
    std::vector<double> r;
    for (std::size_t j = 0; j < lv.t.size(); ++j) {
      if (!lv.use[j]) continue;
      const double m = std::sqrt(static_cast<double>(lv.dark_pixels[j].size()));
      r.push_back(std::abs(lv.darks[j] - eval_level(lv.dark, lv.t[j])) * m);
      r.push_back(std::abs(lv.brights[j] - eval_level(lv.bright, lv.t[j])) * m);
    }
    if (!r.empty() && contrast > 0) out.relative_noise = 1.4826 * median(r) / contrast;
    out.valid = out.cov.allFinite();
    return out;
  }

  // The bilinear cell of p as sample() reads it; false outside.
  bool bilinear_cell(const Vec2& p, int* x0, int* y0, double* fx, double* fy) const {
    const double x = p.x(), y = p.y();
    if (!(x >= 0 && y >= 0 && x <= im_.width - 1 && y <= im_.height - 1)) return false;
    *x0 = std::min(static_cast<int>(x), im_.width - 2 < 0 ? 0 : im_.width - 2);
    *y0 = std::min(static_cast<int>(y), im_.height - 2 < 0 ? 0 : im_.height - 2);
    *fx = x - *x0, *fy = y - *y0;
    return true;
  }

  double polarity() const { return polarity_; }
  void set_polarity(double p) { polarity_ = p; }
  const std::string& failure() const { return failure_; }  // why the last coarse() or fine() returned false

 private:
  bool fail(std::string why) {
    failure_ = std::move(why);
    return false;
  }
  static std::size_t min_points(int count) { return static_cast<std::size_t>(std::max(5, (6 * count + 9) / 10)); }
  const GreyImage& im_;
  const Space& space_;
  const RefineOptions& o_;
  double polarity_ = 1;
  std::string failure_;
};

// Homography taking the unit square (0,0) (1,0) (1,1) (0,1) to the quad;
// nullopt for a degenerate quad (cv::solve fails and leaves H zero). OpenCV
// takes the corners in single precision: against a solve in double, H moves
// by up to 3e-6 of its largest entry and a border cell's width by < 1e-5 px
// (measured on the demo's 311 quads), far below the 0.25 px step the fine
// window is floored to, so the refined corners do not change.
std::optional<Mat3> square_to_quad(const std::array<Vec2, 4>& q) {
  const cv::Point2f unit[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  cv::Point2f quad[4];
  for (int k = 0; k < 4; ++k) quad[k] = cv::Point2f(static_cast<float>(q[k].x()), static_cast<float>(q[k].y()));
  Mat3 H;
  cv::cv2eigen(cv::getPerspectiveTransform(unit, quad), H);
  if (!H.allFinite() || H.topRows<2>().isZero(0)) return std::nullopt;
  return H;
}

// Width (px) of the border cells on both sides of side k, the smallest along
// it: the fine window must keep both profile ends on their plateaus. One
// cell is 1/8 of the quad (tag36h11's border, the narrowest of the
// families), measured through the quad's homography, so a foreshortened
// side gets the narrow window its cells have.
double border_cell_px(const Mat3& H, const Space& space, int k) {
  static const double u[4] = {0, 1, 1, 0}, v[4] = {0, 0, 1, 1};
  const Eigen::Vector2d a(u[k], v[k]), b(u[(k + 1) % 4], v[(k + 1) % 4]);
  const Eigen::Vector2d along = b - a, inward(-along.y(), along.x());  // the square winds counter-clockwise
  auto to_px = [&](const Eigen::Vector2d& s) -> std::optional<Vec2> {
    const Vec3 h = H * Vec3(s.x(), s.y(), 1.0);
    if (!(std::abs(h.z()) > 1e-12)) return std::nullopt;
    return space.to_px(Vec2(h.x() / h.z(), h.y() / h.z()));
  };
  double cell = 1e300;
  for (double t : {0.1, 0.5, 0.9}) {
    const Eigen::Vector2d s = a + t * along;
    const auto c = to_px(s), in = to_px(s + inward / 8.0), out = to_px(s - inward / 8.0);
    const auto c0 = to_px(s - 1e-3 * along), c1 = to_px(s + 1e-3 * along);
    if (!c || !in || !out || !c0 || !c1) return 0;
    // Across the side, not along the (possibly skewed) neighbouring side.
    const Vec2 tangent = (*c1 - *c0).normalized();
    auto across = [&](const Vec2& d) { return std::abs(tangent.x() * d.y() - tangent.y() * d.x()); };
    cell = std::min({cell, across(*in - *c), across(*out - *c)});
  }
  return cell;
}

// Where the plateau levels across a side are read (px from the edge, on
// both sides): mid-cell, farthest from this edge and the next (or the
// window's end on large tags). Where the cell is wide enough, half a pixel
// either side of that instead, two rows of pixels: half the noise variance
// of one (measured: a single row raised the rendered 36-39 px tags' corner
// error from 0.014 to 0.022 px), while both stay 1.5 px from either edge
// (a Gaussian filter of sigma 0.5 px reaches 1.5 px).
std::vector<double> level_distances(double cell, double centre) {
  if (centre - 1.0 >= 2.0 && centre + 1.0 <= cell - 2.0) return {centre - 1.0, centre, centre + 1.0};
  if (centre - 0.5 >= 1.5 && centre + 0.5 <= cell - 1.5) return {centre - 0.5, centre + 0.5};
  return {centre};
}

bool intersect(const Line& l1, const Line& l2, Vec2* x) {
  const double det = l1.n.x() * l2.n.y() - l1.n.y() * l2.n.x();
  if (!(std::abs(det) > 0.05)) return false;  // sides within ~3 degrees of parallel
  *x = Vec2((l1.c * l2.n.y() - l2.c * l1.n.y()) / det, (l1.n.x() * l2.c - l2.n.x() * l1.c) / det);
  return x->allFinite();
}

// RefinedQuad::corner_cov_unit, in pixels (a tag is small enough for its
// sides to be straight there). Side k runs from corner k to k + 1; its line
// has an offset error o_k along its normal at the point ref_k and an angle
// error phi_k, with the covariance SideNoise::cov (propagated from the
// pixels). Without it (a side whose propagation failed), the line's N edge
// points are taken as independent, spread evenly over the middle 80 %, each
// of variance 2 w (the noise of the area over a window of 2 w px): about its
// midpoint the offset has variance 2 w / N and the angle 2 w / sum(t^2),
// sum(t^2) = N (0.8 L)^2 / 12. Corner k lies on sides k - 1 and k: with
// n_a, n_b their normals and s_a, s_b its positions along them from ref,
// n_a . dx = o_a + s_a phi_a and n_b . dx = o_b + s_b phi_b.
Eigen::Matrix<double, 8, 8> corner_covariance(const std::array<Vec2, 4>& c, const std::array<std::size_t, 4>& points,
                                              const std::array<SideNoise, 4>& noise, const std::array<double, 4>& w) {
  Eigen::Matrix<double, 8, 8> A = Eigen::Matrix<double, 8, 8>::Zero();  // corners from (offset, angle) of 4 lines
  Eigen::Matrix<double, 8, 8> var = Eigen::Matrix<double, 8, 8>::Zero();
  std::array<Vec2, 4> n, ref, dir;
  for (int k = 0; k < 4; ++k) {
    const Vec2 d = c[(k + 1) % 4] - c[k];
    const double L = std::max(d.norm(), 1e-9), N = std::max<double>(2.0, static_cast<double>(points[k]));
    dir[k] = d / L;
    n[k] = Vec2(-dir[k].y(), dir[k].x());
    if (noise[k].valid) {
      ref[k] = noise[k].ref;
      var.block<2, 2>(2 * k, 2 * k) = noise[k].cov;
    } else {
      ref[k] = 0.5 * (c[k] + c[(k + 1) % 4]);
      var(2 * k, 2 * k) = 2 * w[k] / N;
      var(2 * k + 1, 2 * k + 1) = 2 * w[k] * 12.0 / (N * std::pow(0.8 * L, 2));
    }
  }
  for (int k = 0; k < 4; ++k) {
    const int a = (k + 3) % 4, b = k;
    Mat2 M;
    M.row(0) = n[a].transpose();
    M.row(1) = n[b].transpose();
    const Mat2 Minv = M.inverse();
    const double sa = dir[a].dot(c[k] - ref[a]), sb = dir[b].dot(c[k] - ref[b]);
    // dx = Minv * (oa + sa phia, ob + sb phib)
    A.block<2, 1>(2 * k, 2 * a) += Minv.col(0);
    A.block<2, 1>(2 * k, 2 * a + 1) += Minv.col(0) * sa;
    A.block<2, 1>(2 * k, 2 * b) += Minv.col(1);
    A.block<2, 1>(2 * k, 2 * b + 1) += Minv.col(1) * sb;
  }
  const Eigen::Matrix<double, 8, 8> cov = A * var * A.transpose();
  return 0.5 * (cov + cov.transpose());
}

}  // namespace

namespace {

// One side far rougher than the others: a broken side the level fits did
// not catch, such as a mirror facet's border running along it through
// the tag's white margin (the wall seen in the next facet beyond it). On
// the mirror rig such sides scattered 0.039-0.041 px against 0.005-0.009 px
// for the same tags' other sides and put their corners 0.15 px off; the
// sides of one tag otherwise scatter alike (within 1.3x there), whatever
// their angle to the pixel grid. Returns why the quad is given up, or nothing.
constexpr double kRoughSideMinRmsPx = 0.02;  // below it a side is smooth whatever its neighbours
constexpr double kRoughSideRatio = 4.0;      // times the middle two sides' scatter
std::optional<std::string> rough_side(const std::array<double, 4>& edge_rms_px) {
  std::array<double, 4> rms = edge_rms_px;
  std::sort(rms.begin(), rms.end());
  const double typical = 0.5 * (rms[1] + rms[2]);
  for (int k = 0; k < 4; ++k)
    if (edge_rms_px[k] > kRoughSideMinRmsPx && edge_rms_px[k] > kRoughSideRatio * typical)
      return format("edge too rough: side %d's edge points scatter %.3f px RMS about its line, %.1fx the "
                    "tag's other sides (%.3f px; occluded or broken side)",
                    k, edge_rms_px[k], edge_rms_px[k] / typical, typical);
  return std::nullopt;
}

// The sides' relative plateau noise pooled in quadrature (RMS over the sides
// that measured one; 0 when none did). Dark and bright plateaus are pooled
// together: on renders the bright one is the noisier, so this is one figure
// for the quad, not each plateau's.
double pooled_relative_noise(const std::array<SideNoise, 4>& noise) {
  double sum = 0;
  int n = 0;
  for (const SideNoise& sn : noise)
    if (sn.valid && sn.relative_noise > 0) sum += sn.relative_noise * sn.relative_noise, ++n;
  return n > 0 ? std::sqrt(sum / n) : 0.0;
}

}  // namespace

std::optional<RefinedQuad> refine_quad(const GreyImage& image, const std::array<Vec2, 4>& corners,
                                       const RefineOptions& options, std::string* why) {
  auto give_up = [why](std::string reason) {
    if (why) *why = std::move(reason);
    return std::nullopt;
  };
  LFSIM_CHECK_EQ(image.linear.size(), static_cast<std::size_t>(image.width) * image.height);
  if (image.width < 2 || image.height < 2) return give_up("image smaller than 2x2 px");
  Space space;
  space.cam = options.camera;
  if (space.cam && (space.cam->width != image.width || space.cam->height != image.height))
    return give_up("the camera model's size is not the image's");

  std::array<Vec2, 4> q;  // corners in fit space
  for (int k = 0; k < 4; ++k) {
    if (!corners[k].allFinite()) return give_up(format("library corner %d not finite", k));
    const std::optional<Vec2> f = space.from_px(corners[k]);
    if (!f) return give_up(format("library corner %d beyond the camera model's valid radius", k));
    q[k] = *f;
  }
  std::array<int, 4> count{};
  for (int k = 0; k < 4; ++k) {
    const double len = (corners[(k + 1) % 4] - corners[k]).norm();
    if (len < options.min_side_px)
      return give_up(format("too small: side %d is %.1f px, under min_side_px %g", k, len, options.min_side_px));
    count[k] = options.profiles_per_side > 0 ? options.profiles_per_side
                                             : std::max(8, static_cast<int>(std::lround(len)));
  }
  // Fine window per side: both ends on plateaus. A side whose cells are too
  // narrow for that is not refined (the library corners are kept).
  const std::optional<Mat3> H = square_to_quad(q);
  if (!H) return give_up("degenerate quad (no homography from the unit square)");
  std::array<double, 4> w{};
  std::array<std::vector<double>, 4> level_at;
  for (int k = 0; k < 4; ++k) {
    // Half a cell: the window ends sit mid-cell, as far from this edge's blur
    // as from the next edge's, and span a whole number of samples (the
    // profile must cover exactly [-w, w] for the area to locate the edge).
    const double cell = border_cell_px(*H, space, k);
    w[k] = std::min(0.5 * cell, options.search_px);
    level_at[k] = level_distances(cell, w[k]);
    // The window need not reach mid-cell: the rounds re-centre the profiles
    // on the edge, where the tails a window cuts off a symmetric blur cancel,
    // so it only has to hold the blur (1.5 px for a Gaussian of sigma 0.5 px).
    // The levels' noise moves the edge by w / contrast per unit of level
    // error: half a cell of 2.9 px on 47 px tags put it at 60 % of the edge
    // variance; capped at 2 px the corner sigma falls 12 % (box filter,
    // measured), the noise-free corners unchanged.
    w[k] = std::min(w[k], kMaxWindowPx);
    w[k] = std::floor(w[k] / kStep + 1e-9) * kStep;
    if (!(w[k] >= 1.25))
      return give_up(format("too small: side %d's border cells are %.2f px across, the fine window needs half a "
                            "cell of at least 1.25 px (a cell of 2.5 px, a quad side of about 20 px)",
                            k, cell));
  }

  SideRefiner side(image, space, options);
  std::array<Line, 4> lines;
  RefinedQuad out;
  std::array<double, 4> polarity{};
  for (int k = 0; k < 4; ++k) {
    if (!side.coarse(q[k], q[(k + 1) % 4], count[k], &lines[k])) return give_up(format("side %d: ", k) + side.failure());
    polarity[k] = side.polarity();
  }
  // Four rounds; from the second on, the illumination plane of the previous
  // round's bright plateaus corrects the edges.
  Illumination illum;
  std::array<std::size_t, 4> points{};
  std::array<SideNoise, 4> noise;
  for (int round = 0; round < 4; ++round) {
    std::array<Vec2, 4> cq;
    for (int k = 0; k < 4; ++k)
      if (!intersect(lines[(k + 3) % 4], lines[k], &cq[k]))
        return give_up(format("corner %d: sides %d and %d within 3 degrees of parallel", k, (k + 3) % 4, k));
    std::vector<LevelSample> bright;
    for (int k = 0; k < 4; ++k) {
      side.set_polarity(polarity[k]);
      if (!side.fine(cq[k], cq[(k + 1) % 4], count[k], w[k], level_at[k], illum, &bright, &lines[k], &out.edge_rms_px[k],
                     &points[k], &noise[k]))
        return give_up(format("side %d: ", k) + side.failure());
    }
    illum = fit_illumination(bright);
  }
  for (int k = 0; k < 4; ++k) {
    Vec2 x;
    if (!intersect(lines[(k + 3) % 4], lines[k], &x))
      return give_up(format("corner %d: sides %d and %d within 3 degrees of parallel", k, (k + 3) % 4, k));
    const std::optional<Vec2> px = space.to_px(x);
    if (!px || !px->allFinite()) return give_up(format("corner %d: the refined corner has no pixel", k));
    const double shift = (*px - corners[k]).norm();
    if (shift > options.max_shift_px)
      return give_up(format("fit failed: corner %d moved %.2f px from the library's, over max_shift_px %g", k, shift,
                            options.max_shift_px));
    if (px->x() < -0.5 || px->y() < -0.5 || px->x() > image.width - 0.5 || px->y() > image.height - 0.5)
      return give_up(format("at the image border: refined corner %d (%.1f, %.1f) lies outside the image", k, px->x(),
                            px->y()));
    if (out.edge_rms_px[k] > options.max_edge_rms_px)
      return give_up(format("edge too rough: side %d's edge points scatter %.3f px RMS about its line, over "
                            "max_edge_rms_px %g (occluded or broken side)",
                            k, out.edge_rms_px[k], options.max_edge_rms_px));
    out.corners[k] = *px;
  }
  if (const std::optional<std::string> why = rough_side(out.edge_rms_px)) return give_up(*why);
  out.corner_cov_unit = corner_covariance(out.corners, points, noise, w);
  out.relative_noise = pooled_relative_noise(noise);
  return out;
}

}  // namespace lfsim::calib
