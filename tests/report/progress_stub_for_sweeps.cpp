// Test-only stand-ins for the report writer's Progress, Table::column,
// pareto_front and cheapest_within (report.h), so that the sweep tests link
// on their own: Progress counts units, the rest as report.h specifies.
#include <chrono>
#include <cmath>
#include <limits>

#include "lfsim/report/report.h"

namespace lfsim::report {

struct Progress::State {
  int total = 0, done = 0;
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
};

Progress::Progress(bool) : state_(std::make_shared<State>()) {}
void Progress::add_work(int units, const std::string&) { state_->total += units; }
void Progress::step(const std::string&) { ++state_->done; }
void Progress::finish() {}
double Progress::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - state_->t0).count();
}

int Table::column(const std::string& key) const {
  for (std::size_t i = 0; i < columns.size(); ++i)
    if (columns[i].key == key) return static_cast<int>(i);
  return -1;
}

namespace {
bool finite_at(const Table& t, std::size_t r, int c, double* v) {
  if (c < 0 || !t.rows[r][c].is_number()) return false;
  *v = t.rows[r][c].get<double>();
  return std::isfinite(*v);
}
}  // namespace

std::vector<std::size_t> pareto_front(const Table& table, const std::string& x, const std::string& y) {
  const int xi = table.column(x), yi = table.column(y);
  std::vector<std::size_t> out;
  for (std::size_t r = 0; r < table.rows.size(); ++r) {
    double xr, yr;
    if (!finite_at(table, r, xi, &xr) || !finite_at(table, r, yi, &yr)) continue;
    bool beaten = false;
    for (std::size_t q = 0; q < table.rows.size() && !beaten; ++q) {
      double xq, yq;
      if (q == r || !finite_at(table, q, xi, &xq) || !finite_at(table, q, yi, &yq)) continue;
      beaten = xq <= xr && yq <= yr && (xq < xr || yq < yr);
    }
    if (!beaten) out.push_back(r);
  }
  return out;
}

std::optional<std::size_t> cheapest_within(const Table& table, const std::string& cost, const std::string& error,
                                           double target) {
  const int ci = table.column(cost), ei = table.column(error);
  std::optional<std::size_t> best;
  double best_cost = std::numeric_limits<double>::infinity();
  for (std::size_t r = 0; r < table.rows.size(); ++r) {
    double c, e;
    if (!finite_at(table, r, ci, &c) || !finite_at(table, r, ei, &e) || e > target) continue;
    if (c < best_cost) best = r, best_cost = c;
  }
  return best;
}

}  // namespace lfsim::report
