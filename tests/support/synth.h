// Test-only image synthesiser (lfsim_test_support) for the calib tests and
// benchmarks, independent of lfsim's renderer: grey images of AprilTags
// (direct and through mirror planes) with exact ground-truth corners, under
// three pixel filters.
//
//   kBox       exact area coverage: each pixel square's four corners are
//              unprojected onto the tag plane and the footprint polygon is
//              filtered exactly (scenes::TagMarker::average_reflectance).
//   kGaussian  supersampled Gaussian pixel filter (samples x samples over
//              +-3 sigma), as other renderers and real optics blur.
//   kBilinear  a texture of the code (texels_per_cell per cell) looked up with
//              bilinear filtering, samples x samples box samples per pixel.
//
// Pixels as docs/conventions.md (pixel (row i, col j) centre at x = j, y = i).
// Tags: the printed face looks along -z of the tag frame; a tag facing away
// is not drawn. Mirrors are infinite planes n . x = d: the image of a tag
// through a mirror is drawn at project(K, T_cam_world * M * X) (M =
// calib::reflection). There is no visibility logic: layers are painted in
// order (every direct tag, then every tag through mirror 0, 1, ...), then the
// occluders; set scenes up so that layers you care about do not overlap.
//
// Example:
//   SynthOptions o;  o.filter = PixelFilter::kGaussian;  o.noise_sigma = 2.0 / 255;
//   SynthTag t;  t.size = 0.1;  t.T_world_tag = tag_pose_cam(Vec3(0, 0, 1), 0, 0.3, 0);
//   SynthResult r = synthesize(CameraModel::pinhole(640, 480, 500, 500), Rigid3::Identity(), {t}, o);
//   r.image (linear + encoded), r.truth[0].corners_px (corner k = conventions.md order).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "lfsim/calib/dataset.h"
#include "lfsim/calib/types.h"
#include "lfsim/core/camera.h"

namespace lfsim::calib::test {

enum class PixelFilter { kBox, kGaussian, kBilinear };

struct SynthTag {
  std::string family = "tag36h11";
  int id = 0;
  double size = 0.1;    // side of the detected quad, metres
  double border = 0.0;  // extra white margin around the printed pattern, metres
  double black = 0.04;  // linear reflectance of black cells
  double white = 0.8;   // ... of white cells and the margin
  Rigid3 T_world_tag = Rigid3::Identity();
};

// An opaque axis-aligned rectangle in pixel coordinates (its edges, OpenCV
// convention), painted over everything with exact area coverage.
struct Occluder {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  double value = 0.3;  // linear intensity
};

struct SynthOptions {
  PixelFilter filter = PixelFilter::kBox;
  double background = 0.7;        // linear intensity where no tag is drawn
  double gaussian_sigma_px = 0.5; // kGaussian
  int samples = 8;                // per pixel axis (kGaussian, kBilinear)
  int texels_per_cell = 4;        // kBilinear texture resolution
  double noise_sigma = 0.0;       // additive Gaussian noise on linear intensity
  std::uint64_t seed = 1;         // noise (std::mt19937_64)
  // false: `linear` is the exact (noisy) float value; true: `linear` is the
  // 8-bit sRGB `encoded` value decoded again, as load_grey would give.
  bool linear_from_encoded = false;
  std::vector<Plane> mirrors;
  std::vector<Occluder> occluders;
  // Illumination: every pixel (tags, background, occluders) is multiplied by
  // 1 + illumination_gradient . (pixel - illumination_origin), evaluated at
  // the pixel centre (relative change per pixel; zero: uniform light).
  Vec2 illumination_gradient = Vec2::Zero();
  Vec2 illumination_origin = Vec2::Zero();
};

// Ground truth for one drawn layer (a tag, directly or through one mirror).
struct SynthTruth {
  int tag = -1;      // index into the tags argument
  int mirror = -1;   // index into options.mirrors, -1: direct view
  int id = -1;
  std::string family;
  std::array<Vec2, 4> corners_px;  // corner k (conventions.md order), OpenCV pixels
  bool projected = false;          // all four corners project (in front, valid radius)
  bool inside = false;             // ... and lie inside the image
  double shortest_side_px = 0;
};

struct SynthResult {
  GreyImage image;  // linear and 8-bit sRGB encoded
  std::vector<SynthTruth> truth;
};

SynthResult synthesize(const CameraModel& camera, const Rigid3& T_world_cam,
                       const std::vector<SynthTag>& tags, const SynthOptions& options);

// T_cam_tag for a tag centred at p_cam: identity rotation faces the camera
// upright (tag x along image x, y along image y); then rotated by yaw (about
// the tag's y axis), pitch (about x) and roll (about z), radians:
// R = Ry(yaw) * Rx(pitch) * Rz(roll).
Rigid3 tag_pose_cam(const Vec3& p_cam, double yaw, double pitch, double roll);

// 8-bit sRGB encoding of a linear intensity in [0, 1] (clamped), and back.
std::uint8_t srgb_encode(double linear);
double srgb_decode(std::uint8_t value);

}  // namespace lfsim::calib::test
