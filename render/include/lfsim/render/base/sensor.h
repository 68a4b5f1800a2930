// Sensor interface. Pixel coordinates are OpenCV's (docs/design.md): the centre of
// pixel (row i, column j) is at (x=j, y=i).
#pragma once

#include <algorithm>
#include <atomic>
#include <memory>
#include <mutex>
#include <vector>
#include <optional>
#include <string>

#include "lfsim/core/camera.h"
#include "lfsim/core/error.h"
#include "lfsim/render/types.h"

namespace lfsim::render {

class Filter;

// What the output image holds per pixel (hdrfilm's pixel_format). Alpha is
// the share of a pixel's camera samples whose ray hits a surface; Y is the
// luminance of linear sRGB, X, Y, Z the CIE 1931 coordinates of linear sRGB
// (D65 white).
enum class PixelFormat { Rgb, Rgba, Luminance, LuminanceAlpha, Xyz, Xyza };
inline bool has_alpha(PixelFormat f) {
  return f == PixelFormat::Rgba || f == PixelFormat::LuminanceAlpha || f == PixelFormat::Xyza;
}

struct FilmSpec {
  int width = 768;
  int height = 576;
  // Crop window (hdrfilm's crop_*): the image holds film pixels
  // [crop_x, crop_x + crop_width) x [crop_y, crop_y + crop_height); rays are
  // those of the full film. A width or height of 0 means the whole film.
  int crop_x = 0, crop_y = 0, crop_width = 0, crop_height = 0;
  PixelFormat pixel_format = PixelFormat::Rgb;
  SourceLocation pixel_format_where;  // for errors found at render time
  bool exr_half = false;  // component_format float16: EXR written as half floats
  std::shared_ptr<const Filter> filter;  // never null after loading
  int window_width() const { return crop_width > 0 ? crop_width : width; }
  int window_height() const { return crop_height > 0 ? crop_height : height; }
};

struct SamplerSpec {
  int sample_count = 4;
  std::uint64_t seed = 0;
};

// Rays as arrays, one per quantity (the aov pass's packets): element i of
// each is ray i; ok[i] is 0 where there is no ray.
struct RayArrays {
  double *ox, *oy, *oz, *dx, *dy, *dz, *tmin, *tmax;
  char* ok;
};

class Sensor {
 public:
  virtual ~Sensor() = default;
  // The ray through a (continuous) pixel position; nullopt where the camera
  // model has no preimage (beyond the distortion's valid radius).
  virtual std::optional<Ray> ray_for_pixel(const Vec2& pixel) const = 0;
  // Sensors with an aperture (thinlens) take a 2-D lens sample in [0, 1)^2
  // per camera ray; callers draw it only when this is true, so that pinhole
  // sensors consume no extra sampler dimensions.
  virtual bool needs_lens_sample() const { return false; }
  // The ray through a pixel position and the point of the lens that `lens`
  // maps to; pinhole sensors ignore the lens sample.
  virtual std::optional<Ray> ray_for_sample(const Vec2& pixel, const Vec2& lens) const {
    return ray_for_pixel(pixel);
  }
  // The rays through (x, y) + offsets[i] for i < n, as ray_for_pixel gives
  // them (rays[i] nullopt where it gives none): the camera samples of one
  // pixel (offsets within the filter's radius), solved for together.
  virtual void rays_for_pixel_samples(int x, int y, const Vec2* offsets, int n, std::optional<Ray>* rays) const;
  // The ray through the centre of pixel (x, y); sensors may cache these.
  virtual std::optional<Ray> ray_for_pixel_centre(int x, int y) const {
    return ray_for_pixel(Vec2(x, y));
  }
  // The rays through the centres of pixels x0 .. x1 - 1 of row y, exactly
  // as ray_for_pixel_centre gives them one by one (ok[i] false where there
  // is none): one virtual call per row of a tile (the aov pass).
  virtual void rays_for_pixel_centres(int y, int x0, int x1, Ray* rays, bool* ok) const;
  // The same rays as arrays (ray x - x0 of the row at index x - x0); where ok
  // is 0 the other elements are unspecified.
  virtual void centre_ray_arrays(int y, int x0, int x1, const RayArrays& out) const;
  // The rays through the four corners of pixel (x, y) (types.h); false when
  // a corner has no preimage.
  virtual bool pixel_footprint(int x, int y, PixelFootprint* fp) const;
  // The pinhole + distortion model and pose, for every sensor that is one
  // (a thin lens images its focus plane as this pinhole does); nullptr for
  // sensors without one (orthographic).
  virtual const CameraModel* camera_model() const { return nullptr; }
  // The camera frame (OpenCV axes): AOV depth is z in it.
  virtual Rigid3 T_world_cam() const = 0;

