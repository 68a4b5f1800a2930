// A renderable scene: shapes in an Embree scene built once and reused for
// every render, emitters, the sensor and the chosen integrator.
//
// Embree geometry ids: shape i of shapes() (scene order) is top-level
// geometry i. An instance is top-level geometry too; its group's shapes live
// in one Embree scene per group, built once at commit(), under ids from
// shapes().size() upward, distinct across groups, so that a group-local id
// is never taken for a top-level one.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <embree3/rtcore.h>

#include "lfsim/render/base/emitter.h"
#include "lfsim/render/base/integrator.h"
#include "lfsim/render/base/sensor.h"
#include "lfsim/render/base/shape.h"
#include "lfsim/scenes/loader.h"
#include "lfsim/scenes/scene_desc.h"

namespace lfsim::render {

class ShapeGroup;

class Scene {
 public:
  Scene();
  ~Scene();
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;

  // Nearest hit along the ray, recomputed in double precision.
  bool intersect(const Ray& ray, SurfaceInteraction* si) const;
  // True when something blocks the segment from ray.o over (tmin, tmax).
  bool occluded(const Ray& ray) const;
  // Completes an Embree hit (from a packet) in double precision. geom_id and
  // prim_id are Embree's top-level ids, or a SurfaceInteraction's
  // shape_index and prim_index (for an instance: the group's primitive). A
  // hit through an instance needs the overload below with Embree's instID.
  bool finish_hit(const Ray& ray, unsigned geom_id, unsigned prim_id, float t, SurfaceInteraction* si) const;
  // The same with Embree's instID[0] (RTC_INVALID_GEOMETRY_ID: no instance).
  bool finish_hit(const Ray& ray, unsigned inst_id, unsigned geom_id, unsigned prim_id, float t,
                  SurfaceInteraction* si) const;
  // Embree scene, for packet tracing (the aov integrator, benchmarks).
  RTCScene embree_scene() const { return scene_; }

  const std::vector<std::shared_ptr<Shape>>& shapes() const { return shapes_; }
  const std::vector<std::shared_ptr<Emitter>>& emitters() const { return emitters_; }
  const Emitter* environment() const { return environment_; }
  const Sensor& sensor() const { return *sensor_; }
  Sensor& sensor() { return *sensor_; }
  bool has_delta_bsdf() const;
  // Any marker shape: camera rays then carry pixel footprints (types.h).
  bool has_markers() const { return has_markers_; }

  // Integrator from the scene file (or "auto"), and the integrator name the
  // scene asked for.
  std::shared_ptr<Integrator> integrator;
  std::string integrator_name = "auto";
  std::filesystem::path source;

  // Assembly (scene builder).
  void add_shape(std::shared_ptr<Shape> shape);
  void add_emitter(std::shared_ptr<Emitter> emitter);
  void set_sensor(std::shared_ptr<Sensor> sensor) { sensor_ = std::move(sensor); }
  void commit();  // builds the Embree BVH
  Vec3 bounds_min() const { return bmin_; }
  Vec3 bounds_max() const { return bmax_; }

  // Embree geometries this scene created: one per top-level shape and
  // instance, and each group's shapes once, however often instanced.
  std::size_t embree_geometry_count() const { return embree_geometries_; }
  std::size_t embree_group_scene_count() const { return groups_.size(); }
  // Bytes Embree holds for this scene (its device's memory monitor).
  std::int64_t embree_memory_bytes() const { return embree_bytes_.load(); }

 private:
  static bool embree_memory(void* user, ssize_t bytes, bool post);
  bool finish_instance_hit(const Ray& ray, unsigned inst_id, unsigned local_id, unsigned prim_id, float t,
                           SurfaceInteraction* si) const;
  struct GroupScene {
    const ShapeGroup* group = nullptr;
    RTCScene scene = nullptr;
    unsigned first_id = 0;  // Embree id of the group's first shape
  };
  std::vector<GroupScene> groups_;
  std::vector<unsigned> local_group_;   // per group-local id - first_local_id_: index into groups_
  unsigned first_local_id_ = 0;
  std::vector<unsigned> pending_instances_;  // top-level ids attached at commit()
  std::size_t embree_geometries_ = 0;
  std::atomic<std::int64_t> embree_bytes_{0};
  static void embree_error(void* user, RTCError code, const char* str);
  std::mutex embree_mutex_;
  std::string embree_error_;
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
  std::vector<std::shared_ptr<Shape>> shapes_;
  std::vector<std::shared_ptr<Emitter>> emitters_;
  const Emitter* environment_ = nullptr;
  std::shared_ptr<Sensor> sensor_;
  Vec3 bmin_ = Vec3::Zero(), bmax_ = Vec3::Zero();
  bool has_markers_ = false;
};

struct SceneOptions {
  scenes::LoadOptions load;
  std::string integrator_override;  // empty = the file's
  int spp_override = 0;             // 0 = the file's
  long long seed_override = -1;     // the sampler's seed; -1 = the file's
};

// Loads a scene file (or built-in name) and instantiates every plugin.
// InputError (exit 2) for anything wrong with the file.
std::unique_ptr<Scene> load_scene(const std::string& scene_argument,
                                  const SceneOptions& options = {});
std::unique_ptr<Scene> build_scene(const scenes::SceneNode& root, const SceneOptions& options);

}  // namespace lfsim::render
