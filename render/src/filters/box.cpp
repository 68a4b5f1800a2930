// box: every sample inside the pixel weighs the same.
static const char* kDoc = R"(box  (rfilter)
  (no parameters)   support [-0.5, 0.5]^2 pixels
Example: <rfilter type="box"/>)";

#include "lfsim/render/base/filter.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {
class BoxFilter final : public Filter {
 public:
  std::string name() const override { return "box"; }
  double radius() const override { return 0.5; }
  Vec2 sample(const Vec2& u) const override { return u - Vec2::Constant(0.5); }
};
}  // namespace

LFSIM_EXPORT_PLUGIN(Filter, "rfilter", "box", kDoc,
                    [](const scenes::SceneNode&, Builder&) { return std::make_shared<BoxFilter>(); });

}  // namespace lfsim::render
