// shapegroup: shapes declared once for instancing (Mitsuba 3 semantics).
static const char* kDoc = R"(shapegroup  (shape)
  (nested)      shape, one or more: the group's shapes, each with its own to_world and bsdf
Not rendered by itself: `instance` shapes place it. Its geometry is built once (one Embree
scene) however many instances refer to it. As in Mitsuba 3 a group may not hold an
instance, another shapegroup or an emitting shape (area emitter); lfsim also refuses
apriltag markers in a group (each needs its own pose and id in the ground truth) and an
empty group.
Example: <shape type="shapegroup" id="chair"><shape type="obj"><string name="filename" value="chair.obj"/></shape></shape>
         <shape type="instance"><ref id="chair"/><transform name="to_world"><translate x="2"/></transform></shape>)";

#include <algorithm>

#include "common.h"

#include "lfsim/core/error.h"
#include "lfsim/render/base/bsdf.h"

namespace lfsim::render {

ShapeGroup::ShapeGroup(std::vector<std::shared_ptr<Shape>> members) : members_(std::move(members)) {
  LFSIM_CHECK(!members_.empty());
  offsets_.push_back(0);
  bmin_ = Vec3::Constant(kInf);
  bmax_ = Vec3::Constant(-kInf);
  for (const auto& m : members_) {
    offsets_.push_back(offsets_.back() + m->primitive_count());
    bmin_ = bmin_.cwiseMin(m->bbox_min());
    bmax_ = bmax_.cwiseMax(m->bbox_max());
  }
}

void ShapeGroup::attach_embree(RTCDevice, RTCScene, unsigned) const {
  throw InternalError("a shapegroup is not attached to a scene; its instances are (Scene::commit)");
}

bool ShapeGroup::interaction(const Ray& ray, unsigned prim, double t_hint, SurfaceInteraction* si) const {
  // The member whose primitive range [offsets_[k], offsets_[k + 1]) holds prim.
  const auto it = std::upper_bound(offsets_.begin(), offsets_.end(), prim);
  LFSIM_CHECK(it != offsets_.begin() && it != offsets_.end());
  const std::size_t k = static_cast<std::size_t>(it - offsets_.begin()) - 1;
  const Shape& member = *members_[k];
  if (!member.interaction(ray, prim - offsets_[k], t_hint, si)) return false;
  si->shape = &member;
  si->prim_index = static_cast<int>(prim);
  return true;
}

double ShapeGroup::area() const {
  double a = 0;
  for (const auto& m : members_) a += m->area();
  return a;
}

AreaSample ShapeGroup::sample_area(const Vec2&) const {
  throw InternalError("a shapegroup is never sampled: groups hold no emitters");
}

LFSIM_EXPORT_PLUGIN(Shape, "shape", "shapegroup", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  const std::string group_name = !n.id.empty() ? n.id : std::string("shapegroup");
  // A refusal about child c (seen at `where` in the group) names an object
  // written inside the group at its own line (`object`: c itself or one
  // nested in it), and a referenced one at the <ref>, saying what it
  // refers to.
  const auto refuse = [&](const scenes::SceneNode& c, const SourceLocation& where, const scenes::SceneNode& object,
                          const std::string& what) {
    if (where == c.where) object.fail(what);
    throw InputError(where, "shapegroup '" + group_name + "': " + what + "; it refers to " + c.describe());
  };
  for (std::size_t k = 0; k < n.children.size(); ++k) {
    const scenes::SceneNode& c = *n.children[k];
    const SourceLocation where = n.child_location(k);
    if (c.category == "emitter")
      refuse(c, where, c,
             "an emitter inside a shapegroup; as in Mitsuba 3, emitters cannot be instanced: "
             "place the emitter in the scene (or in a shape outside any group)");
    if (c.category != "shape")
      refuse(c, where, c,
             "a " + c.category + " directly inside shapegroup '" + group_name +
                 "'; a shapegroup holds only shapes (each with its own bsdf)");
  }
  std::vector<std::shared_ptr<Shape>> members;
  for (const auto& [c, where] : n.entries_of("shape")) {
    if (c->type == "instance" || c->type == "shapegroup") {
      const std::string what = c->type == "instance"
                                   ? "nested instancing is not supported (as in Mitsuba 3): a shapegroup cannot hold an instance"
                                   : "nested shapegroups are not supported (as in Mitsuba 3)";
      if (where == c->where) c->fail(what + "; expected plain shapes inside shapegroup '" + group_name + "'");
      throw InputError(where, "shapegroup '" + group_name + "': " + what + "; it refers to " + c->describe() +
                                  ", expected plain shapes");
    }
    if (c->type == "apriltag" || c->type == "aprilgrid")
      refuse(*c, where, *c,
             "an " + c->type + " marker inside shapegroup '" + group_name +
                 "'; every marker needs its own pose and id in the ground truth, so place markers directly in the scene");
    const std::string emitting = "an emitter on a shape inside shapegroup '" + group_name +
                                 "'; as in Mitsuba 3, emitting shapes cannot be instanced: place this shape directly in the scene";
    for (const auto& e : c->children)
      if (e->category == "emitter") refuse(*c, where, *e, emitting);
    for (const auto& p : c->params)
      if (p.kind == scenes::ValueKind::Object && p.object && p.object->category == "emitter")
        refuse(*c, where, *p.object, emitting);
    auto shape = b.create<Shape>(c);
    // The checks above see the file; these see what the plugin made.
    if (shape->emitter) c->fail("an emitting shape inside shapegroup '" + group_name + "'; emitters cannot be instanced");
    if (shape->has_markers()) c->fail("a marker shape inside shapegroup '" + group_name + "'; place markers directly in the scene");
    shape->type = c->type;
    shape->name = !c->id.empty() ? c->id : group_name + "/" + c->type + "#" + std::to_string(members.size());
    members.push_back(std::move(shape));
  }
  if (members.empty())
    n.fail("a shapegroup without shapes; expected one or more nested <shape> elements");
  auto group = std::make_shared<ShapeGroup>(std::move(members));
  group->name = group_name;
  group->type = "shapegroup";
  return group;
});

}  // namespace lfsim::render
