// Low-discrepancy sampler: Owen-scrambled Sobol (0,2)-sequence, padded per
// 2-D dimension pair (each pair gets its own scramble and its own shuffle of
// the sample index). Every number derives from (seed, pixel, sample,
// dimension) alone (docs/design.md "Randomness"), so results do not depend on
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
  // The next dimension get1d / get2d draws (a path resumed elsewhere).
  int dimension() const { return dim_; }
  void set_dimension(int dim) { dim_ = dim; }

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

// The scrambles, inline: the integrators draw a few numbers per bounce.
namespace sampler_detail {

// Bits within each byte, then the bytes (one bswap instruction).
constexpr std::uint32_t reverse_bits(std::uint32_t v) {
  v = ((v >> 1) & 0x55555555u) | ((v & 0x55555555u) << 1);
  v = ((v >> 2) & 0x33333333u) | ((v & 0x33333333u) << 2);
  v = ((v >> 4) & 0x0F0F0F0Fu) | ((v & 0x0F0F0F0Fu) << 4);
  return __builtin_bswap32(v);
}

// First two Sobol dimensions: van der Corput, and the (0,2)-sequence
// partner with direction numbers v_{k+1} = v_k ^ (v_k >> 1).
constexpr std::uint32_t sobol_dim1(std::uint32_t i) {
  std::uint32_t r = 0;
  for (std::uint32_t v = 1u << 31; i; i >>= 1, v ^= v >> 1)
    if (i & 1u) r ^= v;
  return r;
}

// Hash-based Owen scrambling (Laine-Karras permutation with the constants of
// Burley 2020, "Practical Hash-based Owen Scrambling"). laine_karras() flips
// each bit by a hash of the bits below it; applied to bit-reversed values it
// is a nested uniform (Owen) scramble.
inline std::uint32_t laine_karras(std::uint32_t v, std::uint32_t seed) {
  v ^= v * 0x3d20adeau;
  v += seed;
  v *= (seed >> 16) | 1u;
  v ^= v * 0x05526c56u;
  v ^= v * 0x53a22864u;
  return v;
}

// Sobol dimension 1 is linear over GF(2) in the index bits, and so is bit
// reversal: four byte tables give it already reversed.
struct Sobol1Tables {
  std::uint32_t t[4][256] = {};
  constexpr Sobol1Tables() {
    for (int b = 0; b < 4; ++b)
      for (std::uint32_t i = 0; i < 256; ++i) t[b][i] = reverse_bits(sobol_dim1(i << (8 * b)));
  }
};
inline constexpr Sobol1Tables kSobol1;  // built at compile time
// reverse_bits(sobol_dim1(i)).
inline std::uint32_t sobol1_reversed(std::uint32_t i) {
  const auto& t = kSobol1.t;
  return t[0][i & 255] ^ t[1][(i >> 8) & 255] ^ t[2][(i >> 16) & 255] ^ t[3][i >> 24];
}

// Owen-scrambled sample in [0, 1) from a Sobol value given in bit-reversed
// form (the van der Corput dimension is the index itself, reversed).
inline double scrambled(std::uint32_t reversed_value, std::uint32_t seed) {
  return static_cast<double>(reverse_bits(laine_karras(reversed_value, seed))) * 0x1p-32;
}

// Kensler's permutation (sample counts that are not powers of two).
std::uint32_t permute(std::uint32_t i, std::uint32_t n, std::uint32_t p);

}  // namespace sampler_detail

inline std::uint64_t Sampler::dimension_hash(int dim) {
  if (dim >= kCachedDims) return mix_hash(pixel_hash_, static_cast<std::uint64_t>(dim));
  if (stamp_[dim] != generation_) {
    dim_hash_[dim] = mix_hash(pixel_hash_, static_cast<std::uint64_t>(dim));
    stamp_[dim] = generation_;
  }
  return dim_hash_[dim];
}

inline std::uint32_t Sampler::shuffled_index(std::uint32_t h) const {
  using namespace sampler_detail;
  const auto i = static_cast<std::uint32_t>(sample_);
  const auto n = static_cast<std::uint32_t>(spp_);
  // For power-of-two counts, a nested uniform scramble of the index (Burley
  // 2020: laine_karras on the reversed bits, so each bit is flipped by a hash
  // of the bits above it); its low k bits are a permutation of [0, 2^k).
  // Not laine_karras(i) itself: that flips bit j by the bits below it, so
  // bit 0 (the first digit of every dimension) only flips by a constant and
  // every dimension of a sample lands in the same half, quarter, ... as all
  // the others. Other counts use Kensler's permutation.
  if ((n & (n - 1)) == 0) return reverse_bits(laine_karras(reverse_bits(i), h)) & (n - 1);
  return permute(i, n, h);
}

inline Vec2 Sampler::get2d() {
  using namespace sampler_detail;
  const std::uint64_t h = dimension_hash(dim_);
  dim_ += 2;
  const std::uint32_t idx = shuffled_index(static_cast<std::uint32_t>(h));
  return Vec2(scrambled(idx, static_cast<std::uint32_t>(h >> 32)),
              scrambled(sobol1_reversed(idx), static_cast<std::uint32_t>(h >> 16) ^ 0x68bc21ebu));
}

inline double Sampler::get1d() {
  using namespace sampler_detail;
  const std::uint64_t h = dimension_hash(dim_);
  dim_ += 1;
  const std::uint32_t idx = shuffled_index(static_cast<std::uint32_t>(h));
  return scrambled(idx, static_cast<std::uint32_t>(h >> 32));
}

}  // namespace lfsim::render
