// TagDetector against exact ground truth from tests/support/synth.h: option
// checks, the pixel convention (library and refined corners), mirrored tags
// and the flip mapping, the mirrored tagStandard41h12 id 1597 that also
// decodes directly, small, cut and occluded tags, and no false detections.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "lfsim/calib/detect.h"
#include "lfsim/core/error.h"
#include "synth.h"

namespace lfsim::calib {
namespace {

using test::PixelFilter;
using test::SynthOptions;
using test::SynthResult;
using test::SynthTag;
using test::SynthTruth;

CameraModel camera() { return CameraModel::pinhole(640, 480, 600, 600); }

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5))];
}

// The detection of the same physical tag (id and mirror sense), or nullptr.
const TagDetection* find(const std::vector<TagDetection>& dets, const SynthTruth& t) {
  for (const TagDetection& d : dets)
    if (d.id == t.id && d.mirrored == (t.mirror >= 0)) return &d;
  return nullptr;
}

double max_corner_error(const std::array<Vec2, 4>& c, const SynthTruth& t) {
  double e = 0;
  for (int k = 0; k < 4; ++k) e = std::max(e, (c[k] - t.corners_px[k]).norm());
  return e;
}

Vec3 pixel_point(double px, double py, double z) { return Vec3((px - 319.5) / 600 * z, (py - 239.5) / 600 * z, z); }

TEST(DetectorOptions, CheckRejectsBadValues) {
  DetectorOptions o;
  EXPECT_NO_THROW(o.Check());
  auto expect_bad = [](DetectorOptions bad) {
    EXPECT_THROW(bad.Check(), InputError);
    EXPECT_THROW(TagDetector{bad}, InputError);
  };
  DetectorOptions b = o;
  b.decimate = 0.5;
  expect_bad(b);
  b = o;
  b.decimate = NAN;
  expect_bad(b);
  b = o;
  b.sigma = -0.1;
  expect_bad(b);
  b = o;
  b.family = "tag99h1";
  expect_bad(b);
  b = o;
  b.max_hamming = 4;
  expect_bad(b);
  b = o;
  b.threads = -1;
  expect_bad(b);
  b = o;
  b.refine_options.search_px = 0;
  expect_bad(b);
  b = o;
  b.refine_options.max_edge_rms_px = -1;
  expect_bad(b);
}

// Six tags, every filter: all found with the right id; library corners
// within the library's accuracy, refined corners an order of magnitude better.
TEST(TagDetector, FindsTagsWithAccurateCorners) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (PixelFilter f : {PixelFilter::kBox, PixelFilter::kGaussian, PixelFilter::kBilinear})
    for (double noise : {0.0, 2.0 / 255}) {
      std::vector<SynthTag> tags;
      for (int i = 0; i < 6; ++i) {
        SynthTag t;
        t.id = 10 + 37 * i;
        t.size = 0.1;  // 60 px fronto-parallel at 1 m
        t.T_world_tag = test::tag_pose_cam(pixel_point(110 + 210 * (i % 3), 130 + 220 * (i / 3), 1.0), 0.6 * u(rng),
                                           0.6 * u(rng), M_PI * u(rng));
        tags.push_back(t);
      }
      SynthOptions so;
      so.filter = f;
      so.noise_sigma = noise;
      so.seed = 11;
      so.linear_from_encoded = true;  // as load_grey
      const SynthResult s = test::synthesize(camera(), Rigid3::Identity(), tags, so);
      for (double decimate : {1.0, 2.0}) {
        DetectorOptions o;
        o.decimate = decimate;
        const TagDetector det(o);
        const std::vector<TagDetection> found = det.detect(s.image);
        std::vector<double> lib, ref;
        int refined = 0;
        for (const SynthTruth& t : s.truth) {
          const TagDetection* d = find(found, t);
          ASSERT_NE(d, nullptr) << "missed id " << t.id;
          EXPECT_FALSE(d->mirrored);
          refined += d->refined;
          for (int k = 0; k < 4; ++k) {
            lib.push_back((d->corners_library[k] - t.corners_px[k]).norm());
            ref.push_back((d->corners[k] - t.corners_px[k]).norm());
          }
        }
        EXPECT_EQ(found.size(), s.truth.size());
        EXPECT_EQ(refined, static_cast<int>(s.truth.size()));
        std::printf("[detect %s noise %.4f decimate %.0f] library median %.3f p95 %.3f px; refined median %.4f p95 %.4f px\n",
                    f == PixelFilter::kBox ? "box" : f == PixelFilter::kGaussian ? "gaussian" : "bilinear", noise,
                    decimate, quantile(lib, 0.5), quantile(lib, 0.95), quantile(ref, 0.5), quantile(ref, 0.95));
        EXPECT_LT(quantile(lib, 0.5), 0.5);
        const bool gauss = f == PixelFilter::kGaussian;  // see refine_test.cpp
        EXPECT_LT(quantile(ref, 0.5), noise > 0 ? 0.025 : (gauss ? 0.012 : 0.005));
        EXPECT_LT(quantile(ref, 0.95), noise > 0 ? 0.06 : (gauss ? 0.1 : 0.015));
      }
    }
}

