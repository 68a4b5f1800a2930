// gaussian: separable Gaussian truncated at 4 standard deviations (Mitsuba's
// default reconstruction filter).
static const char* kDoc = R"(gaussian  (rfilter)
  stddev   float   standard deviation, pixels (support 4 stddev)   default 0.5
Example: <rfilter type="gaussian"><float name="stddev" value="0.5"/></rfilter>)";

#include <cmath>

#include "lfsim/render/base/filter.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

// Inverse standard normal CDF (Acklam's rational approximation, relative
// error below 1.15e-9: far below anything a sample distribution can show).
double inverse_normal_cdf(double p) {
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                             1.383577518672690e+02, -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01, -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00, 2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  double x;
  if (p < 0.02425) {
    const double q = std::sqrt(-2 * std::log(p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  } else if (p <= 1 - 0.02425) {
    const double q = p - 0.5, r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
  } else {
    const double q = std::sqrt(-2 * std::log(1 - p));
    x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  return x;
}

class GaussianFilter final : public Filter {
 public:
  explicit GaussianFilter(double s) : s_(s) {
    lo_ = 0.5 * std::erfc(4.0 / std::sqrt(2.0));  // Phi(-4)
  }
  std::string name() const override { return "gaussian"; }
  double radius() const override { return 4 * s_; }
  Vec2 sample(const Vec2& u) const override { return Vec2(warp(u.x()), warp(u.y())); }

 private:
  double warp(double u) const {
    // Truncated normal on [-4s, 4s] by inverting the CDF.
    const double p = lo_ + u * (1 - 2 * lo_);
    return s_ * inverse_normal_cdf(p);
  }
  double s_, lo_;
};
}  // namespace

LFSIM_EXPORT_PLUGIN(Filter, "rfilter", "gaussian", kDoc, [](const scenes::SceneNode& n, Builder&) {
  const double s = n.get_float("stddev", 0.5);
  if (!(s > 0 && s <= 2)) n.fail(*n.find("stddev"), "stddev must lie in (0, 2] pixels");
  return std::make_shared<GaussianFilter>(s);
});

}  // namespace lfsim::render
