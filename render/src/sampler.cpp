#include "lfsim/render/sampler.h"

namespace lfsim::render {
namespace sampler_detail {

// Kensler's hash-based permutation of [0, n) (Correlated Multi-Jittered
// Sampling, 2013): a random shuffle of the sample index per dimension pair.
std::uint32_t permute(std::uint32_t i, std::uint32_t n, std::uint32_t p) {
  if (n <= 1) return 0;
  std::uint32_t w = n - 1;
  w |= w >> 1;
  w |= w >> 2;
  w |= w >> 4;
  w |= w >> 8;
  w |= w >> 16;
  do {
    i ^= p;
    i *= 0xe170893du;
    i ^= p >> 16;
    i ^= (i & w) >> 4;
    i ^= p >> 8;
    i *= 0x0929eb3fu;
    i ^= p >> 23;
    i ^= (i & w) >> 1;
    i *= 1u | p >> 27;
    i *= 0x6935fa69u;
    i ^= (i & w) >> 11;
    i *= 0x74dcb303u;
    i ^= (i & w) >> 2;
    i *= 0x9e501cc3u;
    i ^= (i & w) >> 2;
    i *= 0xc860a3dfu;
    i &= w;
    i ^= i >> 5;
  } while (i >= n);
  return (i + p) % n;
}

}  // namespace sampler_detail

std::uint64_t mix_hash(std::uint64_t a, std::uint64_t b) {
  // splitmix64 finaliser over a combined word.
  std::uint64_t z = a * 0x9E3779B97F4A7C15ull ^ (b + 0x7F4A7C159E3779B9ull + (a << 6) + (a >> 2));
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

void Sampler::start(std::uint64_t pixel_index, int sample_index) {
  if (generation_ == 0 || pixel_index != pixel_) {
    if (++generation_ == 0) {  // wrapped: no stamp may match a new generation by chance
      stamp_.fill(0);
      generation_ = 1;
    }
    pixel_ = pixel_index;
    pixel_hash_ = mix_hash(seed_, pixel_index);
  }
  sample_ = sample_index;
  dim_ = 0;
}

}  // namespace lfsim::render
