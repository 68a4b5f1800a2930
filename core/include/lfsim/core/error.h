// Errors: two channels (STYLE.md).
//  - InputError: bad user data (scene files, rig files, datasets, command-line
//    values). Carries the file, line and column and what was expected; the
//    command line turns it into exit code 2.
//  - LFSIM_CHECK*: a broken internal invariant. Prints both operands and
//    throws InternalError (a bug in lfsim, never the user's fault).
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace lfsim {

// Where a piece of user input came from. line/column are 1-based; 0 = unknown.
struct SourceLocation {
  std::string file;
  int line = 0;
  int column = 0;

  bool known() const { return !file.empty(); }
  bool operator==(const SourceLocation&) const = default;
  // "file:line:col" (or less when unknown).
  std::string str() const;
};

class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message);
  InputError(const SourceLocation& where, const std::string& message);
  const SourceLocation& where() const { return where_; }
  // The message without the location prefix.
  const std::string& detail() const { return detail_; }

 private:
  SourceLocation where_;
  std::string detail_;
};

class InternalError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

namespace detail {
[[noreturn]] void check_failed(const char* file, int line, const std::string& what);
template <typename A, typename B>
[[noreturn]] void check_op_failed(const char* file, int line, const char* expr, const A& a,
                                  const B& b) {
  std::ostringstream os;
  os << expr << " (" << a << " vs " << b << ")";
  check_failed(file, line, os.str());
}
}  // namespace detail

}  // namespace lfsim

#define LFSIM_CHECK(cond) \
  do { if (!(cond)) ::lfsim::detail::check_failed(__FILE__, __LINE__, #cond); } while (0)
#define LFSIM_CHECK_OP_(a, b, op)                                                        \
  do {                                                                                   \
    const auto& lfsim_a_ = (a);                                                          \
    const auto& lfsim_b_ = (b);                                                          \
    if (!(lfsim_a_ op lfsim_b_))                                                         \
      ::lfsim::detail::check_op_failed(__FILE__, __LINE__, #a " " #op " " #b, lfsim_a_,  \
                                       lfsim_b_);                                        \
  } while (0)
#define LFSIM_CHECK_EQ(a, b) LFSIM_CHECK_OP_(a, b, ==)
#define LFSIM_CHECK_NE(a, b) LFSIM_CHECK_OP_(a, b, !=)
#define LFSIM_CHECK_LT(a, b) LFSIM_CHECK_OP_(a, b, <)
#define LFSIM_CHECK_LE(a, b) LFSIM_CHECK_OP_(a, b, <=)
#define LFSIM_CHECK_GT(a, b) LFSIM_CHECK_OP_(a, b, >)
#define LFSIM_CHECK_GE(a, b) LFSIM_CHECK_OP_(a, b, >=)
