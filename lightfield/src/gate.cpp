// The gate without truth: pose covariance -> ray error at the focal plane.
#include "lfsim/core/error.h"
#include "lfsim/lightfield/capture.h"

namespace lfsim::lightfield {

CovarianceGate covariance_gate(const std::filesystem::path& dataset, const std::filesystem::path&, double,
                               std::optional<double>, Capture&) {
  throw InputError(dataset.string() + ": has no truth.json, and the covariance gate is not available yet; "
                   "use --force to build without a gate");
}

}  // namespace lfsim::lightfield
