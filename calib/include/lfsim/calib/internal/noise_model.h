// Stage 8 of docs/calibration.md: the corner noise model and outlier
// rejection.
//
// A corner's noise depends on its detection's class: the tag's shortest side
// in the image (corners of small tags are far noisier than those of large
// ones) and whether the corners were refined or are the library's. Library
// corners are 15x noisier than refined ones (measured on the rendered grid:
// 0.13-0.15 px against 0.0075-0.0096 px); in one class with them, the library
// corners took a refined corner's weight and spoiled the poses while their
// residuals inflated the refined corners' sigma (grid translation 0.029 mm and
// mean d2 13.5 before the split, 0.011 mm and 4.1 after).
//
// Units: every sigma here is relative, in units of the common sigma that the
// bundle adjustment estimates for a weight-1 corner (BundleResult::sigma_px).
//
// Internal interface of lfsim_calib (calibrate.cpp and tests/calib/noise_model_test.cpp);
// not part of the library's public API.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "lfsim/calib/types.h"
#include "lfsim/core/json.h"

namespace lfsim::calib {

using Mat8 = Eigen::Matrix<double, 8, 8>;
using Vec8 = Eigen::Matrix<double, 8, 1>;

// One used detection's corner residuals under a solution, predicted minus
// observed, (x0, y0, ..., x3, y3), and the view it belongs to.
struct DetectionResidual {
  const TagDetection* detection = nullptr;
  int view = 0;
  Vec8 r = Vec8::Zero();
};

class NoiseModel {
 public:
  // Classes: kSizes bins of the shortest side, [kSideClassPx[i],
  // kSideClassPx[i + 1]) px, refined (class i) or library (kSizes + i).
  static constexpr int kSizes = 4;
  static constexpr int kClasses = 2 * kSizes;
  static constexpr double kSideClassPx[kSizes + 1] = {0, 30, 40, 60, 1e300};
  // A class with fewer detections takes the pooled sigma of its kind
  // (refined or library, all sizes); a kind with fewer takes the other
  // kind's, times (library) or divided by (refined) this ratio (measured:
  // library corners 15x noisier on lfsim's renders, 10x on renders with a
  // Blackman-Harris filter); with neither, the pooled sigma.
  static constexpr int kMinClassDetections = 8;
  static constexpr double kLibraryToRefinedSigma = 15.0;

  // correlated_corners: refined detections carry the 8 x 8 shape of their
  // side fits (CalibrateOptions::correlated_corners); false: every corner
  // is independent.
  explicit NoiseModel(bool correlated_corners = true);

  static int class_of(const TagDetection& d);
  // Relative sigma of class c (1 until estimate() or assume_kind_ratio(),
  // and for a small class).
  double class_sigma(int c) const { return class_sigma_[c]; }
  // Detections of class c counted by the last estimate().
  int class_count(int c) const { return class_count_[c]; }
  // The bundle adjustment's weight of an independent corner: 1 / its class's sigma.
  double weight(const TagDetection& d) const { return 1.0 / class_sigma_[class_of(d)]; }

  // Correlated corners: a refined detection's corner covariance has the
  // shape of its side fits (TagDetection::corner_cov_unit), scaled so that
  // the median refined detection's mean corner variance is 1. The scale is
  // taken from `used` (the detections of the next solve); with no refined
  // detection, or a degenerate median, the previous scale is kept.
  void update_shape_scale(const std::vector<const TagDetection*>& used);
  double shape_scale() const { return shape_scale_; }
  // S = L^-1 with L L^T the detection's scaled shape; nullopt for library
  // corners, without correlated corners, or when the shape is not positive
  // definite (the corners are then independent).
  std::optional<Mat8> shape_whitening(const TagDetection& d) const;

  // A detection's squared residual whitened by its shape (4 corners' worth).
  double whitened_sq(const TagDetection& d, const Vec8& r) const;
  // Per corner: the norm of its residual whitened by its own 2 x 2 block of
  // the shape, divided by its class sigma (an order-free score for
  // outliers). Their squares sum to the detection's whitened chi-square only
  // for independent corners, so estimate() uses whitened_sq.
  std::array<double, 4> corner_scores(const TagDetection& d, const Vec8& r) const;

