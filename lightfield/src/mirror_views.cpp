// Mirror-array datasets as virtual views.
#include "capture_internal.h"
#include "lfsim/core/error.h"

namespace lfsim::lightfield::detail {

void add_mirror_views(const formats::Dataset& ds, const formats::Truth*, const formats::Calibration*, PoseSource,
                      Capture&) {
  throw InputError(ds.root.string() + ": mirror-array datasets are not supported yet by lfsim lightfield build");
}

}  // namespace lfsim::lightfield::detail
