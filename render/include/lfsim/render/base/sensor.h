// Sensor interface. Pixel coordinates are OpenCV's (DESIGN.md): the centre of
// pixel (row i, column j) is at (x=j, y=i).
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <vector>
#include <optional>
#include <string>

#include "lfsim/core/camera.h"
#include "lfsim/render/types.h"

namespace lfsim::render {

class Filter;

struct FilmSpec {
  int width = 768;
  int height = 576;
  std::shared_ptr<const Filter> filter;  // never null after loading
};

struct SamplerSpec {
  int sample_count = 4;
  std::uint64_t seed = 0;
};

class Sensor {
 public:
  virtual ~Sensor() = default;
  // The ray through a (continuous) pixel position; nullopt where the camera
  // model has no preimage (beyond the distortion's valid radius).
  virtual std::optional<Ray> ray_for_pixel(const Vec2& pixel) const = 0;
  // The ray through the centre of pixel (x, y); sensors may cache these.
  virtual std::optional<Ray> ray_for_pixel_centre(int x, int y) const {
    return ray_for_pixel(Vec2(x, y));
  }
  // The rays through the four corners of pixel (x, y) (types.h); false when
  // a corner has no preimage.
  virtual bool pixel_footprint(int x, int y, PixelFootprint* fp) const;
  // The pinhole + distortion model and pose, for every sensor that is one.
  virtual const CameraModel* camera_model() const { return nullptr; }
  virtual Rigid3 T_world_cam() const = 0;

  FilmSpec film;
  SamplerSpec sampler;
};

// A sensor described by the shared camera model (core/camera.h): Mitsuba's
// perspective sensor and the OpenCV extension both become one.
class CameraSensor final : public Sensor {
 public:
  CameraSensor(const CameraModel& model, const Rigid3& T_world_cam);
  std::optional<Ray> ray_for_pixel(const Vec2& pixel) const override;
  // Pixel-centre directions are unprojected once per sensor (the Newton
  // solve of a distorted model costs more than tracing the ray).
  std::optional<Ray> ray_for_pixel_centre(int x, int y) const override;
  // Corner directions come from a table shared by every sensor with the
  // same intrinsics (a rig's views), built once in parallel.
  bool pixel_footprint(int x, int y, PixelFootprint* fp) const override;
  struct CornerTable;
  const CameraModel* camera_model() const override { return &model_; }
  Rigid3 T_world_cam() const override { return T_world_cam_; }

 private:
  CameraModel model_;
  Rigid3 T_world_cam_;
  struct CentreTable;
  std::shared_ptr<CentreTable> centres_;
  void build_centre_table() const;
  struct CornerState;
  std::shared_ptr<CornerState> corners_;
};

}  // namespace lfsim::render
