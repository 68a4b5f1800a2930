// blackmanharris: separable 4-term Blackman-Harris window (Cycles' default
// pixel filter; its "filter width" 1.5 px is this plugin's radius).
static const char* kDoc = R"(blackmanharris  (rfilter)
  radius   float   half width of the support, pixels (the window spans [-radius, radius])   default 1.5
  Per axis w(x) = a0 - a1 cos(2 pi t) + a2 cos(4 pi t) - a3 cos(6 pi t), t = (x + radius) / (2 radius),
  a = (0.35875, 0.48829, 0.14128, 0.01168); radius 1.5 is Cycles' default filter width 1.5.
Example: <rfilter type="blackmanharris"><float name="radius" value="1.5"/></rfilter>)";

#include <cmath>

#include "lfsim/render/base/filter.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

constexpr double kA0 = 0.35875, kA1 = 0.48829, kA2 = 0.14128, kA3 = 0.01168;
constexpr double kTwoPi = 6.283185307179586;

// The window's CDF on t in [0, 1] (density w(t) / a0, which integrates to 1).
double window_cdf(double t) {
  const double p = kTwoPi * t;
  return t + (-kA1 * std::sin(p) / kTwoPi + kA2 * std::sin(2 * p) / (2 * kTwoPi) -
              kA3 * std::sin(3 * p) / (3 * kTwoPi)) /
                 kA0;
}

double window_pdf(double t) {
  const double p = kTwoPi * t;
  return (kA0 - kA1 * std::cos(p) + kA2 * std::cos(2 * p) - kA3 * std::cos(3 * p)) / kA0;
}

// t in [0, 1/2] with window_cdf(t) = u for u in [0, 1/2]: Newton steps kept
// inside a shrinking bracket (bisection where a step leaves it; the density
// nearly vanishes at t = 0). The CDF is strictly increasing, so this
// converges; 60 iterations bound the work.
double inverse_half_cdf(double u) {
  double lo = 0, hi = 0.5, t = 0.25;
  for (int i = 0; i < 60; ++i) {
    const double f = window_cdf(t) - u;
    if (f > 0) hi = t;
    else lo = t;
    const double d = window_pdf(t);
    double next = d > 0 ? t - f / d : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (std::abs(next - t) < 1e-15) return next;
    t = next;
  }
  return t;
}

class BlackmanHarrisFilter final : public Filter {
 public:
  explicit BlackmanHarrisFilter(double r) : r_(r) {}
  std::string name() const override { return "blackmanharris"; }
  double radius() const override { return r_; }
  Vec2 sample(const Vec2& u) const override { return Vec2(warp(u.x()), warp(u.y())); }

 private:
  // Inverse CDF on [-r, r], mirrored so that the distribution is exactly symmetric.
  double warp(double u) const {
    const double t = inverse_half_cdf(u < 0.5 ? u : 1 - u);  // in [0, 1/2]
    const double x = r_ * (2 * t - 1);                         // in [-r, 0]
    return u < 0.5 ? x : -x;
  }
  double r_;
};
}  // namespace

LFSIM_EXPORT_PLUGIN(Filter, "rfilter", "blackmanharris", kDoc, [](const scenes::SceneNode& n, Builder&) {
  const double r = n.get_float("radius", 1.5);
  if (!(r > 0 && r <= 8)) n.fail(*n.find("radius"), "radius must lie in (0, 8] pixels");
  return std::make_shared<BlackmanHarrisFilter>(r);
});

}  // namespace lfsim::render
