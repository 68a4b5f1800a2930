#include "lfsim/render/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <sstream>

#include "lfsim/core/error.h"
#include "lfsim/render/base/bsdf.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/internal/embree_ray.h"
#include "lfsim/render/registry.h"
#include "lfsim/render/shapes.h"
#include "shapes/common.h"

namespace lfsim::render {

// Embree reports errors through a callback, possibly from several worker
// threads; the first message of this scene's device becomes our error
// instead of a silent failure.
void Scene::embree_error(void* user, RTCError code, const char* str) {
  auto* scene = static_cast<Scene*>(user);
  std::lock_guard<std::mutex> lock(scene->embree_mutex_);
  if (scene->embree_error_.empty())
    scene->embree_error_ = "Embree error " + std::to_string(static_cast<int>(code)) + ": " + (str ? str : "");
}

// Counts what Embree allocates (buffers, BVHs) on this scene's device.
bool Scene::embree_memory(void* user, ssize_t bytes, bool) {
  static_cast<Scene*>(user)->embree_bytes_ += static_cast<std::int64_t>(bytes);
  return true;
}

Scene::Scene() {
  device_ = rtcNewDevice("threads=0");  // Embree builds with TBB's threads
  if (!device_) throw InternalError("cannot create an Embree device");
  rtcSetDeviceErrorFunction(device_, &Scene::embree_error, this);
  rtcSetDeviceMemoryMonitorFunction(device_, &Scene::embree_memory, this);
  scene_ = rtcNewScene(device_);
  rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_HIGH);
}

Scene::~Scene() {
  if (scene_) rtcReleaseScene(scene_);
  for (const GroupScene& g : groups_) rtcReleaseScene(g.scene);
  if (device_) rtcReleaseDevice(device_);
}

void Scene::add_shape(std::shared_ptr<Shape> shape) {
  LFSIM_CHECK(dynamic_cast<const ShapeGroup*>(shape.get()) == nullptr);  // groups are placed by instances
  if (dynamic_cast<const InstanceShape*>(shape.get()))
    pending_instances_.push_back(static_cast<unsigned>(shapes_.size()));
  else
    shape->attach_embree(device_, scene_, static_cast<unsigned>(shapes_.size()));
  ++embree_geometries_;
  if (shapes_.empty()) {
    bmin_ = shape->bbox_min();
    bmax_ = shape->bbox_max();
  } else {
    bmin_ = bmin_.cwiseMin(shape->bbox_min());
    bmax_ = bmax_.cwiseMax(shape->bbox_max());
  }
  shapes_.push_back(std::move(shape));
}

void Scene::add_emitter(std::shared_ptr<Emitter> emitter) {
  if (emitter->is_environment()) {
    if (environment_) throw InputError(source.string() + ": the scene has two environment emitters; this version supports one");
    environment_ = emitter.get();
  }
  emitters_.push_back(std::move(emitter));
}

void Scene::commit() {
  has_markers_ = false;
  for (const auto& s : shapes_) has_markers_ = has_markers_ || s->has_markers();
  // Each group's shapes once, in an Embree scene of their own, under ids
  // above every top-level one; then an Embree instance per instance.
  if (groups_.empty()) first_local_id_ = static_cast<unsigned>(shapes_.size());
  for (unsigned id : pending_instances_) {
    const auto& inst = static_cast<const InstanceShape&>(*shapes_[id]);
    const ShapeGroup* group = inst.group().get();
    auto g = std::find_if(groups_.begin(), groups_.end(), [group](const GroupScene& x) { return x.group == group; });
    if (g == groups_.end()) {
      GroupScene gs;
      gs.group = group;
      gs.scene = rtcNewScene(device_);
      rtcSetSceneBuildQuality(gs.scene, RTC_BUILD_QUALITY_HIGH);
      gs.first_id = first_local_id_ + static_cast<unsigned>(local_group_.size());
      for (std::size_t k = 0; k < group->members().size(); ++k) {
        group->members()[k]->attach_embree(device_, gs.scene, gs.first_id + static_cast<unsigned>(k));
        local_group_.push_back(static_cast<unsigned>(groups_.size()));
        ++embree_geometries_;
      }
      rtcCommitScene(gs.scene);
      groups_.push_back(gs);
      g = groups_.end() - 1;
    }
    const Mat4& m = inst.to_world();
    float xf[12];  // 3x4, row major
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) xf[4 * r + c] = static_cast<float>(m(r, c));
    RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_INSTANCE);
    rtcSetGeometryInstancedScene(geom, g->scene);
    rtcSetGeometryTransform(geom, 0, RTC_FORMAT_FLOAT3X4_ROW_MAJOR, xf);
    rtcCommitGeometry(geom);
    rtcAttachGeometryByID(scene_, geom, id);
    rtcReleaseGeometry(geom);
  }
  pending_instances_.clear();
  rtcCommitScene(scene_);
  std::lock_guard<std::mutex> lock(embree_mutex_);
  if (embree_error_.empty() && rtcGetDeviceError(device_) != RTC_ERROR_NONE)
    embree_error_ = "Embree reported an error while building the scene";
  if (!embree_error_.empty()) throw InternalError(embree_error_);
}

