#pragma once

#include <memory>

#include "lfsim/render/base/sensor.h"
#include "lfsim/render/base/filter.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {
// The film and sampler children every sensor plugin carries (Mitsuba layout).
void read_film_and_sampler(const scenes::SceneNode& n, Builder& b, Sensor& sensor);

// Mitsuba's perspective and thinlens cameras: the shared pinhole model with
// near and far clip distances along z, and an optional thin lens of radius
// `aperture` focused on the plane z = `focus` (camera frame). With aperture 0
// it is exactly the pinhole (no lens sample is drawn).
class ProjectiveSensor final : public Sensor {
 public:
  ProjectiveSensor(CameraSensor inner, double near_z, double far_z, double aperture = 0, double focus = 1)
      : inner_(std::move(inner)), near_(near_z), far_(far_z), aperture_(aperture), focus_(focus) {}
  std::optional<Ray> ray_for_pixel(const Vec2& pixel) const override { return clip(inner_.ray_for_pixel(pixel)); }
  std::optional<Ray> ray_for_pixel_centre(int x, int y) const override {
    return clip(inner_.ray_for_pixel_centre(x, y));
  }
  void rays_for_pixel_centres(int y, int x0, int x1, Ray* rays, bool* ok) const override {
    inner_.rays_for_pixel_centres(y, x0, x1, rays, ok);
    for (int i = 0; i < x1 - x0; ++i)
      if (ok[i]) rays[i] = *clip(rays[i]);
  }
  bool needs_lens_sample() const override { return aperture_ > 0; }
  std::optional<Ray> ray_for_sample(const Vec2& pixel, const Vec2& lens) const override;
  // Corner rays through the lens centre bound the pixel only for a pinhole
  // (then the corner rays of ray_for_pixel, as perspective always had).
  bool pixel_footprint(int x, int y, PixelFootprint* fp) const override {
    return aperture_ == 0 && Sensor::pixel_footprint(x, y, fp);
  }
  const CameraModel* camera_model() const override { return inner_.camera_model(); }
  Rigid3 T_world_cam() const override { return inner_.T_world_cam(); }
  double aperture_radius() const { return aperture_; }
  double focus_distance() const { return focus_; }

 private:
  std::optional<Ray> clip(std::optional<Ray> r) const;
  CameraSensor inner_;
  double near_, far_, aperture_, focus_;
};

// fov, fov_axis, to_world, near_clip, far_clip, film and sampler, as
// perspective reads them; the lens is added by the caller (thinlens).
std::shared_ptr<ProjectiveSensor> read_projective(const scenes::SceneNode& n, Builder& b, double aperture,
                                                  double focus_distance);
}  // namespace lfsim::render
