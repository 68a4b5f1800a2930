#include "lfsim/render/base/sensor.h"

#include "lfsim/core/error.h"
#include "lfsim/render/registry.h"
#include "sensors.h"

namespace lfsim::render {

CameraSensor::CameraSensor(const CameraModel& model, const Rigid3& T_world_cam)
    : model_(model), T_world_cam_(T_world_cam) {
  model_.Check();
}

std::optional<Ray> CameraSensor::ray_for_pixel(const Vec2& pixel) const {
  const std::optional<Vec3> d_cam = model_.unproject(pixel);
  if (!d_cam) return std::nullopt;
  Ray r;
  r.o = T_world_cam_.translation();
  r.d = (T_world_cam_.linear() * *d_cam).normalized();
  return r;
}

void read_film_and_sampler(const scenes::SceneNode& n, Builder& b, Sensor& sensor) {
  if (auto film = n.child_of("film")) {
    sensor.film = *b.create<FilmSpec>(film);
  } else {
    sensor.film = FilmSpec{};
    sensor.film.filter = default_filter();
  }
  if (auto s = n.child_of("sampler")) sensor.sampler = *b.create<SamplerSpec>(s);
}

}  // namespace lfsim::render
