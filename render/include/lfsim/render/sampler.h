// Low-discrepancy sampler: Owen-scrambled Sobol (0,2)-sequence, padded per
// 2-D dimension pair (each pair gets its own scramble and its own shuffle of
// the sample index). Every number derives from (seed, pixel, sample,
// dimension) alone (DESIGN.md "Randomness"), so results do not depend on
// threads, tiles, resume or shards.
#pragma once

#include <array>
#include <cstdint>

#include "lfsim/render/types.h"

namespace lfsim::render {

std::uint64_t mix_hash(std::uint64_t a, std::uint64_t b);

class Sampler {
 public:
  Sampler(std::uint64_t seed, int sample_count) : seed_(seed), spp_(sample_count) {}
  // Start sample `sample_index` of pixel `pixel_index`.
  void start(std::uint64_t pixel_index, int sample_index);
  double get1d();
  Vec2 get2d();
  int sample_count() const { return spp_; }

 private:
  std::uint64_t seed_;
  int spp_;
  std::uint64_t pixel_ = 0;
  int sample_ = 0;
  int dim_ = 0;
  std::uint64_t pixel_hash_ = 0;
  // Each dimension's hash depends on (seed, pixel, dimension) only, so the
  // samples of one pixel share it: cached for the first kCachedDims
  // dimensions, valid where stamp_ equals the pixel's generation.
  static constexpr int kCachedDims = 64;
  std::uint32_t generation_ = 0;
  std::array<std::uint32_t, kCachedDims> stamp_{};
  std::array<std::uint64_t, kCachedDims> dim_hash_{};
  std::uint64_t dimension_hash(int dim);
  std::uint32_t shuffled_index(std::uint32_t hash) const;
};

}  // namespace lfsim::render