  FilmSpec film;
  SamplerSpec sampler;
  std::string plugin = "camera";  // the scene plugin that made it, for messages
};

// A sensor described by the shared camera model (core/camera.h): Mitsuba's
// perspective sensor and the OpenCV extension both become one.
class CameraSensor final : public Sensor {
 public:
  CameraSensor(const CameraModel& model, const Rigid3& T_world_cam);
  std::optional<Ray> ray_for_pixel(const Vec2& pixel) const override;
  // With distortion: Newton from the pixel centre's preimage and its
  // Jacobian to the same 1e-12 px as CameraModel::undistort (whose radial
  // seed and damped search cost several times more), one full undistortion
  // per pixel, the samples' Newton in SIMD (exact, aov_kernels.h); where
  // that does not converge, ray_for_pixel.
  void rays_for_pixel_samples(int x, int y, const Vec2* offsets, int n, std::optional<Ray>* rays) const override;
  // Pixel-centre directions are unprojected once per sensor (the Newton
  // solve of a distorted model costs more than tracing the ray).
  std::optional<Ray> ray_for_pixel_centre(int x, int y) const override;
  void rays_for_pixel_centres(int y, int x0, int x1, Ray* rays, bool* ok) const override;
  // In SIMD from the centre table (aov_kernels.h), bit for bit these rays.
  void centre_ray_arrays(int y, int x0, int x1, const RayArrays& out) const override;
  // Corner directions come from a table shared by every sensor with the
  // same intrinsics (a rig's views), built once in parallel.
  bool pixel_footprint(int x, int y, PixelFootprint* fp) const override;
  struct CornerTable;
  struct CentreTable;
  const CameraModel* camera_model() const override { return &model_; }
  // The view's pose (AOV depth is z in it), whatever the row poses.
  Rigid3 T_world_cam() const override { return T_world_cam_; }
  // Rolling shutter: one pose per image row (model height of them). A ray
  // through film position (x, y) leaves from the pose of row round(y),
  // clamped to the image; centre rays and footprints of pixel (x, y) from
  // row y's. Without row poses (the default) every row is at T_world_cam.
  void set_row_poses(std::vector<Rigid3> T_world_cam_rows);

 private:
  const Rigid3& row_pose(int y) const {
    return rows_.empty() ? T_world_cam_ : rows_[static_cast<std::size_t>(std::clamp(y, 0, model_.height - 1))];
  }
  const Rigid3& film_pose(double y) const;
  CameraModel model_;
  Rigid3 T_world_cam_;
  std::vector<Rigid3> rows_;
  // Camera-frame centre directions, shared (like the corner table) by every
  // sensor with the same intrinsics: a rig's views unproject them once.
  struct CentreState;
  std::shared_ptr<CentreState> centres_;
  const CentreTable& centre_table() const;
  bool distorted_;  // model_.has_distortion(), asked once
  double s_local_;  // rays_for_pixel_samples' Newton accepts x^2 + y^2 below this (inside the valid radius)
  struct CornerState;
  std::shared_ptr<CornerState> corners_;
};

}  // namespace lfsim::render
