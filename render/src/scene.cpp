#include "lfsim/render/scene.h"

#include <cmath>
#include <mutex>

#include "lfsim/core/error.h"
#include "lfsim/render/base/bsdf.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/registry.h"
#include "shapes/common.h"

namespace lfsim::render {
namespace {

}  // namespace

// Embree reports errors through a callback, possibly from several worker
// threads; the first message of this scene's device becomes our error
// instead of a silent failure.
void Scene::embree_error(void* user, RTCError code, const char* str) {
  auto* scene = static_cast<Scene*>(user);
  std::lock_guard<std::mutex> lock(scene->embree_mutex_);
  if (scene->embree_error_.empty())
    scene->embree_error_ = "Embree error " + std::to_string(static_cast<int>(code)) + ": " + (str ? str : "");
}

Scene::Scene() {
  device_ = rtcNewDevice("threads=0");  // Embree builds with TBB's threads
  if (!device_) throw InternalError("cannot create an Embree device");
  rtcSetDeviceErrorFunction(device_, &Scene::embree_error, this);
  scene_ = rtcNewScene(device_);
  rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_HIGH);
}

Scene::~Scene() {
  if (scene_) rtcReleaseScene(scene_);
  if (device_) rtcReleaseDevice(device_);
}

void Scene::add_shape(std::shared_ptr<Shape> shape) {
  shape->attach_embree(device_, scene_, static_cast<unsigned>(shapes_.size()));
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
  for (const auto& s : shapes_) has_markers_ = has_markers_ || s->marker != nullptr;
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
  const Shape& shape = *shapes_[geom_id];
  if (!shape.interaction(ray, prim_id, t, si)) return false;
  si->shape = &shape;
  si->shape_index = static_cast<int>(geom_id);
  si->wi = -ray.d;
  return true;
}

bool Scene::intersect(const Ray& ray, SurfaceInteraction* si) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh;
  rh.ray.org_x = static_cast<float>(ray.o.x());
  rh.ray.org_y = static_cast<float>(ray.o.y());
  rh.ray.org_z = static_cast<float>(ray.o.z());
  rh.ray.dir_x = static_cast<float>(ray.d.x());
  rh.ray.dir_y = static_cast<float>(ray.d.y());
  rh.ray.dir_z = static_cast<float>(ray.d.z());
  rh.ray.tnear = static_cast<float>(ray.tmin);
  rh.ray.tfar = std::isinf(ray.tmax) ? std::numeric_limits<float>::infinity() : static_cast<float>(ray.tmax);
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.flags = 0;
  rh.ray.time = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(scene_, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
  if (!finish_hit(ray, rh.hit.geomID, rh.hit.primID, rh.ray.tfar, si)) return false;
  si->footprint = ray.footprint;
  return true;
}

bool Scene::occluded(const Ray& ray) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay r;
  r.org_x = static_cast<float>(ray.o.x());
  r.org_y = static_cast<float>(ray.o.y());
  r.org_z = static_cast<float>(ray.o.z());
  r.dir_x = static_cast<float>(ray.d.x());
  r.dir_y = static_cast<float>(ray.d.y());
  r.dir_z = static_cast<float>(ray.d.z());
  r.tnear = static_cast<float>(ray.tmin);
  r.tfar = std::isinf(ray.tmax) ? std::numeric_limits<float>::infinity() : static_cast<float>(ray.tmax);
  r.mask = 0xFFFFFFFFu;
  r.flags = 0;
  r.time = 0;
  rtcOccluded1(scene_, &ctx, &r);
  return r.tfar < 0;  // Embree sets tfar = -inf on a hit
}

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
      shape->type = c->type;
      shape->name = !c->id.empty() ? c->id : c->type + "#" + std::to_string(scene->shapes().size());
      if (shape->emitter) {
        try {
          bind_area_emitter(*shape->emitter, shape.get());
        } catch (const InputError& e) {
          c->fail(e.detail());
        }
        scene->add_emitter(shape->emitter);
      }
      scene->add_shape(shape);
    } else if (c->category == "emitter") {
      if (c->type == "area") c->fail("an area emitter must be nested in the shape that emits");
      scene->add_emitter(builder.create<Emitter>(c));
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
