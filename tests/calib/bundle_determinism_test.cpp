// The bundle adjustment must not depend on where its parameter vectors land
// on the heap (docs/design.md, "Randomness and determinism"): ceres::
// Covariance orders the parameter blocks by their addresses, so blocks in
// separate allocations made the Jacobian's column order, and with it the last
// digits of every covariance, and on estimated layouts the iterates, depend
// on the state of the heap. Here the same problem is solved after several
// different heap histories and every result must be bit-identical.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "bundle_problems.h"

#include "lfsim/calib/bundle.h"
#include "lfsim/core/apriltag.h"

namespace lfsim::calib {
namespace {

using test::kDeg;

// A room of tags seen by cameras near the origin, with 0.2 px noise, the
// views and tags (but the gauge, tag 0) perturbed from the truth: the
// estimated-layout problem of `lfsim calibrate` without a marker map.
BundleProblem noisy_room(std::uint64_t seed, int n_tags, int n_views) {
  BundleProblem pb = test::make_room(seed, n_tags, n_views);
  std::mt19937_64 rng(seed + 1);
  test::add_noise(pb, rng, 0.2);
  for (Rigid3& T : pb.T_world_cam) T = test::perturb(T, rng, 1.5 * kDeg, 0.03);
  for (int t = 1; t < n_tags; ++t) pb.T_world_tag[t] = test::perturb(pb.T_world_tag[t], rng, 2 * kDeg, 0.03);
  return pb;
}

BundleOptions layout_options() {
  BundleOptions opt;
  opt.estimate_intrinsics = true;
  opt.estimate_distortion = {true, true, false, false, false};
  opt.estimate_tags = true;
  opt.gauge_tag = 0;
  return opt;
}

// Solves pb after a heap history given by `pattern`: blocks of the sizes
// std::vector growth produces for the parameter arrays (multiples of 8, 24
// and 32 bytes) are allocated in ascending (pattern odd) or descending size
// order, every second one (or third, ...) kept, so the free lists the solve
// allocates from hold chunks in a different address order each time.
BundleResult solve_after_heap_history(const BundleProblem& pb, const BundleOptions& opt, int pattern) {
  std::mt19937_64 rng(1000 + pattern);
  std::uniform_int_distribution<int> count(1, 64);
  std::vector<std::size_t> sizes;
  for (int s = 1; s <= 64; s *= 2)
    for (int unit : {8, 24, 32}) sizes.push_back(std::size_t(unit) * s);
  if (pattern % 2 == 0) std::reverse(sizes.begin(), sizes.end());
  std::vector<std::unique_ptr<char[]>> kept, freed;
  for (int round = 0; round < pattern; ++round)
    for (std::size_t s : sizes) {
      const int n = count(rng);
      for (int i = 0; i < n; ++i) {
        auto block = std::make_unique<char[]>(s);
        ((i + round) % (2 + pattern % 3) == 0 ? kept : freed).push_back(std::move(block));
      }
    }
  if (pattern % 3 == 0) std::reverse(freed.begin(), freed.end());
  freed.clear();
  return bundle_adjust(pb, opt);
}

template <class M>
bool same_bits(const std::vector<M>& a, const std::vector<M>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (std::memcmp(a[i].data(), b[i].data(), sizeof(double) * a[i].size()) != 0) return false;
  return true;
}

void expect_bit_identical(const BundleResult& a, const BundleResult& b, int pattern) {
  EXPECT_EQ(a.iterations, b.iterations) << "heap pattern " << pattern;
  EXPECT_EQ(a.message, b.message) << "heap pattern " << pattern;
  for (std::size_t v = 0; v < a.T_world_cam.size(); ++v)
    EXPECT_EQ(std::memcmp(a.T_world_cam[v].data(), b.T_world_cam[v].data(), 16 * sizeof(double)), 0)
        << "view " << v << ", heap pattern " << pattern;
  for (std::size_t t = 0; t < a.T_world_tag.size(); ++t)
    EXPECT_EQ(std::memcmp(a.T_world_tag[t].data(), b.T_world_tag[t].data(), 16 * sizeof(double)), 0)
        << "tag " << t << ", heap pattern " << pattern;
  EXPECT_TRUE(same_bits(a.view_covariance, b.view_covariance)) << "heap pattern " << pattern;
  EXPECT_TRUE(same_bits(a.tag_covariance, b.tag_covariance)) << "heap pattern " << pattern;
  EXPECT_EQ(std::memcmp(a.camera_covariance.data(), b.camera_covariance.data(), 81 * sizeof(double)), 0)
      << "heap pattern " << pattern;
  EXPECT_EQ(a.camera.fx, b.camera.fx);
  EXPECT_EQ(a.sigma_px, b.sigma_px);
}

// 110 free parameters: DENSE_QR solve, DENSE_SVD covariance.
TEST(BundleDeterminism, SmallLayoutProblemIndependentOfHeapState) {
  const BundleProblem pb = noisy_room(80, 10, 8);
  const BundleOptions opt = layout_options();
  const BundleResult ref = bundle_adjust(pb, opt);
  ASSERT_EQ(ref.status, Status::kOk) << ref.message;
  ASSERT_GT(ref.view_covariance[1].norm(), 0);
  for (int pattern = 1; pattern <= 8; ++pattern) expect_bit_identical(ref, solve_after_heap_history(pb, opt, pattern), pattern);
}

// Over 300 free parameters: SPARSE_SCHUR solve (Ceres' automatic elimination
// ordering), SPARSE_QR covariance.
TEST(BundleDeterminism, LargeLayoutProblemIndependentOfHeapState) {
  const BundleProblem pb = noisy_room(90, 24, 36);
  const BundleOptions opt = layout_options();
  const BundleResult ref = bundle_adjust(pb, opt);
  ASSERT_EQ(ref.status, Status::kOk) << ref.message;
  ASSERT_GT(ref.parameters, 300);
  for (int pattern = 1; pattern <= 6; ++pattern) expect_bit_identical(ref, solve_after_heap_history(pb, opt, pattern), pattern);
}

}  // namespace
}  // namespace lfsim::calib
