#include "lfsim/core/fault.h"

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace lfsim {

namespace {
struct FaultConfig {
  long long at = 0;
  bool trace = false;
  FaultConfig() {
    if (const char* a = std::getenv("LFSIM_FAULT_AT")) at = std::atoll(a);
    if (const char* t = std::getenv("LFSIM_FAULT_TRACE")) trace = std::string(t) == "1";
  }
};
const FaultConfig& config() {
  static const FaultConfig c;
  return c;
}
std::atomic<long long> counter{0};
}  // namespace

void fault_point(const char* stage, const std::filesystem::path& file) {
  const FaultConfig& c = config();
  if (!c.at && !c.trace) return;
  const long long n = ++counter;
  if (c.trace) std::fprintf(stderr, "fault point %lld: %s %s\n", n, stage, file.string().c_str());
  if (n == c.at) {
    std::fflush(stderr);
    std::_Exit(137);
  }
}

}  // namespace lfsim
