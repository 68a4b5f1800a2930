#include "lfsim/core/error.h"

namespace lfsim {

std::string SourceLocation::str() const {
  std::string s = file;
  if (line > 0) {
    s += ":" + std::to_string(line);
    if (column > 0) s += ":" + std::to_string(column);
  }
  return s;
}

InputError::InputError(const std::string& message)
    : std::runtime_error(message), detail_(message) {}

InputError::InputError(const SourceLocation& where, const std::string& message)
    : std::runtime_error(where.known() ? where.str() + ": " + message : message),
      where_(where),
      detail_(message) {}

namespace detail {
void check_failed(const char* file, int line, const std::string& what) {
  throw InternalError(std::string("internal check failed at ") + file + ":" +
                      std::to_string(line) + ": " + what);
}
}  // namespace detail

}  // namespace lfsim