bool Scene::has_delta_bsdf() const {
  for (const auto& s : shapes_)
    if (s->bsdf && s->bsdf->has_delta()) return true;
  return false;
}

bool Scene::finish_hit(const Ray& ray, unsigned geom_id, unsigned prim_id, float t,
                       SurfaceInteraction* si) const {
  LFSIM_CHECK_LT(geom_id, shapes_.size());  // a top-level id: a group-local one needs its instance
  const Shape& shape = *shapes_[geom_id];
  si->shape = &shape;  // an instance replaces it by the member hit
  if (!shape.interaction(ray, prim_id, t, si)) return false;
  si->shape_index = static_cast<int>(geom_id);
  si->wi = -ray.d;
  return true;
}

bool Scene::finish_hit(const Ray& ray, unsigned inst_id, unsigned geom_id, unsigned prim_id, float t,
                       SurfaceInteraction* si) const {
  if (inst_id == RTC_INVALID_GEOMETRY_ID) return finish_hit(ray, geom_id, prim_id, t, si);
  return finish_instance_hit(ray, inst_id, geom_id, prim_id, t, si);
}

// Embree's (instance, group-local geometry, primitive) as the instance's
// shape index and the group's primitive index.
bool Scene::finish_instance_hit(const Ray& ray, unsigned inst_id, unsigned local_id, unsigned prim_id, float t,
                                SurfaceInteraction* si) const {
  LFSIM_CHECK_LT(inst_id, shapes_.size());
  LFSIM_CHECK_GE(local_id, first_local_id_);
  LFSIM_CHECK_LT(local_id - first_local_id_, local_group_.size());
  const GroupScene& g = groups_[local_group_[local_id - first_local_id_]];
  LFSIM_CHECK(static_cast<const InstanceShape&>(*shapes_[inst_id]).group().get() == g.group);
  return finish_hit(ray, inst_id, g.group->prim_offset(local_id - g.first_id) + prim_id, t, si);
}

bool Scene::intersect(const Ray& ray, SurfaceInteraction* si) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh;
  set_embree_ray(rh, ray);
  rtcIntersect1(scene_, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
  if (rh.hit.instID[0] == RTC_INVALID_GEOMETRY_ID) {
    if (!finish_hit(ray, rh.hit.geomID, rh.hit.primID, rh.ray.tfar, si)) return false;
  } else if (!finish_instance_hit(ray, rh.hit.instID[0], rh.hit.geomID, rh.hit.primID, rh.ray.tfar, si)) {
    return false;
  }
  si->footprint = ray.footprint;
  return true;
}

bool Scene::occluded(const Ray& ray) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay r;
  set_embree_ray(r, ray);
  rtcOccluded1(scene_, &ctx, &r);
  return r.tfar < 0;  // Embree sets tfar = -inf on a hit
}

namespace {
// Embree holds geometry in float: a vertex, centre, radius or instance
// transform beyond float range would become infinite and the shape vanish
// from the image without a word. Refused at the shape's line instead (the
// bounding box is in world space, so to_world and instances count).
void check_float_range(const scenes::SceneNode& node, const Shape& shape) {
  const Vec3 lo = shape.bbox_min(), hi = shape.bbox_max();
  if ((lo.array() > hi.array()).any()) return;  // empty: refused by the shape itself when it matters
  constexpr double kFloatMax = std::numeric_limits<float>::max();
  const auto within = [&](const Vec3& p) { return (p.array().abs() <= kFloatMax).all(); };
  if (within(lo) && within(hi)) return;
  std::ostringstream os;
  os << "the shape reaches beyond the renderer's float range: its bounding box is [" << lo.x() << ", " << hi.x()
     << "] x [" << lo.y() << ", " << hi.y() << "] x [" << lo.z() << ", " << hi.z()
     << "]; expected coordinates within +-3.4e38 (vertices, centre, radius and transform)";
  node.fail(os.str());
}
}  // namespace

