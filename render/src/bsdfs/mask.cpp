// mask: an opacity mask over a nested BSDF, as Mitsuba 3's. Where the
// opacity is a < 1 the surface lets the share 1 - a of the light pass
// straight through (a forward-facing delta "null" lobe: wo = -wi, weight 1,
// on both sides); the rest scatters by the nested BSDF: f = a f_nested.
static const char* kDoc = R"(mask  (bsdf)
  opacity       float | rgb | texture  1 = opaque, 0 = fully transparent (a texture's
                                       luminance, clamped to [0, 1])                 default 0.5
  (nested bsdf) the BSDF of the opaque part (one)
Integrators: the pass-through is a delta lobe, so scenes with a mask need `path`
  (or `auto`); shadow rays do not pass masks (as in Mitsuba 3's path), so point
  lights do not shine through them. Example:
  <bsdf type="mask"><float name="opacity" value="0.3"/><bsdf type="diffuse"/></bsdf>)";

// Sampling: the nested BSDF with probability a (the 1-D sample reused), else
// the pass-through with probability 1 - a. A nested sample's pdf is a times
// the nested one, its weight unchanged (a f / (a p)), so that sample() agrees
// with pdf() = a p_nested. (Mitsuba 3 leaves the nested pdf unscaled.)

#include <algorithm>

#include "bsdfs.h"

#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

// A scalar from a texture value: the value itself when grey, else its
// luminance (Mitsuba's eval_1).
double gray(const Color& c) { return c[0] == c[1] && c[1] == c[2] ? c[0] : luminance(c); }

class Mask final : public Bsdf {
 public:
  Mask(std::shared_ptr<const Texture> opacity, std::shared_ptr<const Bsdf> nested)
      : opacity_(std::move(opacity)), nested_(std::move(nested)) {
    opaque_ = opacity_->is_constant() && opacity_->mean().minCoeff() >= 1;
  }

  std::optional<BsdfSample> sample(const SurfaceInteraction& si, double u1, const Vec2& u2) const override {
    const double a = opacity(si);
    if (u1 < a) {
      std::optional<BsdfSample> s = nested_->sample(si, std::min(u1 / a, kOneMinusEpsilon), u2);
      if (!s) return std::nullopt;
      s->pdf *= a;
      return s;
    }
    BsdfSample s;
    s.wo = -si.wi;
    s.pdf = 1 - a;
    s.weight = Color::Ones();
    s.delta = true;
    s.transmission = true;
    return s;
  }
  Color eval(const SurfaceInteraction& si, const Vec3& wo) const override {
    const double a = opacity(si);
    return a > 0 ? Color(a * nested_->eval(si, wo)) : Color::Zero();
  }
  double pdf(const SurfaceInteraction& si, const Vec3& wo) const override {
    const double a = opacity(si);
    return a > 0 ? a * nested_->pdf(si, wo) : 0.0;
  }
  bool is_delta() const override { return nested_->is_delta(); }
  double eval_cost() const override { return 1 + nested_->eval_cost(); }
  bool has_delta() const override { return !opaque_ || nested_->has_delta(); }
  bool is_mirror() const override { return opaque_ && nested_->is_mirror(); }
  bool is_mirror_at(const SurfaceInteraction& si) const override {
    return opacity(si) >= 1 && nested_->is_mirror_at(si);
  }
  Color albedo_estimate() const override {
    const double a = std::clamp(gray(opacity_->mean()), 0.0, 1.0);
    return a * nested_->albedo_estimate() + (1 - a) * Color::Ones();
  }

 private:
  static constexpr double kOneMinusEpsilon = 0x1.fffffffffffffp-1;
  double opacity(const SurfaceInteraction& si) const { return std::clamp(gray(opacity_->eval(si)), 0.0, 1.0); }

  std::shared_ptr<const Texture> opacity_;
  std::shared_ptr<const Bsdf> nested_;
  bool opaque_ = false;
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Bsdf, "bsdf", "mask", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  auto opacity = b.texture(n, "opacity", Color::Constant(0.5));
  if (opacity->is_constant() && !(opacity->mean() >= 0 && opacity->mean() <= 1).all())
    n.fail(*n.find("opacity"), "opacity must lie in [0, 1] (1 = opaque, 0 = fully transparent)");
  auto kids = n.children_of("bsdf");
  if (kids.size() != 1) n.fail("mask needs exactly one nested BSDF, got " + std::to_string(kids.size()));
  return std::make_shared<Mask>(opacity, b.create<Bsdf>(kids[0]));
});

}  // namespace lfsim::render