// A mirror plane z = 1.2 facing the camera; tags between camera and mirror
// face it (printed face along +z world), so only their mirror images are seen.
struct MirrorScene {
  SynthOptions options;
  std::vector<SynthTag> tags;
};

MirrorScene mirror_scene(const std::string& family, int id, double size) {
  MirrorScene m;
  Plane mirror;
  mirror.n = Vec3(0, 0, -1);
  mirror.d = -1.2;
  m.options.mirrors.push_back(mirror);
  SynthTag t;
  t.family = family;
  t.id = id;
  t.size = size;
  // Virtual image at z = 1.6, at pixel (200, 240); the real tag at z = 0.8.
  Rigid3 T = test::tag_pose_cam(pixel_point(200, 240, 1.6), 0.25, -0.2, 0.4);
  // The real tag: a proper pose whose mirror image is T with x mirrored
  // (what a mirror does to a print); synth draws it at M * T_world_tag.
  t.T_world_tag.matrix() = reflection(mirror) * T.matrix() * Vec4(-1, 1, 1, 1).asDiagonal();
  m.tags.push_back(t);
  return m;
}

TEST(TagDetector, MirroredTagsMapBackToPhysicalCorners) {
  MirrorScene m = mirror_scene("tag36h11", 5, 0.1);
  SynthTag direct;
  direct.id = 9;
  direct.size = 0.1;
  direct.T_world_tag = test::tag_pose_cam(pixel_point(460, 240, 1.0), -0.3, 0.1, -0.2);
  m.tags.push_back(direct);
  m.options.noise_sigma = 1.0 / 255;
  const SynthResult s = test::synthesize(camera(), Rigid3::Identity(), m.tags, m.options);
  ASSERT_EQ(s.truth.size(), 2u);  // the direct view of tag 0 and the mirror view of tag 1 face away
  DetectorOptions o;
  o.mirrored = true;
  o.decimate = 1;
  const TagDetector det(o);
  const std::vector<TagDetection> found = det.detect(s.image);
  ASSERT_EQ(found.size(), 2u);
  for (const SynthTruth& t : s.truth) {
    const TagDetection* d = find(found, t);
    ASSERT_NE(d, nullptr) << "id " << t.id << " mirror " << t.mirror;
    EXPECT_LT(max_corner_error(d->corners_library, t), 0.5) << "id " << t.id;
    EXPECT_TRUE(d->refined);
    EXPECT_LT(max_corner_error(d->corners, t), 0.05) << "id " << t.id;
    std::printf("[mirror] id %d mirrored %d: library max %.3f px, refined max %.4f px\n", d->id, d->mirrored,
                max_corner_error(d->corners_library, t), max_corner_error(d->corners, t));
  }
}

// A mirrored tagStandard41h12 id 1597 also decodes on the unflipped image as
// a valid 1597 with 2 corrected bits; the flipped reading (0 bits) must win.
TEST(TagDetector, MirroredStandard41h12Id1597IsMirrored) {
  MirrorScene m = mirror_scene("tagStandard41h12", 1597, 0.1);
  const SynthResult s = test::synthesize(camera(), Rigid3::Identity(), m.tags, m.options);
  ASSERT_EQ(s.truth.size(), 1u);
  DetectorOptions o;
  o.family = "tagStandard41h12";
  o.decimate = 1;
  {
    const TagDetector direct_only(o);  // the hazard itself
    for (const TagDetection& d : direct_only.detect(s.image))
      std::printf("[41h12 direct pass] id %d hamming %d mirrored %d\n", d.id, d.hamming, d.mirrored);
  }
  o.mirrored = true;
  const TagDetector det(o);
  const std::vector<TagDetection> found = det.detect(s.image);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].id, 1597);
  EXPECT_TRUE(found[0].mirrored);
  EXPECT_EQ(found[0].hamming, 0);
  EXPECT_LT(max_corner_error(found[0].corners, s.truth[0]), 0.05);
}

TEST(TagDetector, NoFalseDetectionsOnNoise) {
  SynthOptions so;
  so.noise_sigma = 0.08;
  for (const std::string family : {"tag36h11", "tagStandard41h12", "tag25h9"}) {
    so.seed = 5;
    const SynthResult s = test::synthesize(camera(), Rigid3::Identity(), {}, so);
    DetectorOptions o;
    o.family = family;
    o.mirrored = true;
    o.max_hamming = 1;
    const TagDetector det(o);
    EXPECT_TRUE(det.detect(s.image).empty()) << family;
  }
}