std::unique_ptr<Scene> build_scene(const scenes::SceneNode& root, const SceneOptions& options) {
  auto scene = std::make_unique<Scene>();
  scene->source = root.where.file;
  Builder builder;
  scenes::NodePtr sensor_node, integrator_node;
  for (std::size_t i = 0; i < root.children.size(); ++i) {
    const scenes::NodePtr& c = root.children[i];
    root.child_used[i] = true;
    if (c->category == "shape") {
      auto shape = builder.create<Shape>(c);
      if (dynamic_cast<const ShapeGroup*>(shape.get())) continue;  // rendered only through instances
      check_float_range(*c, *shape);
      shape->type = c->type;
      shape->name = !c->id.empty() ? c->id : c->type + "#" + std::to_string(scene->shapes().size());
      if (shape->emitter) {
        try {
          shape->emitter->bind(shape.get());
        } catch (const InputError& e) {
          c->fail(e.detail());
        }
        scene->add_emitter(shape->emitter);
      }
      scene->add_shape(shape);
    } else if (c->category == "emitter") {
      auto emitter = builder.create<Emitter>(c);
      if (emitter->on_shape()) c->fail("an emitter of type '" + c->type + "' must be nested in the shape that emits");
      scene->add_emitter(std::move(emitter));
    } else if (c->category == "sensor") {
      if (sensor_node) c->fail("a second sensor; this version renders one sensor per scene (first at " + sensor_node->where.str() + ")");
      sensor_node = c;
    } else if (c->category == "integrator") {
      if (integrator_node) c->fail("a second integrator (first at " + integrator_node->where.str() + ")");
      integrator_node = c;
    } else if (c->category == "bsdf" || c->category == "texture") {
      builder.create_any(c);  // validated now, instantiated once, used by reference
    } else {
      c->fail("a " + c->category + " must be nested in a " + (c->category == "rfilter" ? "film" : "sensor"));
    }
  }
  if (!sensor_node) throw InputError(root.where, "the scene has no sensor; add <sensor type=\"perspective\"> or <sensor type=\"opencv\">");
  if (scene->shapes().empty() && !scene->environment())
    throw InputError(root.where, "the scene has no shapes and no environment: nothing to render");
  scene->set_sensor(builder.create<Sensor>(sensor_node));
  if (options.spp_override > 0) scene->sensor().sampler.sample_count = options.spp_override;
  if (options.seed_override >= 0) scene->sensor().sampler.seed = static_cast<std::uint64_t>(options.seed_override);
  std::string integrator = options.integrator_override;
  if (integrator.empty() && integrator_node) {
    scene->integrator = builder.create<Integrator>(integrator_node);
    scene->integrator_name = integrator_node->type;
  } else {
    if (integrator.empty()) integrator = "auto";
    const PluginInfo* info = Registry::instance().find("integrator", integrator);
    if (!info) {
      std::string known;
      for (const auto& n : Registry::instance().names("integrator")) known += (known.empty() ? "" : ", ") + n;
      throw InputError("unknown integrator '" + integrator + "'; expected one of: " + known);
    }
    // Keep the file's integrator parameters when they apply to the override.
    scenes::SceneNode node;
    node.category = "integrator";
    node.type = integrator;
    node.where = root.where;
    // auto passes path's parameters on, so either reads the other's node.
    const auto path_like = [](const std::string& t) { return t == "path" || t == "auto"; };
    if (integrator_node && integrator_node->type != integrator &&
        !(path_like(integrator_node->type) && path_like(integrator)))
      integrator_node = nullptr;
    scene->integrator = std::static_pointer_cast<Integrator>(info->create(integrator_node ? *integrator_node : node, builder));
    scene->integrator_name = integrator;
  }
  root.check_all_used();
  scene->commit();
  return scene;
}

std::unique_ptr<Scene> load_scene(const std::string& scene_argument, const SceneOptions& options) {
  const auto path = scenes::resolve_scene_argument(scene_argument);
  const scenes::NodePtr root = scenes::load_scene_file(path, options.load);
  return build_scene(*root, options);
}

}  // namespace lfsim::render
