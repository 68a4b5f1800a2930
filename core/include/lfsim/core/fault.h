// Fault injection for crash-safety tests: every atomic write passes through
// fault points (before, during, after). With LFSIM_FAULT_AT=n in the
// environment the process dies at the n-th point (1-based) with exit code 137,
// as if killed with SIGKILL; LFSIM_FAULT_TRACE=1 prints every point to stderr,
// so a test can count them. Without these variables a point costs one branch.
#pragma once

#include <filesystem>

namespace lfsim {

void fault_point(const char* stage, const std::filesystem::path& file);

}  // namespace lfsim
