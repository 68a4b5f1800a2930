// spot: a point light that shines a cone, Mitsuba 3's spot emitter.
static const char* kDoc = R"(spot  (emitter)
  intensity     rgb | float   radiant intensity on the axis, W / sr per channel       default 1
  cutoff_angle  float         half-angle of the cone, degrees: black beyond it      default 20
  beam_width    float         half-angle of the full-intensity core, degrees        default cutoff_angle * 3/4
  texture       texture       projected along the cone: intensity x texture at uv =
                              0.5 + 0.5 (x, y) / (z tan cutoff_angle) of the local
                              direction (Mitsuba 3)                                 default none
  to_world      transform     placement: the light sits at the origin and shines
                              along +z of this frame (use lookat)                   default identity
Between beam_width and cutoff_angle the intensity falls linearly in the angle
(Mitsuba 3): I (cutoff - theta) / (cutoff - beam_width). A delta light: it is
sampled, never hit.
Example: <emitter type="spot"><rgb name="intensity" value="10"/><float name="cutoff_angle" value="30"/>
  <transform name="to_world"><lookat origin="0, 3, 0" target="0, 0, 0" up="0, 0, 1"/></transform></emitter>)";

#include <algorithm>
#include <cmath>

#include "lfsim/render/base/emitter.h"
#include "lfsim/render/base/texture.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

class SpotEmitter final : public Emitter {
 public:
  SpotEmitter(Vec3 p, Mat3 world_to_local, Color intensity, double cutoff, double beam,
              std::shared_ptr<const Texture> texture)
      : p_(p), to_local_(world_to_local), intensity_(intensity), cutoff_(cutoff), beam_(beam),
        cos_cutoff_(std::cos(cutoff)), cos_beam_(std::cos(beam)), uv_factor_(std::tan(cutoff)),
        texture_(std::move(texture)) {}

  // Mitsuba's falloff_curve: 1 inside the beam, linear in the angle to 0 at
  // the cutoff, 0 beyond.
  double falloff(const Vec3& local_dir) const {
    const double cos_theta = local_dir.normalized().z();
    if (!(cos_theta > cos_cutoff_)) return 0.0;
    if (cos_theta >= cos_beam_) return 1.0;
    return std::clamp((cutoff_ - std::acos(std::min(1.0, cos_theta))) / (cutoff_ - beam_), 0.0, 1.0);
  }

  std::optional<EmitterSample> sample(const Vec3& ref_p, const Vec2&) const override {
    const Vec3 d = p_ - ref_p;
    const double dist2 = d.squaredNorm();
    if (!(dist2 > 0)) return std::nullopt;
    EmitterSample s;
    s.dist = std::sqrt(dist2);
    s.wo = d / s.dist;
    const Vec3 local = to_local_ * -s.wo;
    const double f = falloff(local);
    if (f <= 0) return std::nullopt;
    s.radiance = intensity_ * (f / dist2);
    if (texture_) {
      // Mitsuba 3's direction_to_uv; inside the cone local.z() > 0.
      SurfaceInteraction si;
      si.p = p_;
      si.uv = Vec2(0.5 + 0.5 * local.x() / (local.z() * uv_factor_), 0.5 + 0.5 * local.y() / (local.z() * uv_factor_));
      s.radiance *= texture_->eval(si);
    }
    s.pdf = 1.0;
    s.delta = true;
    return s;
  }
  bool is_delta() const override { return true; }
  bool emits() const override { return (intensity_ > 0).any(); }

 private:
  Vec3 p_;
  Mat3 to_local_;
  Color intensity_;
  double cutoff_, beam_, cos_cutoff_, cos_beam_, uv_factor_;
  std::shared_ptr<const Texture> texture_;  // null: none
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Emitter, "emitter", "spot", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  const Color i = n.get_rgb("intensity", Color::Ones());
  if (!emission_in_range(i)) n.fail(*n.find("intensity"), "intensity must be finite, non-negative and at most 1e30 per channel");
  const double cutoff_deg = n.get_float("cutoff_angle", 20.0);
  if (!(cutoff_deg > 0 && cutoff_deg <= 180))
    n.fail(*n.find("cutoff_angle"), "cutoff_angle must be in (0, 180] degrees");
  const double beam_deg = n.get_float("beam_width", cutoff_deg * 3.0 / 4.0);
  if (!(beam_deg > 0 && beam_deg <= cutoff_deg))
    n.fail(*n.find("beam_width"), "beam_width must be in (0, cutoff_angle] degrees (cutoff_angle is " +
                                      std::to_string(cutoff_deg) + ")");
  const Mat4 m = n.get_transform("to_world", Mat4::Identity());
  const Mat3 lin = m.topLeftCorner<3, 3>();
  if (!(std::abs(lin.determinant()) > 1e-12) || !lin.allFinite())
    n.fail(*n.find("to_world"), "to_world must be invertible");
  constexpr double kDeg = kPi / 180;
  if (n.has("texture") && !(cutoff_deg < 90))
    n.fail(*n.find("texture"), "a projected texture needs cutoff_angle < 90 degrees (it maps tan(angle) to uv)");
  std::shared_ptr<const Texture> texture = n.has("texture") ? b.texture(n, "texture", Color::Ones()) : nullptr;
  return std::make_shared<SpotEmitter>(m.topRightCorner<3, 1>(), lin.inverse(), i, cutoff_deg * kDeg,
                                       beam_deg * kDeg, std::move(texture));
});

}  // namespace lfsim::render
