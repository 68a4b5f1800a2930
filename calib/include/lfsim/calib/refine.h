// Sub-pixel corner refinement from the quad's four edges: sample many
// intensity profiles across each side in linear intensity, locate the 50 %
// crossing between the local black and white levels, fit a line per side,
// and intersect adjacent lines. Works on any image of a printed tag (no
// assumption about the renderer's pixel filter beyond symmetry).
#pragma once

#include <array>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "lfsim/calib/types.h"
#include "lfsim/core/camera.h"

namespace lfsim::calib {

struct GreyImage;

struct RefineOptions {
  // Profiles per side (spread along the middle 80 % of the side, away from
  // the corners, where the neighbouring side's blur would bias the crossing).
  int profiles_per_side = 0;  // 0: one per pixel of side length
  // Half-length (px) of each profile across the edge.
  double search_px = 3.0;
  // Reject the refinement when it moves a corner more than this (px).
  double max_shift_px = 3.0;
  // Sides shorter than this (px) are not refined (library corners kept).
  double min_side_px = 8.0;
  // Reject the refinement when the edge points scatter more than this (px RMS)
  // about a fitted side: an occluded or broken side.
  double max_edge_rms_px = 0.25;
  // Smallest black-to-white step (linear intensity) accepted on a side.
  double min_contrast = 0.05;
  // Lens model of the image (optional, not owned). When set, the side lines
  // are fitted in undistorted normalised coordinates (straight there, curved
  // in the image under distortion) and the corners re-distorted; otherwise
  // the lines are straight in pixels.
  const CameraModel* camera = nullptr;
  void Check() const;  // throws InputError
};

struct RefinedQuad {
  std::array<Vec2, 4> corners;
  std::array<double, 4> edge_rms_px{0, 0, 0, 0};
  // Covariance (px^2) of (x0, y0, x1, y1, ..., y3) for image noise of unit
  // sigma relative to the tag's contrast (independent pixels, sigma / (white
  // - black) = 1), propagated to first order from every pixel the fit reads:
  // the profiles across each side and the plateau readings its levels come
  // from. Each side's line has an offset and an angle error, and corner k
  // moves with both lines through it, so corners on one side are correlated.
  // The plateau levels are fitted once per side, so their noise moves the
  // whole side (it does not average out along it as the profiles' noise
  // does): on tags of 20-30 px, whose levels come from one row of pixels,
  // it is about half of a corner's variance. Times relative_noise^2: the
  // corners' covariance as the image's own noise predicts it (pixel noise
  // only; calibrate estimates the scale from the residuals, which also
  // carry the renderer's and the printing's errors).
  Eigen::Matrix<double, 8, 8> corner_cov_unit = Eigen::Matrix<double, 8, 8>::Identity();
  // The image noise sigma relative to the contrast, from the scatter of the
  // plateau readings about their fitted levels (0 on a noise-free image):
  // one figure for the quad, dark and bright plateaus pooled, so on renders
  // (whose bright plateaus are the noisier) it understates the bright
  // side's noise and overstates the dark's. Reported for inspection
  // (tests); calibrate's corner weights come from the residuals.
  double relative_noise = 0;
};

// `corners` in OpenCV pixels (any winding). Returns nullopt when a side
// cannot be located (too short, too few valid profiles, out of the image,
// or the result moved too far); the caller keeps the library corners. With
// `why`, a failure writes there the reason in a few words, naming the side
// or corner and the limit it broke (calibration.json's `refine_note`).
std::optional<RefinedQuad> refine_quad(const GreyImage& image, const std::array<Vec2, 4>& corners,
                                       const RefineOptions& options, std::string* why = nullptr);

}  // namespace lfsim::calib
