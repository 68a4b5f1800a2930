// envmap: an environment light from a latitude-longitude image, Mitsuba 3's
// envmap emitter, importance-sampled.
static const char* kDoc = R"(envmap  (emitter)
  filename  string      radiance image, latitude-longitude (EXR, HDR, or any format
                        OpenImageIO reads; 8/16-bit sRGB files are linearised)      required
  scale     float       factor on the image's radiance                              default 1
  to_world  transform   rotation of the environment (rigid; translation ignored)   default identity
Mapping (Mitsuba 3): the direction d = (sin phi sin theta, cos theta, -cos phi sin theta)
in the emitter frame has u = phi / (2 pi), v = theta / pi: +y is up (the top row),
u = 0 looks along -z, u = 1/4 along +x. Pixel column i lies at u = (i + 1/2) / W,
row j at v = j / (H - 1) (first and last rows on the poles); radiance is
bilinear in between, periodic in u. At least 2 x 3 pixels.
Sampling: piecewise constant over the cells between pixel centres, in proportion to
each cell's mean luminance times its solid angle. Mitsuba's mis_compensation is
not supported.
Example: <emitter type="envmap"><string name="filename" value="sky.exr"/><float name="scale" value="2"/></emitter>)";

#include <algorithm>
#include <cmath>
#include <vector>

#include "lfsim/render/base/emitter.h"
#include "lfsim/render/image_io.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

class EnvmapEmitter final : public Emitter {
 public:
  // rgb: W x H pixels, row-major, linear radiance (scale applied).
  EnvmapEmitter(int w, int h, std::vector<Color> rgb, Mat3 world_from_local)
      : w_(w), h_(h), rgb_(std::move(rgb)), to_world_(world_from_local), to_local_(world_from_local.transpose()) {
    build_distribution();
  }

  // ---- Mapping ------------------------------------------------------------
  static Vec3 uv_to_local(double u, double cos_theta) {
    const double sin_theta = std::sqrt(std::max(0.0, 1 - cos_theta * cos_theta));
    const double phi = 2 * kPi * u;
    return Vec3(std::sin(phi) * sin_theta, cos_theta, -std::cos(phi) * sin_theta);
  }
  // Continuous pixel coordinates of a local direction: x in [0, W) with
  // pixel centres at integers (periodic), y in [0, H - 1] with rows at integers.
  void local_to_grid(const Vec3& d, double* x, double* y) const {
    double u = std::atan2(d.x(), -d.z()) / (2 * kPi);  // (-1/2, 1/2]
    double gx = u * w_ - 0.5;
    gx -= std::floor(gx / w_) * w_;
    if (!(gx < w_)) gx = 0;  // rounding at the seam
    *x = gx;
    *y = std::acos(std::clamp(d.y(), -1.0, 1.0)) / kPi * (h_ - 1);
  }
  // The sampling cell (column i: between pixel columns i and i + 1 mod W;
  // row j: between rows j and j + 1) containing grid point (x, y).
  void cell_of(double x, double y, int* i, int* j) const {
    *i = std::min(static_cast<int>(x), w_ - 1);
    *j = std::min(static_cast<int>(y), h_ - 2);
  }
  const Color& px(int i, int j) const { return rgb_[static_cast<std::size_t>(j) * w_ + (i % w_)]; }
  Color bilinear(double x, double y) const {
    int i, j;
    cell_of(x, y, &i, &j);
    const double ax = x - i, ay = y - j;
    return (1 - ay) * ((1 - ax) * px(i, j) + ax * px(i + 1, j)) + ay * ((1 - ax) * px(i, j + 1) + ax * px(i + 1, j + 1));
  }

  Color eval_environment(const Vec3& dir) const override {
    double x, y;
    local_to_grid(to_local_ * dir, &x, &y);
    return bilinear(x, y);
  }

  // ---- Sampling -------------------------------------------------------------
  // Cell (i, j) spans u in [(i + 1/2) / W, (i + 3/2) / W] and theta in
  // [pi j / (H - 1), pi (j + 1) / (H - 1)]: solid angle (2 pi / W)(cos t0 - cos t1).
  // Its weight is the mean luminance of its four corner pixels times that
  // solid angle, so the solid-angle pdf is constant in a cell: mean_lum / sum.
  // Inside a cell, u is uniform and cos theta is uniform (uniform in solid angle).
  std::optional<EmitterSample> sample(const Vec3&, const Vec2& u) const override {
    if (!(total_ > 0)) return std::nullopt;
    const int rows = h_ - 1;
    double uy = u.y();
    const int j = pick(row_cdf_, 0, rows, &uy);
    double ux = u.x();
    const int i = pick(col_cdf_, static_cast<std::size_t>(j) * (w_ + 1), w_, &ux);
    const double uu = (i + 0.5 + ux) / w_;
    const double c0 = cos_row_[j], c1 = cos_row_[j + 1];
    const double cos_theta = c0 - uy * (c0 - c1);
    EmitterSample s;
    s.wo = (to_world_ * uv_to_local(uu, cos_theta)).normalized();
    s.dist = kInf;
    s.pdf = cell_lum_[static_cast<std::size_t>(j) * w_ + i] / total_;
    if (!(s.pdf > 0)) return std::nullopt;
    s.radiance = eval_environment(s.wo);
    return s;
  }
  double pdf_direction(const Vec3& dir) const override {
    if (!(total_ > 0)) return 0.0;
    double x, y;
    local_to_grid(to_local_ * dir, &x, &y);
    int i, j;
    cell_of(x, y, &i, &j);
    return cell_lum_[static_cast<std::size_t>(j) * w_ + i] / total_;
  }
  bool is_environment() const override { return true; }
  bool emits() const override { return total_ > 0; }