  // Before any residual (the first solve's weights): refined classes 1,
  // library classes kLibraryToRefinedSigma, the measured ratio between the
  // kinds, instead of weighting both alike.
  void assume_kind_ratio();

  // Each class's sigma from the residuals of the previous solution (in
  // units of the pooled sigma of all of them; a small class: see
  // kMinClassDetections). Counts are always updated;
  // with no or all-zero residuals the sigmas are kept.
  void estimate(const std::vector<DetectionResidual>& residuals);

  // Outliers (a corner refined onto the wrong edge, a partly occluded tag):
  // indices into `residuals` of the detections whose worst corner score
  // exceeds 5 robust sigmas of all corner scores (at least 0.05), worst
  // first, at most a tenth of the detections and never a view's last one.
  // Mirrored detections: at most one per facet in a call, and never a
  // facet's last one. A facet's few tags share its plane, so one bad tag
  // moves the plane and raises its neighbours' residuals: their scores are
  // evidence only after the solve without it (the next pass).
  // None with fewer than 16 corners.
  std::vector<int> select_outliers(const std::vector<DetectionResidual>& residuals) const;

  // calibration.json `solver.noise_model`: one entry per class, sigma in
  // px for the common sigma `sigma_px` (null for an empty class).
  Json to_json(double sigma_px) const;

  // Priors (noise_prior.cpp). Residuals estimate the corner noise only where
  // the data leave enough residual degrees of freedom: when a detection's
  // six pose parameters are its own (a tag of an estimated layout seen in
  // one view), its residuals keep 2 of its 8 dimensions and any corner bias
  // that looks like a pose (a print scale, a blur that moves every edge
  // alike) is absorbed whole. A class (or the pooled classes of fewer than
  // kMinClassDetections) whose residual dof is under kMinClassDof or under
  // kMinRedundancy of its residuals takes the conservative prior sigma
  // kPriorSigmaPx (refined classes by shortest side, then library ones), or
  // its dof-corrected estimate when larger. The prior is the corner error
  // (RMS per coordinate, px) of hard renders, with margin: refined corners
  // 0.02-0.05 px under a 0.8 px Gaussian filter, bilinear texture lookups
  // and image noise on the test synthesiser, 0.063 px median on path-traced
  // images with a 1.5 px Blackman-Harris filter (other renderer), and a tag
  // printed 1 % too large moves a 45 px tag's corners by 0.16 px; library
  // corners 0.13-0.15 px on the rendered grid.
  static constexpr double kPriorSigmaPx[kClasses] = {0.2, 0.15, 0.12, 0.1, 0.6, 0.5, 0.4, 0.3};
  static constexpr double kMinClassDof = 16;
  static constexpr double kMinRedundancy = 0.5;
  // Per class: the residual degrees of freedom of its detections (each
  // detection's 8 residuals minus its share of the free parameters it
  // depends on) and its residual count.
  struct Redundancy {
    std::array<double, kClasses> dof{}, residuals{};
  };
  // After estimate(), from the same residuals. With any class on its prior
  // every class sigma becomes absolute (px, the dof-corrected estimate or the
  // prior) and common_sigma_px() is 1: the bundle adjustment's covariances are
  // then scaled by 1 (BundleOptions::fixed_sigma_px), not by the posterior.
  void apply_priors(const std::vector<DetectionResidual>& residuals, const Redundancy& redundancy);
  bool prior_mode() const { return prior_mode_; }
  bool on_prior(int c) const { return on_prior_[c]; }
  // The px sigma of a weight-1 corner: 1 in prior mode, else the posterior.
  double common_sigma_px(double posterior_px) const { return prior_mode_ ? 1.0 : posterior_px; }
  // Why the priors were taken (empty without): for calibration.json and the summary.
  const std::string& prior_note() const { return prior_note_; }

 private:
  double small_class_sigma(int c, const std::array<double, kClasses>& sq, double pooled) const;

  bool correlated_corners_;
  std::array<double, kClasses> class_sigma_;
  std::array<int, kClasses> class_count_{};
  double shape_scale_ = 1.0;
  bool prior_mode_ = false;
  std::array<bool, kClasses> on_prior_{};
  std::string prior_note_;
};

}  // namespace lfsim::calib
