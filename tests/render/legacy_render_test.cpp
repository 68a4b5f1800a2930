// Scenes in Mitsuba 0.5/0.6 spelling (tests/data/legacy) render bit-identical
// to the Mitsuba 3 files they were written from (scenes/data), and a texture
// declared at the top level and referenced from a BSDF renders as the same
// texture written inside the BSDF. Small images at 4 spp: the comparison is
// exact, so noise does not matter, only that every pixel is covered.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>

#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"
#include "lfsim/scenes/loader.h"

namespace lfsim::render {
namespace {

namespace fs = std::filesystem;

ImageBuffer render_root(const scenes::SceneNode& root) {
  const std::unique_ptr<Scene> scene = build_scene(root, SceneOptions{});
  RenderOptions options;
  options.threads = 2;
  options.progress = false;
  options.quiet = true;
  return render(*scene, options).image;
}

ImageBuffer render_file(const fs::path& file, const scenes::LoadOptions& defines) {
  return render_root(*scenes::load_scene_file(file, defines));
}

ImageBuffer render_string(const std::string& xml) {
  return render_root(*scenes::load_scene_string(xml, fs::temp_directory_path()));
}

// Bit-identical, and not trivially so: the image has light in it.
void expect_identical(const ImageBuffer& a, const ImageBuffer& b, const std::string& what) {
  ASSERT_EQ(a.width, b.width) << what;
  ASSERT_EQ(a.height, b.height) << what;
  ASSERT_EQ(a.channels, b.channels) << what;
  ASSERT_EQ(a.data.size(), b.data.size()) << what;
  size_t differ = 0;
  double total = 0;
  for (size_t i = 0; i < a.data.size(); ++i) {
    differ += std::memcmp(&a.data[i], &b.data[i], sizeof(double)) != 0;
    total += a.data[i];
  }
  EXPECT_EQ(differ, 0u) << what << ": " << differ << " of " << a.data.size() << " values differ";
  EXPECT_GT(total, 0) << what << " rendered black";
  std::printf("[legacy] %s: %dx%d, %zu values bit-identical\n", what.c_str(), a.width, a.height, a.data.size());
}

const fs::path kLegacy = fs::path(LFSIM_TEST_DATA) / "legacy";

TEST(LegacyRender, CornellBoxIn05SpellingRendersBitIdentical) {
  scenes::LoadOptions small;
  small.defines = {{"spp", "4"}, {"res", "48"}};
  expect_identical(render_file(kLegacy / "cornellbox-0.5.xml", small),
                   render_file(scenes::builtin_scene_path("cornellbox"), small), "cornellbox 0.5 vs 3.0");
}

TEST(LegacyRender, MatpreviewIn06SpellingRendersBitIdentical) {
  scenes::LoadOptions small;
  small.defines = {{"spp", "4"}, {"width", "64"}, {"height", "48"}};
  expect_identical(render_file(kLegacy / "matpreview-0.6.xml", small),
                   render_file(scenes::builtin_scene_path("matpreview"), small), "matpreview 0.6 vs 3.0");
}

std::string checker_scene(const std::string& declarations, const std::string& reflectance) {
  return R"(<scene version="3.0.0">
    <sensor type="perspective"><float name="fov" value="60"/>
      <transform name="to_world"><lookat origin="0, 0, 2" target="0, 0, 0" up="0, 1, 0"/></transform>
      <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
      <film type="hdrfilm"><integer name="width" value="40"/><integer name="height" value="40"/></film>
    </sensor>
    <emitter type="constant"><rgb name="radiance" value="1"/></emitter>)" +
         declarations + R"(<shape type="rectangle"><bsdf type="diffuse">)" + reflectance +
         R"(</bsdf></shape></scene>)";
}

TEST(TextureReferences, TopLevelCheckerboardRendersAsTheInlineOne) {
  const std::string body = R"(<rgb name="color0" value="0.9, 0.1, 0.1"/><rgb name="color1" value="0.1, 0.1, 0.9"/>
                              <transform name="to_uv"><scale value="3"/></transform>)";
  const ImageBuffer inline_texture =
      render_string(checker_scene("", "<texture type=\"checkerboard\" name=\"reflectance\">" + body + "</texture>"));
  const ImageBuffer referenced = render_string(checker_scene(
      "<texture type=\"checkerboard\" id=\"checks\">" + body + "</texture>", "<ref name=\"reflectance\" id=\"checks\"/>"));
  expect_identical(referenced, inline_texture, "top-level checkerboard by <ref> vs inline");
  // The comparison can fail: another colour changes the image.
  const ImageBuffer other = render_string(checker_scene(
      "", "<texture type=\"checkerboard\" name=\"reflectance\"><rgb name=\"color0\" value=\"0.5\"/></texture>"));
  EXPECT_NE(std::memcmp(other.data.data(), inline_texture.data.data(), other.data.size() * sizeof(double)), 0);
}

}  // namespace
}  // namespace lfsim::render
