// A double written into test scene XML so that it reads back exactly
// (17 significant digits).
#pragma once

#include <cstdio>
#include <string>

namespace lfsim::test {

inline std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace lfsim::test
