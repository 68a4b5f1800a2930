// blendbsdf: a linear blend of two nested BSDFs, f = (1 - w) f_0 + w f_1,
// as Mitsuba 3's (weight 0 is the first BSDF, 1 the second).
static const char* kDoc = R"(blendbsdf  (bsdf)
  weight        float | texture   blend weight in [0, 1]: 0 = first BSDF, 1 = second
                                  (a texture's luminance, clamped to [0, 1])           default 0.5
  (nested bsdf) two BSDFs, in document order
Example: <bsdf type="blendbsdf"><float name="weight" value="0.3"/>
           <bsdf type="conductor"/><bsdf type="diffuse"/></bsdf>)";

// Sampling picks a component with probability (1 - w) or w and reuses the
// 1-D sample. A smooth sample's pdf and weight are those of the whole
// mixture (pdf = (1 - w) p_0 + w p_1, weight = f / pdf), so that sample()
// agrees with pdf() and MIS sees one density; a delta sample of component k
// has probability w_k * p_k and keeps its weight (w_k f_k / (w_k p_k)).
// (Mitsuba 3 returns the chosen component's own pdf and weight instead: the
// same expectation, a different density for MIS.)

#include <algorithm>
#include <cmath>

#include "bsdfs.h"

#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

// A scalar from a texture value: the value itself when grey, else its
// luminance (Mitsuba's eval_1).
double gray(const Color& c) { return c[0] == c[1] && c[1] == c[2] ? c[0] : luminance(c); }

class BlendBsdf final : public Bsdf {
 public:
  BlendBsdf(std::shared_ptr<const Texture> weight, std::shared_ptr<const Bsdf> a, std::shared_ptr<const Bsdf> b)
      : weight_(std::move(weight)),
        a_(std::move(a)),
        b_(std::move(b)),
        // Computed once (asking the children on every call is exponential
        // in the depth of blends that share a child by reference).
        is_delta_(a_->is_delta() && b_->is_delta()),
        has_delta_(a_->has_delta() || b_->has_delta()),
        is_mirror_(a_->is_mirror() && b_->is_mirror()),
        eval_cost_(1 + a_->eval_cost() + b_->eval_cost()) {
    const double w = std::clamp(gray(weight_->mean()), 0.0, 1.0);
    albedo_ = (1 - w) * a_->albedo_estimate() + w * b_->albedo_estimate();
  }

  std::optional<BsdfSample> sample(const SurfaceInteraction& si, double u1, const Vec2& u2) const override {
    const double w = weight(si);
    const bool second = u1 < w;
    const double wk = second ? w : 1 - w;
    const double u = std::min(second ? u1 / w : (u1 - w) / (1 - w), kOneMinusEpsilon);
    std::optional<BsdfSample> s = (second ? b_ : a_)->sample(si, std::max(u, 0.0), u2);
    if (!s) return std::nullopt;
    if (s->delta) {
      s->pdf *= wk;
      return s;
    }
    const double p = pdf(si, s->wo);
    if (!(p > 0)) return std::nullopt;
    s->pdf = p;
    s->weight = eval(si, s->wo) / p;
    return s;
  }
  Color eval(const SurfaceInteraction& si, const Vec3& wo) const override {
    const double w = weight(si);
    Color f = Color::Zero();
    if (w < 1) f += (1 - w) * a_->eval(si, wo);
    if (w > 0) f += w * b_->eval(si, wo);
    return f;
  }
  double pdf(const SurfaceInteraction& si, const Vec3& wo) const override {
    const double w = weight(si);
    double p = 0;
    if (w < 1) p += (1 - w) * a_->pdf(si, wo);
    if (w > 0) p += w * b_->pdf(si, wo);
    return p;
  }
  bool is_delta() const override { return is_delta_; }
  bool has_delta() const override { return has_delta_; }
  bool is_mirror() const override { return is_mirror_; }
  bool is_mirror_at(const SurfaceInteraction& si) const override {
    return a_->is_mirror_at(si) && b_->is_mirror_at(si);
  }
  Color albedo_estimate() const override { return albedo_; }
  double eval_cost() const override { return eval_cost_; }

 private:
  static constexpr double kOneMinusEpsilon = 0x1.fffffffffffffp-1;
  double weight(const SurfaceInteraction& si) const { return std::clamp(gray(weight_->eval(si)), 0.0, 1.0); }

  std::shared_ptr<const Texture> weight_;
  std::shared_ptr<const Bsdf> a_, b_;
  bool is_delta_, has_delta_, is_mirror_;
  double eval_cost_;
  Color albedo_;
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Bsdf, "bsdf", "blendbsdf", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  auto weight = b.texture(n, "weight", Color::Constant(0.5));
  if (weight->is_constant() && !(weight->mean() >= 0 && weight->mean() <= 1).all())
    n.fail(*n.find("weight"), "weight must lie in [0, 1] (0 selects the first nested BSDF, 1 the second)");
  auto kids = n.children_of("bsdf");
  if (kids.size() != 2)
    n.fail("blendbsdf needs exactly two nested BSDFs, got " + std::to_string(kids.size()));
  auto blend = std::make_shared<BlendBsdf>(weight, b.create<Bsdf>(kids[0]), b.create<Bsdf>(kids[1]));
  if (blend->eval_cost() > kMaxBsdfEvalCost)
    n.fail("blendbsdf reaches " + std::to_string(static_cast<long long>(std::min(blend->eval_cost(), 1e18))) +
           " nested BSDFs per evaluation (its BSDFs share nested blends by reference); expected at most " +
           std::to_string(static_cast<int>(kMaxBsdfEvalCost)));
  return blend;
});

}  // namespace lfsim::render