 private:
  // Inverts the piecewise-constant cdf cdf[off .. off + n] (cdf[off] = 0,
  // cdf[off + n] = 1) at *u; returns the bin and rescales *u to [0, 1) in it.
  static int pick(const std::vector<double>& cdf, std::size_t off, int n, double* u) {
    const auto first = cdf.begin() + static_cast<std::ptrdiff_t>(off);
    const auto last = first + n + 1;
    int k = static_cast<int>(std::upper_bound(first, last, *u) - first) - 1;
    k = std::clamp(k, 0, n - 1);
    // Skip empty bins (possible only through rounding at their edge).
    while (k < n - 1 && !(first[k + 1] > first[k])) ++k;
    while (k > 0 && !(first[k + 1] > first[k])) --k;
    const double width = first[k + 1] - first[k];
    *u = width > 0 ? std::clamp((*u - first[k]) / width, 0.0, std::nextafter(1.0, 0.0)) : 0.5;
    return k;
  }

  void build_distribution() {
    const int rows = h_ - 1;
    cos_row_.resize(h_);
    for (int j = 0; j < h_; ++j) cos_row_[j] = std::cos(kPi * j / rows);
    cos_row_[0] = 1;
    cos_row_[h_ - 1] = -1;
    cell_lum_.assign(static_cast<std::size_t>(rows) * w_, 0.0);
    col_cdf_.assign(static_cast<std::size_t>(rows) * (w_ + 1), 0.0);
    row_cdf_.assign(rows + 1, 0.0);
    std::vector<double> row_mass(rows, 0.0);
    for (int j = 0; j < rows; ++j) {
      const double omega = (2 * kPi / w_) * (cos_row_[j] - cos_row_[j + 1]);
      double acc = 0;
      for (int i = 0; i < w_; ++i) {
        const double lum = 0.25 * (luminance(px(i, j)) + luminance(px(i + 1, j)) + luminance(px(i, j + 1)) +
                                   luminance(px(i + 1, j + 1)));
        cell_lum_[static_cast<std::size_t>(j) * w_ + i] = lum;
        acc += lum * omega;
        col_cdf_[static_cast<std::size_t>(j) * (w_ + 1) + i + 1] = acc;
      }
      row_mass[j] = acc;
      for (int i = 1; i <= w_; ++i) {
        double& c = col_cdf_[static_cast<std::size_t>(j) * (w_ + 1) + i];
        c = acc > 0 ? c / acc : static_cast<double>(i) / w_;
      }
    }
    double total = 0;
    for (int j = 0; j < rows; ++j) row_cdf_[j + 1] = (total += row_mass[j]);
    for (int j = 1; j <= rows; ++j) row_cdf_[j] = total > 0 ? row_cdf_[j] / total : static_cast<double>(j) / rows;
    total_ = total;
  }

  int w_, h_;
  std::vector<Color> rgb_;
  Mat3 to_world_, to_local_;
  std::vector<double> cos_row_, cell_lum_, col_cdf_, row_cdf_;
  double total_ = 0;  // sum over cells of mean luminance x solid angle
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Emitter, "emitter", "envmap", kDoc, [](const scenes::SceneNode& n, Builder&) {
  const std::string file = n.get_filename("filename");
  const double scale = n.get_float("scale", 1.0);
  if (!(scale >= 0 && scale <= kMaxEmission))
    n.fail(*n.find("scale"), "scale must be finite, non-negative and at most 1e30");
  const Mat4 m = n.get_transform("to_world", Mat4::Identity());
  const Mat3 r = m.topLeftCorner<3, 3>();
  if (!((r.transpose() * r - Mat3::Identity()).cwiseAbs().maxCoeff() < 1e-6) || !(r.determinant() > 0))
    n.fail(*n.find("to_world"), "to_world of an envmap must be a rotation (rigid, no scale or mirror)");
  ImageBuffer img;
  try {
    img = read_image(file, false);
  } catch (const InputError& e) {
    n.fail(*n.find("filename"), e.detail());
  }
  if (img.width < 2 || img.height < 3)
    n.fail(*n.find("filename"), "'" + file + "' is " + std::to_string(img.width) + " x " + std::to_string(img.height) +
                                    " pixels; an environment map needs at least 2 x 3 (as in Mitsuba 3)");
  const int nc = static_cast<int>(img.channels.size());
  std::vector<Color> rgb(static_cast<std::size_t>(img.width) * img.height);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const Color c = nc >= 3 ? Color(img.at(0, x, y), img.at(1, x, y), img.at(2, x, y)) : Color::Constant(img.at(0, x, y));
      if (!c.isFinite().all() || (c < 0).any())
        n.fail(*n.find("filename"), "'" + file + "' pixel (" + std::to_string(x) + ", " + std::to_string(y) +
                                        ") is negative or not finite; expected finite non-negative radiance");
      rgb[static_cast<std::size_t>(y) * img.width + x] = scale * c;
      if (!emission_in_range(scale * c))
        n.fail(*n.find(n.has("scale") ? "scale" : "filename"),
               "'" + file + "' pixel (" + std::to_string(x) + ", " + std::to_string(y) +
                   ") times scale exceeds 1e30; expected radiance at most 1e30 per channel");
    }
  return std::make_shared<EnvmapEmitter>(img.width, img.height, std::move(rgb), r);
});

}  // namespace lfsim::render
