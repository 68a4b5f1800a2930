// `lfsim bench lightfield` (docs/lightfield.md "Benchmarks: lfsim bench
// lightfield"): novel-view quality against the number of captured views and
// the baseline, and two capture designs (a camera moved through a grid, one
// photo of a mirror array) compared at equal capture cost.
#pragma once

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace lfsim::cli {

struct BenchLightfieldArgs {
  std::string output = "lfsim-bench-lightfield";
  std::string scene = "tagroom";      // study 1's scene (study 2 is the tag room's)
  std::vector<std::string> methods;   // empty: every method
  double spacing = 0;                 // study 1's dense spacing in metres; 0: Sizes' default (5 cm)
  bool quick = false;                 // small images, few samples (what the tests run)
  bool quiet = false;
  int threads = 0;
};

// Adds `lightfield` to the `bench` command.
CLI::App* add_bench_lightfield_command(CLI::App& bench, BenchLightfieldArgs& args);
// Runs both studies; returns the exit code (InputError for bad options).
int run_bench_lightfield(const BenchLightfieldArgs& args);

}  // namespace lfsim::cli
