// Mitsuba 3 scenes as Mitsuba 3 writes them (tests/scenes/mitsuba3/), through
// the lfsim binary as a user runs them: a documentation-style scene whose
// $spp, $resx, $resy have no <default> renders with -D only; a scene whose
// <ref>s precede their objects renders byte-identically to the same scene in
// definition order; and the errors (undefined parameter, unused define,
// unknown id, reference cycle) are exit code 2 naming file, line and what was
// expected. The loaded trees themselves: tests/scenes/mitsuba_compat_test.cpp.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>

#include <gtest/gtest.h>

#include "run_lfsim.h"
#include "scratch_dir.h"

namespace lfsim {
namespace {

namespace fs = std::filesystem;
using test::LfsimRun;
using test::read_text;
using test::run_lfsim;
using TempDir = test::ScratchDir;

const fs::path kScenes = fs::path(LFSIM_TEST_DATA).parent_path() / "scenes" / "mitsuba3";

bool contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

// The 1-based line of the first line of `file` holding `needle`, found
// independently of the loader.
int line_of(const fs::path& file, const std::string& needle) {
  std::ifstream in(file);
  std::string line;
  for (int n = 1; std::getline(in, line); ++n)
    if (contains(line, needle)) return n;
  ADD_FAILURE() << needle << " not in " << file;
  return -1;
}

// Width and height from a PNG's IHDR chunk (bytes 16-23, big-endian), read
// without the project's image code.
std::pair<uint32_t, uint32_t> png_size(const fs::path& file) {
  const std::string bytes = read_text(file);
  if (bytes.size() < 24 || bytes.compare(1, 3, "PNG") != 0 || bytes.compare(12, 4, "IHDR") != 0) {
    ADD_FAILURE() << file << " is not a PNG";
    return {0, 0};
  }
  const auto be32 = [&](size_t at) {
    uint32_t v = 0;
    for (size_t k = 0; k < 4; ++k) v = (v << 8) | static_cast<unsigned char>(bytes[at + k]);
    return v;
  };
  return {be32(16), be32(20)};
}

TEST(MitsubaDefinesCli, DocSceneWithoutDefaultsRendersWithDefinesThroughTheBinary) {
  TempDir dir;
  const fs::path out = dir.path() / "doc.png";
  const LfsimRun r = run_lfsim({"render", (kScenes / "doc_parameters.xml").string(), "-D", "spp=4", "-D", "resx=24",
                                "-D", "resy=16", "-t", "2", "-q", "-o", out.string()},
                               dir.path() / "logs");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // resx and resy reached the film: the image is 24 x 16.
  EXPECT_EQ(png_size(out), std::make_pair(uint32_t{24}, uint32_t{16}));
}


TEST(MitsubaDefinesCli, UndefinedParameterIsExitTwoNamingFileLineAndName) {
  TempDir dir;
  const fs::path scene = kScenes / "doc_parameters.xml";
  const fs::path out = dir.path() / "doc.png";
  // Only resx and resy: $spp, the first parameter in the file, has nothing.
  const LfsimRun r = run_lfsim({"render", scene.string(), "-D", "resx=24", "-D", "resy=16", "-q", "-o", out.string()},
                               dir.path() / "logs");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  const std::string at = scene.string() + ":" + std::to_string(line_of(scene, "value=\"$spp\"")) + ":";
  EXPECT_TRUE(contains(r.err, at)) << r.err;
  EXPECT_TRUE(contains(r.err, "attribute 'value' uses undefined $spp")) << r.err;
  EXPECT_TRUE(contains(r.err, "expected a <default name=\"spp\" value=\"...\"/> before this line or a define -D spp=VALUE"))
      << r.err;
  EXPECT_TRUE(contains(r.err, "defined: -D resx, -D resy")) << r.err;
  EXPECT_FALSE(fs::exists(out));
}


TEST(MitsubaDefinesCli, DefineThatTheSceneNeverUsesIsExitTwo) {
  TempDir dir;
  const fs::path out = dir.path() / "doc.png";
  const LfsimRun r = run_lfsim({"render", (kScenes / "doc_parameters.xml").string(), "-D", "spp=4", "-D", "resx=24",
                                "-D", "resy=16", "-D", "sppp=8", "-q", "-o", out.string()},
                               dir.path() / "logs");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "-D sppp=8: the scene never uses $sppp; expected a name the scene uses as $name "
                              "(it uses: $spp, $resx, $resy; it declares defaults: none)"))
      << r.err;
  EXPECT_FALSE(fs::exists(out));
}


TEST(MitsubaRefsCli, ForwardReferencesRenderByteIdenticallyToTheOrderedScene) {
  TempDir dir;
  std::string images[2];
  int k = 0;
  for (const char* name : {"forward_refs.xml", "forward_refs_ordered.xml"}) {
    const fs::path out = dir.path() / (std::to_string(k) + ".exr");
    const LfsimRun r = run_lfsim({"render", (kScenes / name).string(), "--seed", "3", "-t", "2", "-q", "-o",
                                  out.string()},
                                 dir.path() / ("logs" + std::to_string(k)));
    ASSERT_EQ(r.exit_code, 0) << name << ": " << r.err;
    images[k++] = read_text(out);
  }
  EXPECT_GT(images[0].size(), 32u * 24u);
  EXPECT_TRUE(images[0] == images[1]) << "the two renders differ";
}


TEST(MitsubaRefsCli, IdDefinedNowhereIsExitTwoListingTheIds) {
  TempDir dir;
  const fs::path scene = dir.write("scene.xml", R"(<scene version="3.0.0">
	<shape type="sphere">
		<ref id="gray"/>
	</shape>
	<bsdf type="diffuse" id="white"/>
	<bsdf type="diffuse" id="black"/>
</scene>)");
  const LfsimRun r = run_lfsim({"render", scene.string(), "-q", "-o", (dir.path() / "x.png").string()},
                               dir.path() / "logs");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(contains(r.err, scene.string() + ":3:")) << r.err;
  EXPECT_TRUE(contains(r.err, "unknown id 'gray' in <ref>; expected one of the ids defined in the scene: white, black"))
      << r.err;
}


TEST(MitsubaRefsCli, ReferenceCycleIsExitTwoNamingTheCycle) {
  TempDir dir;
  const fs::path scene = dir.write("scene.xml", R"(<scene version="3.0.0">
	<shape type="sphere">
		<ref id="a"/>
	</shape>
	<bsdf type="twosided" id="a">
		<ref id="b"/>
	</bsdf>
	<bsdf type="twosided" id="b">
		<ref id="a"/>
	</bsdf>
</scene>)");
  const LfsimRun r = run_lfsim({"render", scene.string(), "-q", "-o", (dir.path() / "x.png").string()},
                               dir.path() / "logs");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  const std::string f = scene.string();
  EXPECT_TRUE(contains(r.err, f + ":9:")) << r.err;  // the ref that closes the cycle
  EXPECT_TRUE(contains(r.err, "reference cycle: 'a' (" + f + ":5:2) -> 'b' (" + f + ":8:2) -> 'a' (" + f + ":5:2)"))
      << r.err;
}


}  // namespace
}  // namespace lfsim
