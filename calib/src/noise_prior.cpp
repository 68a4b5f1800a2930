// The corner noise priors of the noise model (noise_model.h "Priors";
// docs/calibration.md "Honest uncertainty").
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "lfsim/calib/internal/noise_model.h"

namespace lfsim::calib {

void NoiseModel::apply_priors(const std::vector<DetectionResidual>& residuals, const Redundancy& redundancy) {
  prior_mode_ = false;
  on_prior_.fill(false);
  prior_note_.clear();
  std::array<double, kClasses> sq{};
  std::array<int, kClasses> count{};
  for (const DetectionResidual& x : residuals) {
    const int c = class_of(*x.detection);
    sq[c] += whitened_sq(*x.detection, x.r);
    ++count[c];
  }
  // The classes too small for a sigma of their own share the pooled one.
  double all_sq = 0, all_dof = 0, all_res = 0;
  for (int c = 0; c < kClasses; ++c) all_sq += sq[c], all_dof += redundancy.dof[c], all_res += redundancy.residuals[c];
  if (all_res <= 0) return;
  const auto too_few = [](double dof, double res) { return dof < kMinClassDof || dof < kMinRedundancy * res; };
  const bool pooled_on_prior = too_few(all_dof, all_res);
  const double pooled_px = all_dof > 0 ? std::sqrt(all_sq / all_dof) : 0.0;
  std::array<double, kClasses> estimate_px{};
  for (int c = 0; c < kClasses; ++c) {
    if (count[c] == 0) continue;
    const bool own = count[c] >= kMinClassDetections;
    estimate_px[c] = own ? (redundancy.dof[c] > 0 ? std::sqrt(sq[c] / redundancy.dof[c]) : 0.0) : pooled_px;
    on_prior_[c] = own ? too_few(redundancy.dof[c], redundancy.residuals[c]) : pooled_on_prior;
    prior_mode_ = prior_mode_ || on_prior_[c];
  }
  if (!prior_mode_) return;
  std::string classes;
  for (int c = 0; c < kClasses; ++c) {
    class_sigma_[c] = count[c] == 0 ? kPriorSigmaPx[c]
                      : on_prior_[c] ? std::max(kPriorSigmaPx[c], estimate_px[c])
                                     : std::max(estimate_px[c], 1e-6);
    if (!on_prior_[c]) continue;
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s%s corners, shortest side from %g px: %.3g px (estimate %.3g px)",
                  classes.empty() ? "" : "; ", c < kSizes ? "refined" : "library", kSideClassPx[c % kSizes],
                  class_sigma_[c], estimate_px[c]);
    classes += buf;
  }
  char buf[300];
  std::snprintf(buf, sizeof buf,
                "corner noise not estimated from the residuals: %.0f residual degrees of freedom of %.0f residuals "
                "(at least %g and %g %% needed), so the conservative prior sigma is used: ",
                all_dof, all_res, kMinClassDof, 100 * kMinRedundancy);
  prior_note_ = buf + classes;
}

}  // namespace lfsim::calib
