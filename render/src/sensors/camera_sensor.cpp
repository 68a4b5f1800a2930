#include "lfsim/render/base/sensor.h"

#include <atomic>
#include <mutex>

#include "lfsim/core/error.h"
#include "lfsim/render/registry.h"
#include "sensors.h"

namespace lfsim::render {

struct CameraSensor::CentreTable {
  // Built on first use under the mutex; `ready` makes later calls a single
  // acquire load (std::call_once sets up thread-local state on every call).
  std::atomic<bool> ready{false};
  std::mutex mutex;
  std::vector<Vec3> dirs;     // world frame, unit
  std::vector<char> valid;
};

CameraSensor::CameraSensor(const CameraModel& model, const Rigid3& T_world_cam)
    : model_(model), T_world_cam_(T_world_cam), centres_(std::make_shared<CentreTable>()) {
  model_.Check();
}

void CameraSensor::build_centre_table() const {
  CentreTable& t = *centres_;
  const std::size_t n = static_cast<std::size_t>(model_.width) * model_.height;
  t.dirs.resize(n);
  t.valid.resize(n);
  for (int yy = 0; yy < model_.height; ++yy)
    for (int xx = 0; xx < model_.width; ++xx) {
      const auto d = model_.unproject(Vec2(xx, yy));
      const std::size_t k = static_cast<std::size_t>(yy) * model_.width + xx;
      t.valid[k] = d.has_value();
      if (d) t.dirs[k] = T_world_cam_.linear() * *d;
    }
  t.ready.store(true, std::memory_order_release);
}

std::optional<Ray> CameraSensor::ray_for_pixel_centre(int x, int y) const {
  if (!model_.has_distortion()) return ray_for_pixel(Vec2(x, y));
  CentreTable& t = *centres_;
  if (!t.ready.load(std::memory_order_acquire)) {
    std::lock_guard<std::mutex> lock(t.mutex);
    if (!t.ready.load(std::memory_order_relaxed)) build_centre_table();
  }
  const std::size_t k = static_cast<std::size_t>(y) * model_.width + x;
  if (!t.valid[k]) return std::nullopt;
  Ray r;
  r.o = T_world_cam_.translation();
  r.d = t.dirs[k];
  return r;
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
