// The slab file: written and read back field for field; refused when damaged.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

#include "lfsim/core/error.h"
#include "lfsim/formats/slab.h"
#include "scratch_dir.h"

namespace lfsim::formats {
namespace {

SlabHeader two_views() {
  SlabHeader h;
  h.planes.origin = Vec3(0.1, 0.2, 0.3);
  h.planes.focal_depth = 2.5;
  h.planes.focal_depth_source = "option";
  h.planes.depth_range = std::array<double, 2>{1.0, 4.0};
  for (int i = 0; i < 2; ++i) {
    SlabView v;
    v.name = "view_" + std::to_string(i);
    v.camera = CameraModel::pinhole(7 + i, 5, 10, 11);
    v.camera.dist = {0.01 * i, 0, 0, 0, 0};
    v.T_world_cam.translation() = Vec3(0.05 * i, 0, 0);
    v.st = Vec2(0.05 * i, 0);
    h.views.push_back(v);
  }
  h.provenance.input = "somewhere";
  h.provenance.input_type = "lfsim-dataset";
  h.provenance.poses = "truth";
  h.provenance.notes = {"a note"};
  return h;
}

TEST(SlabFormat, RoundTripsHeaderAndPixels) {
  test::ScratchDir dir("slab_format");
  const auto path = dir.path() / "a.slab";
  const SlabHeader h = two_views();
  write_slab(path, h, {true, false}, [&](std::size_t i, std::uint8_t* rgba, float* depth) {
    const int n = h.views[i].camera.width * h.views[i].camera.height;
    for (int k = 0; k < n * 4; ++k) rgba[k] = static_cast<std::uint8_t>(k * 7 + i);
    if (depth)
      for (int k = 0; k < n; ++k) depth[k] = 0.5f * k;
  });
  const auto s = MappedSlab::open(path);
  ASSERT_EQ(s->header().views.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const SlabView& v = s->header().views[i];
    EXPECT_EQ(v.name, h.views[i].name);
    EXPECT_EQ(v.camera.width, h.views[i].camera.width);
    EXPECT_EQ(v.camera.dist, h.views[i].camera.dist);
    EXPECT_EQ(v.pixels.offset % kSlabAlignment, 0u);
    const int n = v.camera.width * v.camera.height;
    for (int k = 0; k < n * 4; ++k) ASSERT_EQ(s->pixels(i)[k], static_cast<std::uint8_t>(k * 7 + i));
  }
  ASSERT_NE(s->depth(0), nullptr);
  EXPECT_EQ(s->depth(1), nullptr);
  EXPECT_EQ(s->depth(0)[6], 3.0f);
  EXPECT_EQ(s->header().planes.focal_depth, 2.5);
  EXPECT_EQ(s->header().planes.origin, h.planes.origin);
  EXPECT_EQ((*s->header().planes.depth_range)[1], 4.0);
  EXPECT_EQ(s->header().provenance.notes, h.provenance.notes);
}

TEST(SlabFormat, RefusesTruncatedAndForeignFiles) {
  test::ScratchDir dir("slab_format_bad");
  const auto path = dir.path() / "a.slab";
  const SlabHeader h = two_views();
  write_slab(path, h, {false, false}, [](std::size_t, std::uint8_t* rgba, float*) {});
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  auto expect_refused = [&](const std::string& content, const std::string& what) {
    const auto p = dir.path() / "bad.slab";
    std::ofstream(p, std::ios::binary).write(content.data(), content.size());
    try {
      MappedSlab::open(p);
      ADD_FAILURE() << "accepted: " << what;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("bad.slab"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expect_refused(bytes.substr(0, bytes.size() - 10), "truncated");
  expect_refused(bytes.substr(0, 12), "shorter than");
  expect_refused("PNG\r\n" + bytes.substr(5), "magic");
  std::string big = bytes;
  big[15] = 0x7f;  // header length far past the end
  expect_refused(big, "runs past the end");
  // Text-mode newline conversion damages the magic.
  std::string text = bytes;
  text.erase(6, 1);
  expect_refused(text, "magic");
}

TEST(SlabFormat, InterruptedWriteLeavesNothing) {
  test::ScratchDir dir("slab_format_throw");
  const auto path = dir.path() / "a.slab";
  EXPECT_THROW(write_slab(path, two_views(), {false, false},
                          [](std::size_t i, std::uint8_t*, float*) {
                            if (i == 1) throw InputError("image unreadable");
                          }),
               InputError);
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".partial"));
}

}  // namespace
}  // namespace lfsim::formats
