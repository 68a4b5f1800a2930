// twosided: makes a one-sided BSDF reflect on both sides (one nested BSDF
// for both, or two: front then back).
static const char* kDoc = R"(twosided  (bsdf)
  (nested bsdf)      one BSDF used on both sides, or two: front side first, back side second
Example: <bsdf type="twosided"><bsdf type="diffuse"/></bsdf>)";

#include "bsdfs.h"

#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

class TwoSided final : public Bsdf {
 public:
  TwoSided(std::shared_ptr<const Bsdf> front, std::shared_ptr<const Bsdf> back)
      : front_(std::move(front)), back_(std::move(back)) {}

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
  bool is_delta() const override { return front_->is_delta() && back_->is_delta(); }
  bool has_delta() const override { return front_->has_delta() || back_->has_delta(); }
  bool is_mirror() const override { return front_->is_mirror() && back_->is_mirror(); }
  bool is_mirror_at(const SurfaceInteraction& si) const override {
    return si.sh.n.dot(si.wi) >= 0 ? front_->is_mirror_at(si) : back_->is_mirror_at(flipped(si));
  }
  Color albedo_estimate() const override {
    return 0.5 * (front_->albedo_estimate() + back_->albedo_estimate());
  }

 private:
  static SurfaceInteraction flipped(const SurfaceInteraction& si) {
    SurfaceInteraction f = si;
    f.ng = -si.ng;
    f.sh = Frame(-si.sh.n);
    return f;
  }
  std::shared_ptr<const Bsdf> front_, back_;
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
