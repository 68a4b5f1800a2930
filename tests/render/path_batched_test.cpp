// The path tracer's batched core (render/src/path_wavefront.h):
// byte-identical output across threads and tile sizes, the scalar path
// tracer's image up to float rounding (both draw the same random numbers in
// the same dimension order, so most pixels agree to float precision and the
// image mean to much better than its noise), and a bounded difference
// between Highway's SIMD targets.
#include <gtest/gtest.h>

#include <hwy/targets.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include "lfsim/render/integrators.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"
#include "lfsim/scenes/loader.h"

namespace lfsim::render {
namespace {

// A room of constant diffuse walls (the kernels' surfaces), an AprilTag and
// a two-sided board (shaded by the scalar vertex), a ceiling panel and a
// point light; box filter, so camera rays carry pixel footprints to the tag.
// No right or front wall: some camera rays miss (the alpha channel, compared
// with the colours).
std::string room_xml(int spp, int seed,
                     const std::string& board = "<bsdf type=\"twosided\"><bsdf type=\"diffuse\"><rgb name=\"reflectance\" "
                                                "value=\"0.5\"/></bsdf></bsdf>") {
  const std::string wall = "<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0.7, 0.6, 0.5\"/></bsdf>";
  return "<scene version=\"3.0.0\">"
         "<sensor type=\"perspective\"><float name=\"fov\" value=\"60\"/>"
         "<transform name=\"to_world\"><lookat origin=\"0, 0, 2.5\" target=\"0, 0, 0\" up=\"0, 1, 0\"/></transform>"
         "<sampler type=\"independent\"><integer name=\"sample_count\" value=\"" + std::to_string(spp) +
         "\"/><integer name=\"seed\" value=\"" + std::to_string(seed) +
         "\"/></sampler><film type=\"hdrfilm\"><integer name=\"width\" value=\"40\"/>"
         "<integer name=\"height\" value=\"30\"/><string name=\"pixel_format\" value=\"rgba\"/>"
         "<rfilter type=\"box\"/></film></sensor>"
         "<shape type=\"rectangle\"><transform name=\"to_world\"><rotate x=\"1\" angle=\"-90\"/><translate y=\"-1\"/></transform>" + wall + "</shape>"
         "<shape type=\"rectangle\"><transform name=\"to_world\"><rotate x=\"1\" angle=\"90\"/><translate y=\"1\"/></transform>" + wall + "</shape>"
         "<shape type=\"rectangle\"><transform name=\"to_world\"><translate z=\"-1\"/></transform>" + wall + "</shape>"
         "<shape type=\"rectangle\"><transform name=\"to_world\"><rotate y=\"1\" angle=\"90\"/><translate x=\"-1\"/></transform>"
         "<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0.6, 0.1, 0.1\"/></bsdf></shape>"
         "<shape type=\"cube\"><transform name=\"to_world\"><scale value=\"0.25\"/><rotate y=\"1\" angle=\"20\"/>"
         "<translate x=\"0.4\" y=\"-0.75\" z=\"-0.2\"/></transform>" + wall + "</shape>"
         "<shape type=\"rectangle\"><transform name=\"to_world\"><scale value=\"0.3\"/><rotate y=\"1\" angle=\"-40\"/>"
         "<translate x=\"-0.4\" y=\"-0.3\" z=\"-0.5\"/></transform>"
         + board + "</shape>"
         "<shape type=\"apriltag\"><integer name=\"id\" value=\"3\"/><float name=\"size\" value=\"0.5\"/>"
         "<transform name=\"to_world\"><lookat origin=\"0.2, 0.2, -0.999\" target=\"0.2, 0.2, -2\" up=\"0, -1, 0\"/></transform></shape>"
         "<shape type=\"rectangle\"><transform name=\"to_world\"><scale value=\"0.3\"/><rotate x=\"1\" angle=\"90\"/>"
         "<translate y=\"0.99\"/></transform><bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0.8\"/></bsdf>"
         "<emitter type=\"area\"><rgb name=\"radiance\" value=\"9, 8, 7\"/></emitter></shape>"
         "<emitter type=\"point\"><point name=\"position\" x=\"0.6\" y=\"0.5\" z=\"0.5\"/>"
         "<rgb name=\"intensity\" value=\"0.4, 0.5, 0.6\"/></emitter>"
         "</scene>";
}

std::unique_ptr<Scene> make_scene(const std::string& xml) {
  const scenes::NodePtr root = scenes::load_scene_string(xml, std::filesystem::temp_directory_path());
  return build_scene(*root, SceneOptions{});
}

RenderOptions options(int threads, int tile_size) {
  RenderOptions o;
  o.threads = threads;
  o.tile_size = tile_size;
  o.progress = false;
  o.quiet = true;
  return o;
}

ImageBuffer render_path(const Scene& scene, bool batched, int threads = 2, int tile = 32, PathParams p = {}) {
  p.batched = batched;
  return render_with(scene, *make_path(p), options(threads, tile)).image;
}

bool identical(const ImageBuffer& a, const ImageBuffer& b) {
  return a.data.size() == b.data.size() &&
         std::memcmp(a.data.data(), b.data.data(), a.data.size() * sizeof(double)) == 0;
}

struct Difference {
  double mean_a = 0, mean_b = 0;  // image means
  double close = 0;               // fraction of values within rel of each other
  double same = 0;                // fraction of values bit for bit equal
};
Difference compare(const ImageBuffer& a, const ImageBuffer& b, double rel) {
  Difference d;
  std::size_t n_close = 0, n_same = 0;
  for (std::size_t i = 0; i < a.data.size(); ++i) {
    n_same += std::memcmp(&a.data[i], &b.data[i], sizeof(double)) == 0;
    d.mean_a += a.data[i], d.mean_b += b.data[i];
    n_close += std::abs(a.data[i] - b.data[i]) <= rel * std::max(std::abs(a.data[i]), 1e-3);
  }
  d.mean_a /= a.data.size(), d.mean_b /= b.data.size();
  d.close = double(n_close) / a.data.size();
  d.same = double(n_same) / a.data.size();
  return d;
}

TEST(PathBatched, ServesDiffuseScenesAndLeavesMirrorsToTheScalarLoop) {
  EXPECT_TRUE(path_is_batched(*make_scene(room_xml(4, 1))));
  EXPECT_FALSE(path_is_batched(*make_scene(room_xml(4, 1, "<bsdf type=\"conductor\"/>"))));
}

// The camera inside a closed cube of constant diffuse faces (the kernels'
// surfaces, normals inward) with a point light: every ray hits a face.
std::string closed_box_xml(int spp) {
  return "<scene version=\"3.0.0\">"
         "<sensor type=\"perspective\"><float name=\"fov\" value=\"70\"/>"
         "<transform name=\"to_world\"><lookat origin=\"0.1, 0.2, 0.3\" target=\"0.5, 0, -1\" up=\"0, 1, 0\"/></transform>"
         "<sampler type=\"independent\"><integer name=\"sample_count\" value=\"" + std::to_string(spp) +
         "\"/></sampler><film type=\"hdrfilm\"><integer name=\"width\" value=\"10\"/>"
         "<integer name=\"height\" value=\"7\"/><rfilter type=\"box\"/></film></sensor>"
         "<shape type=\"cube\"><boolean name=\"flip_normals\" value=\"true\"/>"
         "<transform name=\"to_world\"><scale value=\"2\"/></transform>"
         "<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0.5\"/></bsdf></shape>"
         "<emitter type=\"point\"><point name=\"position\" x=\"0\" y=\"0.5\" z=\"0\"/>"
         "<rgb name=\"intensity\" value=\"1\"/></emitter>"
         "</scene>";
}

// The SIMD kernels shade every hit on a constant diffuse mesh: with
// max_depth 1 (emission only, no bounce) one lane per camera sample, with
// longer paths more; the scalar loop never calls them.
TEST(PathBatched, KernelsShadeTheDiffuseMeshHits) {
  auto box = make_scene(closed_box_xml(4));
  ASSERT_TRUE(path_is_batched(*box));
  std::uint64_t before = batched_kernel_lanes();
  render_path(*box, true, 2, 4, PathParams{1, 5, false});
  EXPECT_EQ(batched_kernel_lanes() - before, 10u * 7u * 4u);
  before = batched_kernel_lanes();
  render_path(*box, true, 2, 4, PathParams{3, 5, false});  // camera hit, one bounce hit, one more
  EXPECT_EQ(batched_kernel_lanes() - before, 3u * 10u * 7u * 4u);  // nothing escapes; no roulette before depth 5
  before = batched_kernel_lanes();
  render_path(*box, false, 2, 4);
  EXPECT_EQ(batched_kernel_lanes(), before);
  // The room: the walls go to the kernels, the tag and the board to the
  // scalar vertex, and some camera rays miss.
  auto room = make_scene(room_xml(4, 1));
  before = batched_kernel_lanes();
  render_path(*room, true, 2, 8, PathParams{1, 5, false});
  const std::uint64_t room_lanes = batched_kernel_lanes() - before;
  EXPECT_GT(room_lanes, 40u * 30u * 4u / 2);
  EXPECT_LT(room_lanes, 40u * 30u * 4u);
}

TEST(PathBatched, BitIdenticalAcrossThreadsAndTiles) {
  for (int spp : {16, 12}) {  // a power of two (SIMD draws) and not (Kensler's permutation)
    auto scene = make_scene(room_xml(spp, 3));
    const ImageBuffer ref = render_path(*scene, true, 1, 32);
    for (int threads : {1, 2})
      for (int tile : {32, 7, 1}) {
        EXPECT_TRUE(identical(render_path(*scene, true, threads, tile), ref))
            << spp << " spp, " << threads << " threads, tile " << tile;
      }
    auto other = make_scene(room_xml(spp, 4));  // the comparison can fail
    EXPECT_FALSE(identical(render_path(*other, true), ref));
  }
}

// Packets hold the lanes of whole groups of pixels, traced whole even where
// a tile or the crop window cuts a group: a crop at odd offsets, in odd
// tiles, equals that window of the full render bit for bit.
TEST(PathBatched, CropWindowEqualsItsWindowOfTheFullRender) {
  const std::string xml = room_xml(16, 3);
  const std::string crop = R"(<integer name="crop_offset_x" value="5"/><integer name="crop_offset_y" value="3"/>)"
                           R"(<integer name="crop_width" value="13"/><integer name="crop_height" value="11"/>)";
  std::string cropped = xml;
  const std::string filter = "<rfilter type=\"box\"/></film>";
  ASSERT_NE(cropped.find(filter), std::string::npos);
  cropped.replace(cropped.find(filter), filter.size(), crop + filter);
  const ImageBuffer full = render_path(*make_scene(xml), true, 2, 32);
  for (int tile : {32, 7, 3}) {
    const ImageBuffer part = render_path(*make_scene(cropped), true, 2, tile);
    ASSERT_EQ(part.width, 13);
    ASSERT_EQ(part.height, 11);
    int differ = 0;
    for (int c = 0; c < static_cast<int>(part.channels.size()); ++c)
      for (int y = 0; y < 11; ++y)
        for (int x = 0; x < 13; ++x) differ += part.at(c, x, y) != full.at(c, x + 5, y + 3);
    EXPECT_EQ(differ, 0) << "tile " << tile;
  }
}

TEST(PathBatched, MatchesTheScalarPathTracer) {
  for (int spp : {16, 12}) {
    auto scene = make_scene(room_xml(spp, 5));
    const ImageBuffer batched = render_path(*scene, true), scalar = render_path(*scene, false);
    EXPECT_FALSE(identical(batched, scalar));  // float, not double: not the same bits
    const Difference d = compare(batched, scalar, 1e-4);
    std::printf("[path batched] %d spp: image mean %.6f (scalar %.6f), %.1f %% of values within 1e-4\n", spp,
                d.mean_a, d.mean_b, 100 * d.close);
    // Same random numbers: paths only part where float rounding flips a
    // decision (a roulette draw, a shadow ray grazing an edge).
    EXPECT_GT(d.close, 0.95) << spp << " spp";
    EXPECT_NEAR(d.mean_a / d.mean_b, 1.0, 5e-4) << spp << " spp";
  }
}

// max_depth and hide_emitters as the scalar loop has them (max_depth 2:
// direct light only; 3: one indirect bounce, with the roulette from depth 1).
TEST(PathBatched, MatchesTheScalarPathTracerWithMaxDepthAndHiddenEmitters) {
  auto scene = make_scene(room_xml(16, 8));
  for (const PathParams& p : {PathParams{2, 5, false}, PathParams{3, 1, true}, PathParams{1, 5, false}}) {
    const ImageBuffer batched = render_path(*scene, true, 2, 32, p), scalar = render_path(*scene, false, 2, 32, p);
    const Difference d = compare(batched, scalar, 1e-4);
    EXPECT_GT(d.close, 0.95) << "max_depth " << p.max_depth;
    EXPECT_NEAR(d.mean_a / d.mean_b, 1.0, 5e-4) << "max_depth " << p.max_depth;
  }
  // hide_emitters blackens the panel seen directly: fewer bright pixels.
  const Difference shown = compare(render_path(*scene, true, 2, 32, PathParams{3, 1, false}),
                                   render_path(*scene, true, 2, 32, PathParams{3, 1, true}), 1e-4);
  EXPECT_GT(shown.mean_a, shown.mean_b);
}

TEST(PathBatched, HighwayTargetsAgree) {
  auto scene = make_scene(room_xml(16, 6));
  const std::vector<std::int64_t> targets = hwy::SupportedAndGeneratedTargets();
  ASSERT_GE(targets.size(), 2u);  // x86-64: at least SSE4 (or SSSE3) and the scalar fallback
  hwy::SetSupportedTargetsForTest(targets.back());  // the narrowest vectors
  const ImageBuffer base = render_path(*scene, true);
  for (const std::int64_t target : targets) {
    hwy::SetSupportedTargetsForTest(target);
    const ImageBuffer img = render_path(*scene, true);
    const Difference d = compare(img, base, 1e-4);
    std::printf("[path batched] %-8s against %-8s: image mean %.6f vs %.6f, %.1f %% of values within 1e-4, "
                "%.1f %% bit-identical\n",
                hwy::TargetName(target), hwy::TargetName(targets.back()), d.mean_a, d.mean_b, 100 * d.close,
                100 * d.same);
    EXPECT_GT(d.close, 0.95) << hwy::TargetName(target);
    EXPECT_NEAR(d.mean_a / d.mean_b, 1.0, 5e-4) << hwy::TargetName(target);
  }
  hwy::SetSupportedTargetsForTest(0);
}

}  // namespace
}  // namespace lfsim::render
