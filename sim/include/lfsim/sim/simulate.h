// Simulating a capture: a rig's views rendered into a dataset (docs/design.md
// "Dataset", docs/dataset.md) with exact ground truth.
//
// Crash safety: every file is written to a temporary name and renamed; a
// view counts as done once its log entry (written after its images) exists in
// <dataset>/.lfsim-partial/. Rerunning the same command after a kill renders
// only the missing views. dataset.json, the manifest, is written last, so it
// never lists a missing image. The finished dataset is byte-identical to an
// uninterrupted run (every file but log.json).
//
// Sharding: --shard K/N renders views i with i % N == K - 1 into its own
// folder and finishes with shard.json instead of dataset.json; merge() joins
// the N shard folders into the dataset a single run writes.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "lfsim/core/json.h"
#include "lfsim/sim/rig.h"

namespace lfsim::sim {

struct SimulateOptions {
  std::filesystem::path output;
  int shard = 1, shard_count = 1;     // K/N, K in 1..N
  int threads = 0;                    // 0 = all cores
  bool progress = true;               // progress bar when stderr is a terminal
  bool quiet = false;                 // no messages on stderr
  std::vector<std::string> exports;   // added to the rig's exports
  // Called with (views done, views of this shard) before the first view and
  // after each one, on the calling thread; an exception it throws stops the
  // run as a failed view would (what is done stays resumable).
  std::function<void(int done, int total)> on_progress;
  void Check() const;
};

struct SimulateReport {
  int views_total = 0;     // views of the rig
  int views_shard = 0;     // views of this shard
  int views_rendered = 0;  // rendered by this run (the rest were done already)
  double setup_s = 0;      // loading, BVH build, ground truth (paid once)
  double render_s = 0;     // sum over rendered views
  std::string integrator, reason;
  bool complete = false;   // dataset.json (or shard.json) written
};

SimulateReport simulate(const Rig& rig, const SimulateOptions& options);

// Joins shard folders (each finished with shard.json) into `output`.
// InputError when shards are missing, duplicated, of different rigs, or
// unfinished.
void merge(const std::vector<std::filesystem::path>& shards, const std::filesystem::path& output,
           bool quiet = false);

}  // namespace lfsim::sim
