// Stage 8, last step (docs/calibration.md "Consistency check"): does each
// view's fit agree with the corner noise model? A view whose whitened
// residuals exceed their degrees of freedom by orders of magnitude (tag
// sizes in millimetres, tag frames turned by 180 degrees, a wrong marker
// map) is `inconsistent`, not `ok`, and a second method (the view's PnP
// redone under a few hypotheses) names the likely cause where it is evident.
//
// Internal interface of lfsim_calib (calibrate.cpp and
// tests/calib/consistency_test.cpp); not part of the library's public API.
#pragma once

#include <string>
#include <vector>

#include "lfsim/calib/internal/noise_model.h"
#include "lfsim/calib/types.h"
#include "lfsim/core/camera.h"

namespace lfsim::calib {

struct ConsistencyOptions {
  // chi2 / dof above this: inconsistent. 25 is a per-coordinate RMS of 5
  // sigma; for 2 degrees of freedom (one tag) its p-value is e^-25 = 1e-11,
  // for more it is smaller still, so no view of data that fit the model is
  // ever flagged.
  double max_chi2_per_dof = 25;
  // Each detection is whitened with its class's sigma (NoiseModel, in px),
  // clamped to [floor, cap]. The cap matters when every view is wrong: the
  // estimated sigma then grows with the residuals and would absolve them;
  // the caps lie far above the corner noise measured on renders
  // (refined 0.0075-0.0096 px, library 0.13-0.15 px, noise_model.h). The floor keeps a view of noise-free renders, whose sigma is
  // a few thousandths of a pixel, from being flagged for a residual far
  // below any practical accuracy.
  double refined_sigma_floor_px = 0.05, refined_sigma_cap_px = 0.5;
  double library_sigma_floor_px = 0.25, library_sigma_cap_px = 2.0;
};

struct ViewConsistency {
  bool checked = false;     // false: no residual degrees of freedom (2 x corners <= 6)
  bool consistent = true;
  int corners = 0, dof = 0;  // dof = 2 x corners - 6
  double chi2 = 0;
  std::string note;          // for an inconsistent view: the figures
};

// One view's residuals (DetectionResidual::r, predicted - observed) against
// the noise model; sigma_px is the bundle adjustment's weight-1 sigma
// (BundleResult::sigma_px).
ViewConsistency check_view_consistency(const std::vector<DetectionResidual>& residuals, const NoiseModel& noise,
                                       double sigma_px, const ConsistencyOptions& options = {});

// The evident cause of an inconsistent view with a known marker map, or ""
// when none is: the view's multi-tag PnP redone with every tag size divided
// by 1000 (millimetres) or 100 (centimetres), with the sizes of 1 m or more
// divided by 1000 (a map that mixes units), and with every tag's corners
// renumbered by each symmetry of the square (tag frame axes turned or
// flipped); a hypothesis that lowers the PnP RMS tenfold is named.
// `markers` is the dataset's list (its index k names markers.tags[k]).
std::string diagnose_inconsistent_view(const CameraModel& camera, const std::vector<TagDetection>& detections,
                                       const std::vector<MarkerInfo>& markers);

}  // namespace lfsim::calib
