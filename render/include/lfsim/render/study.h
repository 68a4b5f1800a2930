// The integrator study (`lfsim bench integrators`): every scene rendered with
// every integrator at several sample counts, each image compared with a
// reference render. Per cell: success, time (median of repetitions), relative
// MSE against the reference and efficiency 1 / (relMSE x seconds); per scene,
// which integrator auto picks and whether its efficiency is the best or
// within 10 % of it. The reference is the best unbiased integrator (path) at
// the largest affordable sample count, rendered as two independent halves:
// their difference estimates the reference's own error, and a scene whose
// reference has not converged says so instead of ranking integrators
// against noise.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "lfsim/core/json.h"

namespace lfsim::render {

struct StudyOptions {
  std::vector<std::string> scenes;  // scene files or built-in names; empty = every built-in scene
  std::vector<std::string> integrators{"direct", "path"};
  std::vector<int> spp{1, 4, 16};
  int reference_spp = 256;          // split into two halves of different seeds
  int repeats = 3;                  // timing repetitions (median reported)
  double scale = 0.25;              // image resolution scale (intrinsics scaled with it)
  int threads = 0;                  // 0 = all cores
  std::uint64_t seed = 1;
  bool progress = true;             // one line per cell on stderr
  // Reference's own relMSE above this: "not converged" (no ranking at all).
  // Otherwise a sample count is ranked when the reference's own relMSE is at
  // most a tenth of every cell's there.
  double converged_rel_mse = 1e-2;
  void Check() const;               // InputError for impossible values
};

struct StudyCell {
  std::string integrator;
  int spp = 0;
  bool success = false;
  std::string failure;        // why not (exception, NaN, black image)
  double seconds = 0;         // median over repeats
  double seconds_per_spp = 0;
  double rays_per_sample = 0;  // traced, camera rays included
  double rel_mse = 0;         // against the reference (includes the reference's own error)
  double efficiency = 0;      // 1 / (rel_mse * seconds)
};

struct StudyScene {
  std::string scene;
  int width = 0, height = 0;
  // auto's pick and its reason per sample count (as options.spp): auto
  // weighs each integrator's expected error at that budget.
  std::vector<std::string> auto_choice, auto_reason;
  double reference_seconds = 0;
  double reference_rel_mse = 0;  // its own error, from the two halves
  bool reference_converged = false;
  std::vector<StudyCell> cells;
  // Per sample count: auto's efficiency over the best one's (1 = best), or
  // negative when not ranked (reference not accurate enough there, auto's
  // cell failed).
  std::vector<double> auto_ratio;
};

struct StudyResult {
  StudyOptions options;
  std::vector<StudyScene> scenes;
  Json to_json() const;
  std::string markdown() const;  // the table, a row per scene and sample count
};

// Writes, when `image_dir` is not empty, each scene's reference and every
// cell's image as PNG there.
StudyResult run_integrator_study(const StudyOptions& options, const std::string& image_dir = "");

}  // namespace lfsim::render
