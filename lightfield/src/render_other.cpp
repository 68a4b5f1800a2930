// The methods that are not written yet refuse clearly.
#include "lfsim/core/error.h"
#include "render_methods.h"

namespace lfsim::lightfield::detail {

void render_other(const LightField&, const OutputRays&, const Rigid3&, double, const RenderOptions& o, NovelView&) {
  throw InputError(std::string("--method ") + method_name(o.method) + ": not available yet in this build");
}

}  // namespace lfsim::lightfield::detail
