// bitmap: an image texture read with OpenImageIO.
static const char* kDoc = R"(bitmap  (texture)
  filename     string    image file (any format OpenImageIO reads)                required
  raw          boolean   false: 8/16-bit sRGB files are decoded to linear          default false
  filter_type  string    bilinear | nearest                                        default bilinear
  wrap_mode    string    repeat | mirror | clamp                                   default repeat
  to_uv        transform applied to (u, v) first                                   default identity
Texel (u, v): column u * width, row v * height (row 0 at v = 0), as Mitsuba 3.
Example: <texture type="bitmap" name="reflectance"><string name="filename" value="wood.png"/></texture>)";

#include <cmath>

#include "lfsim/render/base/texture.h"
#include "lfsim/render/image_io.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

class Bitmap final : public Texture {
 public:
  Bitmap(ImageBuffer img, bool bilinear, int wrap, Mat4 to_uv)
      : img_(std::move(img)), bilinear_(bilinear), wrap_(wrap), to_uv_(to_uv) {
    const int nc = static_cast<int>(img_.channels.size());
    mean_ = Color::Zero();
    for (int y = 0; y < img_.height; ++y)
      for (int x = 0; x < img_.width; ++x) mean_ += texel(x, y);
    mean_ /= static_cast<double>(img_.width) * img_.height;
    (void)nc;
  }
  Color eval(const SurfaceInteraction& si) const override {
    const Vec4 uv = to_uv_ * Vec4(si.uv.x(), si.uv.y(), 0, 1);
    const double x = uv.x() * img_.width, y = uv.y() * img_.height;
    if (!bilinear_)
      return texel(static_cast<int>(std::floor(x)), static_cast<int>(std::floor(y)));
    const double fx = x - 0.5, fy = y - 0.5;
    const int x0 = static_cast<int>(std::floor(fx)), y0 = static_cast<int>(std::floor(fy));
    const double ax = fx - x0, ay = fy - y0;
    return (1 - ay) * ((1 - ax) * texel(x0, y0) + ax * texel(x0 + 1, y0)) +
           ay * ((1 - ax) * texel(x0, y0 + 1) + ax * texel(x0 + 1, y0 + 1));
  }
  Color mean() const override { return mean_; }

 private:
  int wrap_index(int i, int n) const {
    if (wrap_ == 0) {  // repeat
      i %= n;
      return i < 0 ? i + n : i;
    }
    if (wrap_ == 1) {  // mirror
      const int period = 2 * n;
      int m = i % period;
      if (m < 0) m += period;
      return m < n ? m : period - 1 - m;
    }
    return std::clamp(i, 0, n - 1);
  }
  Color texel(int x, int y) const {
    x = wrap_index(x, img_.width);
    y = wrap_index(y, img_.height);
    const int nc = static_cast<int>(img_.channels.size());
    if (nc >= 3) return Color(img_.at(0, x, y), img_.at(1, x, y), img_.at(2, x, y));
    return Color::Constant(img_.at(0, x, y));
  }
  ImageBuffer img_;
  bool bilinear_;
  int wrap_;
  Mat4 to_uv_;
  Color mean_;
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Texture, "texture", "bitmap", kDoc, [](const scenes::SceneNode& n, Builder&) {
  const std::string file = n.get_filename("filename");
  const bool raw = n.get_boolean("raw", false);
  const std::string filter = n.get_string("filter_type", "bilinear");
  if (filter != "bilinear" && filter != "nearest")
    n.fail(*n.find("filter_type"), "filter_type must be bilinear or nearest, got '" + filter + "'");
  const std::string wrap = n.get_string("wrap_mode", "repeat");
  int w = 0;
  if (wrap == "repeat") w = 0;
  else if (wrap == "mirror") w = 1;
  else if (wrap == "clamp") w = 2;
  else n.fail(*n.find("wrap_mode"), "wrap_mode must be repeat, mirror or clamp, got '" + wrap + "'");
  ImageBuffer img;
  try {
    img = read_image(file, raw);
  } catch (const InputError& e) {
    n.fail(*n.find("filename"), e.detail());
  }
  return std::make_shared<Bitmap>(std::move(img), filter == "bilinear", w,
                                  n.get_transform("to_uv", Mat4::Identity()));
});

}  // namespace lfsim::render
