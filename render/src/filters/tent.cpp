// tent: separable triangle filter.
static const char* kDoc = R"(tent  (rfilter)
  radius   float   half width, pixels          default 1
Example: <rfilter type="tent"><float name="radius" value="1"/></rfilter>)";

#include <cmath>

#include "lfsim/render/base/filter.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {
class TentFilter final : public Filter {
 public:
  explicit TentFilter(double r) : r_(r) {}
  std::string name() const override { return "tent"; }
  double radius() const override { return r_; }
  Vec2 sample(const Vec2& u) const override { return Vec2(warp(u.x()), warp(u.y())); }

 private:
  // Inverse CDF of the triangle density on [-r, r].
  double warp(double u) const {
    return u < 0.5 ? r_ * (-1 + std::sqrt(2 * u)) : r_ * (1 - std::sqrt(2 - 2 * u));
  }
  double r_;
};
}  // namespace

LFSIM_EXPORT_PLUGIN(Filter, "rfilter", "tent", kDoc, [](const scenes::SceneNode& n, Builder&) {
  const double r = n.get_float("radius", 1.0);
  if (!(r > 0 && r <= 8)) n.fail(*n.find("radius"), "radius must lie in (0, 8] pixels");
  return std::make_shared<TentFilter>(r);
});

}  // namespace lfsim::render
