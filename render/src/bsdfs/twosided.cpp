// twosided: makes a one-sided BSDF reflect on both sides (one nested BSDF
// for both, or two: front then back).
static const char* kDoc = R"(twosided  (bsdf)
  (nested bsdf)      one BSDF used on both sides, or two: front side first, back side second
Example: <bsdf type="twosided"><bsdf type="diffuse"/></bsdf>)";

#include <algorithm>

#include "bsdfs.h"

#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

class TwoSided final : public Bsdf {
 public:
  TwoSided(std::shared_ptr<const Bsdf> front, std::shared_ptr<const Bsdf> back)
      : front_(std::move(front)),
        back_(std::move(back)),
        // Computed once: asking the children on every call costs 2^depth
        // for a chain of twosided sharing one child for both sides.
        is_delta_(front_->is_delta() && (back_ == front_ || back_->is_delta())),
        has_delta_(front_->has_delta() || (back_ != front_ && back_->has_delta())),
        is_mirror_(front_->is_mirror() && (back_ == front_ || back_->is_mirror())),
        albedo_(back_ == front_ ? front_->albedo_estimate()
                                : Color(0.5 * (front_->albedo_estimate() + back_->albedo_estimate()))),
        eval_cost_(1 + std::max(front_->eval_cost(), back_->eval_cost())) {}

  std::optional<BsdfSample> sample(const SurfaceInteraction& si, double u1,
                                   const Vec2& u2) const override {
    if (si.sh.n.dot(si.wi) >= 0) return front_->sample(si, u1, u2);
    return back_->sample(flipped(si), u1, u2);
  }
  Color eval(const SurfaceInteraction& si, const Vec3& wo) const override {
    if (si.sh.n.dot(si.wi) >= 0) return front_->eval(si, wo);
    return back_->eval(flipped(si), wo);
  }
  double pdf(const SurfaceInteraction& si, const Vec3& wo) const override {
    if (si.sh.n.dot(si.wi) >= 0) return front_->pdf(si, wo);
    return back_->pdf(flipped(si), wo);
  }
  bool is_delta() const override { return is_delta_; }
  bool has_delta() const override { return has_delta_; }
  bool is_mirror() const override { return is_mirror_; }
  bool is_mirror_at(const SurfaceInteraction& si) const override {
    return si.sh.n.dot(si.wi) >= 0 ? front_->is_mirror_at(si) : back_->is_mirror_at(flipped(si));
  }
  Color albedo_estimate() const override { return albedo_; }
  double eval_cost() const override { return eval_cost_; }

 private:
  static SurfaceInteraction flipped(const SurfaceInteraction& si) {
    SurfaceInteraction f = si;
    f.ng = -si.ng;
    f.sh = Frame(-si.sh.n);
    return f;
  }
  std::shared_ptr<const Bsdf> front_, back_;
  bool is_delta_, has_delta_, is_mirror_;
  Color albedo_;
  double eval_cost_;
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Bsdf, "bsdf", "twosided", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  auto kids = n.children_of("bsdf");
  if (kids.empty() || kids.size() > 2)
    n.fail("twosided needs one or two nested BSDFs, got " + std::to_string(kids.size()));
  auto front = b.create<Bsdf>(kids[0]);
  auto back = kids.size() == 2 ? b.create<Bsdf>(kids[1]) : front;
  for (const auto& k : kids)
    if (k->type == "dielectric")
      k->fail("a dielectric cannot be nested in twosided: glass has an inside and an outside, and "
              "flipping its back side would stop rays from leaving it");
  return std::make_shared<TwoSided>(front, back);
});

}  // namespace lfsim::render
