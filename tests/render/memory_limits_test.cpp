// Memory bounds of the renderer's inputs (docs/scene-format.md, Limits): an
// image whose header claims more pixels than lfsim holds, a film too large
// for memory, a mesh file above the size limit, and geometry beyond the float
// range Embree works in, each refused at its line before the memory is taken
// (or the geometry silently dropped).
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "hostile_input.h"
#include "lfsim/core/error.h"
#include "lfsim/core/limits.h"
#include "lfsim/render/image_io.h"
#include "lfsim/render/scene.h"
#include "lfsim/scenes/loader.h"
#include "scratch_dir.h"

namespace lfsim::render {
namespace {

namespace fs = std::filesystem;

using lfsim::test::peak_rss_mib;

std::string refusal(const std::function<void()>& f, SourceLocation* where = nullptr) {
  try {
    f();
  } catch (const InputError& e) {
    if (where) *where = e.where();
    return e.what();
  }
  ADD_FAILURE() << "no InputError";
  return {};
}

using lfsim::test::crc32;
using lfsim::test::put_be32;

// A valid 2x2 RGB PNG whose IHDR then claims width x height (CRC fixed), so
// that a reader trusting the header would allocate for the claimed size.
fs::path lying_png(const test::ScratchDir& dir, const std::string& name, std::uint32_t width, std::uint32_t height) {
  const fs::path p = dir.path() / name;
  write_png(p, 2, 2, 3, 8, std::vector<std::uint16_t>(12, 128));
  std::ifstream in(p, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // Signature (8), IHDR length (4), "IHDR" (4), then width and height; CRC over type + 13 data bytes.
  EXPECT_EQ(bytes.substr(12, 4), "IHDR");
  put_be32(bytes, 16, width);
  put_be32(bytes, 20, height);
  put_be32(bytes, 29, crc32(reinterpret_cast<const unsigned char*>(bytes.data()) + 12, 17));
  std::ofstream(p, std::ios::binary | std::ios::trunc) << bytes;
  return p;
}

std::unique_ptr<Scene> build(const std::string& body, const fs::path& dir) {
  const std::string xml = "<scene version=\"3.0.0\">\n" + body + "\n<emitter type=\"constant\"/>\n</scene>\n";
  return build_scene(*scenes::load_scene_string(xml, dir), SceneOptions{});
}

std::string film(int w, int h, const std::string& extra = "") {
  return "<sensor type=\"perspective\"><film type=\"hdrfilm\">\n<integer name=\"width\" value=\"" + std::to_string(w) +
         "\"/><integer name=\"height\" value=\"" + std::to_string(h) + "\"/>" + extra + "</film></sensor>";
}

TEST(MemoryLimitsRender, ImageHeaderClaimingTooManyPixelsIsRefusedBeforeDecoding) {
  const test::ScratchDir dir("lying_png");
  const fs::path png = lying_png(dir, "huge.png", 100000, 100000);
  const long rss0 = peak_rss_mib();
  std::string m = refusal([&] { read_image(png); });
  EXPECT_NE(m.find(png.string()), std::string::npos) << m;
  EXPECT_NE(m.find("100000x100000 pixels x 3 channels"), std::string::npos) << m;
  // 1e10 pixels x 3 channels x 12 bytes (float while decoding, then double) = 335.3 GiB.
  EXPECT_NE(m.find("335 GiB"), std::string::npos) << m;
  // As a texture: refused at the filename's line.
  SourceLocation where;
  m = refusal([&] {
    build(film(8, 8) + "\n<shape type=\"sphere\"><bsdf type=\"diffuse\"><texture type=\"bitmap\" name=\"reflectance\">\n"
                       "<string name=\"filename\" value=\"huge.png\"/></texture></bsdf></shape>",
          dir.path());
  }, &where);
  EXPECT_EQ(where.line, 5) << m;  // the <string>; the film takes lines 2 and 3
  EXPECT_NE(m.find("huge.png"), std::string::npos) << m;
  EXPECT_LT(peak_rss_mib() - rss0, 100);
  // The same file with its true header reads as the 2x2 image it is.
  const ImageBuffer ok = read_image(lying_png(dir, "ok.png", 2, 2));
  EXPECT_EQ(ok.width, 2);
  EXPECT_EQ(ok.height, 2);
}

TEST(MemoryLimitsRender, FilmBeyondTheLimitIsRefusedWithTheMemoryItWouldTake) {
  SourceLocation where;
  // 65536^2 pixels x 3 channels x 8 bytes = 96 GiB.
  std::string m = refusal([] { build(film(65536, 65536) + "\n<shape type=\"sphere\"/>", "."); }, &where);
  EXPECT_EQ(where.line, 3) << m;  // the width's <integer>
  EXPECT_NE(m.find("65536x65536 pixels x 3 channels, which would take 96 GiB"), std::string::npos) << m;
  // With alpha, four channels: 128 GiB.
  m = refusal([] {
    build(film(65536, 65536, "<string name=\"pixel_format\" value=\"rgba\"/>") + "\n<shape type=\"sphere\"/>", ".");
  });
  EXPECT_NE(m.find("x 4 channels, which would take 128 GiB"), std::string::npos) << m;
  // The boundary: 2^28 / 3 = 89478485.3 pixels. Building allocates no pixels.
  EXPECT_NO_THROW(build(film(9459, 9459) + "\n<shape type=\"sphere\"/>", "."));
  EXPECT_NE(refusal([] { build(film(9460, 9460) + "\n<shape type=\"sphere\"/>", "."); }).find("9460x9460"),
            std::string::npos);
  // Only the crop window is held in memory: a small window of a large film is fine.
  const auto s = build(film(65536, 65536,
                            "<integer name=\"crop_width\" value=\"16\"/><integer name=\"crop_height\" value=\"16\"/>") +
                           "\n<shape type=\"sphere\"/>",
                       ".");
  EXPECT_EQ(s->sensor().film.window_width(), 16);
}

TEST(MemoryLimitsRender, MeshFileAboveTheLimitIsRefusedUnread) {
  const test::ScratchDir dir("big_mesh");
  const long rss0 = peak_rss_mib();
  for (const std::string type : {"ply", "obj", "serialized"}) {
    const fs::path mesh = dir.write("big." + type, "");
    fs::resize_file(mesh, kMaxMeshFileBytes + 1);  // sparse: nothing on disk
    SourceLocation where;
    const std::string m = refusal([&] {
      build(film(8, 8) + "\n<shape type=\"" + type + "\">\n<string name=\"filename\" value=\"big." + type + "\"/></shape>",
            dir.path());
    }, &where);
    EXPECT_EQ(where.line, 5) << m;
    EXPECT_NE(m.find("big." + type), std::string::npos) << m;
    EXPECT_NE(m.find("(2147483649 bytes); expected at most 2.0 GiB (2147483648 bytes"), std::string::npos) << m;
  }
  EXPECT_LT(peak_rss_mib() - rss0, 32);
}

TEST(MemoryLimitsRender, GeometryBeyondFloatRangeIsRefusedAtItsLine) {
  const test::ScratchDir dir("far_geometry");
  dir.write("far.obj", "v 0 0 0\nv 1 0 0\nv 0 1e39 0\nf 1 2 3\n");
  dir.write("near.obj", "v 0 0 0\nv 1 0 0\nv 0 1e38 0\nf 1 2 3\n");
  for (const std::string shape :
       {"<shape type=\"sphere\"><point name=\"center\" x=\"0\" y=\"0\" z=\"1e39\"/></shape>",
        "<shape type=\"sphere\"><float name=\"radius\" value=\"1e39\"/></shape>",
        "<shape type=\"obj\"><string name=\"filename\" value=\"far.obj\"/></shape>",
        // Each transform within range, their product beyond it.
        "<shape type=\"shapegroup\" id=\"g\"><shape type=\"cube\"><transform name=\"to_world\"><scale value=\"1e20\"/>"
        "</transform></shape></shape>\n<shape type=\"instance\"><ref id=\"g\"/><transform name=\"to_world\">"
        "<scale value=\"1e20\"/></transform></shape>"}) {
    SourceLocation where;
    const std::string m = refusal([&] { build(film(8, 8) + "\n" + shape, dir.path()); }, &where);
    EXPECT_EQ(where.line, shape.find("instance") == std::string::npos ? 4 : 5) << m;
    EXPECT_NE(m.find("beyond the renderer's float range"), std::string::npos) << m;
  }
  // Within range the shapes are kept, with their extent.
  const auto s = build(film(8, 8) + "\n<shape type=\"obj\"><string name=\"filename\" value=\"near.obj\"/></shape>",
                       dir.path());
  EXPECT_EQ(s->bounds_max().y(), 1e38);
}

}  // namespace
}  // namespace lfsim::render
