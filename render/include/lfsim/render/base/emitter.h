// Emitter interface: area lights (attached to a shape), point lights and
// environment emitters. Radiance in linear RGB, W / (m^2 sr) per channel.
#pragma once

#include <optional>
#include <string>

#include "lfsim/render/types.h"

namespace lfsim::render {

// The largest radiance, intensity or irradiance (per channel, times any
// scale) an emitter accepts: the integrators multiply it by BSDF values and
// inverse pdfs and distances, and images store float (at most 3.4e38).
constexpr double kMaxEmission = 1e30;
// True when every channel lies in [0, kMaxEmission] (false for NaN).
inline bool emission_in_range(const Eigen::Array3d& c) { return ((c >= 0) && (c <= kMaxEmission)).all(); }

struct EmitterSample {
  Vec3 wo = Vec3::Zero();         // unit direction from the reference point to the light
  double dist = kInf;             // distance to the light point (kInf for environments)
  Color radiance = Color::Zero(); // radiance (or intensity / dist^2 for point lights) arriving
  double pdf = 0.0;               // solid-angle pdf (1 for delta lights)
  bool delta = false;
};

class Shape;

// What the batched path tracer (render/src/path_wavefront.h) needs to sample an
// emitter itself; kOther: it leaves such scenes to the scalar path tracer.
struct EmitterParams {
  enum class Kind { kOther, kArea, kPoint } kind = Kind::kOther;
  Color value = Color::Zero();     // area: radiance; point: intensity
  Vec3 position = Vec3::Zero();    // point
};

class Emitter {
 public:
  virtual ~Emitter() = default;
  // Emitters nested in a shape (area, lightfield) emit from its surface; the
  // shape is made after them and binds itself here. Others are top-level.
  virtual bool on_shape() const { return false; }
  virtual void bind(const Shape* shape) {}
  virtual std::optional<EmitterSample> sample(const Vec3& ref_p, const Vec2& u) const = 0;
  // Solid-angle pdf of sample() producing the point `on_light` seen from ref_p
  // (area lights) or direction `dir` (environments).
  virtual double pdf_area_hit(const Vec3& ref_p, const SurfaceInteraction& on_light) const {
    return 0.0;
  }
  virtual double pdf_direction(const Vec3& dir) const { return 0.0; }
  // Radiance leaving a point of the emitter's shape toward on_light.wi.
  virtual Color eval_surface(const SurfaceInteraction& on_light) const { return Color::Zero(); }
  // Radiance arriving from direction dir (escaped ray), environments only.
  virtual Color eval_environment(const Vec3& dir) const { return Color::Zero(); }
  virtual bool is_environment() const { return false; }
  virtual bool is_delta() const { return false; }
  // Total emitted power proxy (heuristics and the "no light" check).
  virtual bool emits() const = 0;
  // Whether captured data covers the ray that reached on_light (the
  // light-field emitter's coverage: 1 covered, 0 given its fallback), or -1
  // for emitters that have no such notion (aov's emitter.coverage channel).
  virtual int coverage(const SurfaceInteraction& on_light) const { return -1; }
  // What the emitter has to report about the rays it served since the last
  // call (e.g. how many fell outside its coverage), then forgets them; empty
  // when there is nothing to say. The renderer calls it before and after
  // every render and adds the note to its summary.
  virtual std::string take_note() const { return {}; }
  virtual EmitterParams batch_params() const { return {}; }
};

// An emitter on the surface of the shape it is nested in, one-sided (its
// front emits, along the shape's normal side): area, lightfield. It samples
// the shape's area uniformly; subclasses give the radiance a ray of
// direction d carries where it meets the shape at p.
class ShapeEmitter : public Emitter {
 public:
  bool on_shape() const override { return true; }
  // InputError when another shape already holds this emitter.
  void bind(const Shape* shape) override;
  std::optional<EmitterSample> sample(const Vec3& ref_p, const Vec2& u) const override;
  double pdf_area_hit(const Vec3& ref_p, const SurfaceInteraction& on_light) const override;
  Color eval_surface(const SurfaceInteraction& on_light) const override;

 protected:
  // d: unit direction of the ray arriving at the point p of the shape's
  // front; light_sample: asked by sample() (a ray toward a shading point),
  // not by a ray that reached the shape.
  virtual Color radiance(const Vec3& p, const Vec3& d, bool light_sample) const = 0;
  // "an area emitter", for messages.
  virtual std::string what() const = 0;

 public:
  const Shape* shape() const { return shape_; }

 private:
  const Shape* shape_ = nullptr;
};

}  // namespace lfsim::render