// Tags of 8-14 px: may be missed, never a wrong id; refined corners correct.
TEST(TagDetector, SmallTagsNeverWrong) {
  std::vector<SynthTag> tags;
  for (int i = 0; i < 12; ++i) {
    SynthTag t;
    t.id = 100 + i;
    t.size = (8 + 0.5 * i) / 600.0;
    t.T_world_tag = test::tag_pose_cam(pixel_point(60 + 100 * (i % 6), 150 + 200 * (i / 6), 1.0), 0.3, 0.2, 0.3 * i);
    tags.push_back(t);
  }
  SynthOptions so;
  so.filter = PixelFilter::kGaussian;
  so.noise_sigma = 2.0 / 255;
  const SynthResult s = test::synthesize(camera(), Rigid3::Identity(), tags, so);
  DetectorOptions o;
  o.decimate = 1;
  const TagDetector det(o);
  int found = 0, refined = 0;
  double worst_refined = 0;
  for (const TagDetection& d : det.detect(s.image)) {
    const SynthTruth* t = nullptr;
    for (const SynthTruth& x : s.truth)
      if (x.id == d.id) t = &x;
    ASSERT_NE(t, nullptr) << "wrong id " << d.id;
    ++found;
    EXPECT_LT(max_corner_error(d.corners_library, *t), 1.0);
    if (d.refined) {
      ++refined;
      worst_refined = std::max(worst_refined, max_corner_error(d.corners, *t));
      EXPECT_LT(max_corner_error(d.corners, *t), 0.5) << "id " << d.id;
    }
  }
  std::printf("[small tags] %d of %zu found, %d refined, worst refined corner %.3f px\n", found, tags.size(), refined,
              worst_refined);
}

// Tags cut by the image border and a half-occluded tag: never a refined
// corner off by more than 1 px, never a refined corner outside the image.
TEST(TagDetector, CutAndOccludedTagsNeverGarbage) {
  std::vector<SynthTag> tags;
  const double xs[] = {-10, 650, 320, 320};
  const double ys[] = {240, 200, -15, 495};
  for (int i = 0; i < 4; ++i) {
    SynthTag t;
    t.id = 200 + i;
    t.size = 0.12;
    t.T_world_tag = test::tag_pose_cam(pixel_point(xs[i], ys[i], 1.0), 0.2, -0.1, 0.2 + i);
    tags.push_back(t);
  }
  SynthTag occluded;
  occluded.id = 300;
  occluded.size = 0.12;
  occluded.T_world_tag = test::tag_pose_cam(pixel_point(200, 240, 1.0), 0.1, 0.1, 0.3);
  tags.push_back(occluded);
  // Slightly cut (one corner a few px past the border) and slightly occluded
  // (a small patch over the middle of one side): the library still finds
  // these, so the refinement must either give the right corners or refuse.
  const double cut_x[] = {34, 600, 150}, cut_y[] = {60, 420, 446};
  for (int i = 0; i < 3; ++i) {
    SynthTag t;
    t.id = 210 + i;
    t.size = 0.12;
    t.T_world_tag = test::tag_pose_cam(pixel_point(cut_x[i], cut_y[i], 1.0), 0.15, 0.1, 0.75);
    tags.push_back(t);
  }
  SynthTag nicked;
  nicked.id = 310;
  nicked.size = 0.12;
  nicked.T_world_tag = test::tag_pose_cam(pixel_point(430, 240, 1.0), 0.1, -0.1, 0.0);
  tags.push_back(nicked);
  SynthOptions so;
  so.noise_sigma = 2.0 / 255;
  so.occluders.push_back({200, 180, 260, 300, 0.35});
  so.occluders.push_back({466, 232, 476, 244, 0.35});  // over the right side of tag 310
  const SynthResult s = test::synthesize(camera(), Rigid3::Identity(), tags, so);
  DetectorOptions o;
  o.decimate = 1;
  const TagDetector det(o);
  int cut_or_nicked = 0;
  for (const TagDetection& d : det.detect(s.image)) {
    cut_or_nicked += d.id >= 210 && d.id != 300;
    const SynthTruth* t = nullptr;
    for (const SynthTruth& x : s.truth)
      if (x.id == d.id) t = &x;
    ASSERT_NE(t, nullptr) << "wrong id " << d.id;
    std::printf("[cut/occluded] id %d refined %d: library max %.3f px, corners max %.3f px\n", d.id, d.refined,
                max_corner_error(d.corners_library, *t), max_corner_error(d.corners, *t));
    if (d.refined) {
      EXPECT_LT(max_corner_error(d.corners, *t), 1.0) << "id " << d.id;
      for (const Vec2& c : d.corners) EXPECT_TRUE(c.x() >= -0.5 && c.y() >= -0.5 && c.x() <= 639.5 && c.y() <= 479.5);
    }
  }
  EXPECT_GE(cut_or_nicked, 1) << "the scene must contain found tags that are cut or partly occluded";
}

}  // namespace
}  // namespace lfsim::calib
