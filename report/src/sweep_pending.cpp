// Placeholders for the two sweeps built elsewhere (simulation -> calibration,
// light field): they throw, so run_report shows a note in their place.
#include <stdexcept>

#include "lfsim/report/report.h"

namespace lfsim::report {

Sweep run_calibration_sweep(const SweepContext&) { throw std::runtime_error("not built"); }
Sweep run_lightfield_sweep(const SweepContext&) { throw std::runtime_error("not built"); }

}  // namespace lfsim::report
