// Edge cases of mirrors and outputs: what the aov layers say where a
// specular chain ends nowhere, a mirror with a painted back, and the
// command line's handling of -D and of output paths.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>

#include "lfsim/core/error.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

using namespace lfsim;
using namespace lfsim::render;
namespace fs = std::filesystem;

namespace {

std::unique_ptr<Scene> scene_from(const std::string& body) {
  const std::string xml = R"(<scene version="3.0.0">
  <sensor type="opencv"><float name="fx" value="40"/><float name="fy" value="40"/>
    <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/></film>
    <sampler type="independent"><integer name="sample_count" value="4"/></sampler></sensor>
  <emitter type="point"><point name="position" x="0" y="0" z="-0.5"/><rgb name="intensity" value="1"/></emitter>
)" + body + "</scene>";
  return build_scene(*scenes::load_scene_string(xml, fs::temp_directory_path()), SceneOptions{});
}

// A floor far behind the camera (shape 0) and a mirror straight ahead whose
// reflections go back past the camera and escape: the unfolded layer must read
// as a miss (-1), not as shape 0.
TEST(SpecularEdgeCases, EscapingMirrorReflectionsReadAsMissesInTheUnfoldedLayer) {
  auto scene = scene_from(R"(
  <shape type="rectangle"><transform name="to_world"><scale value="0.1"/><translate z="-5"/></transform></shape>
  <shape type="rectangle" id="mirror"><transform name="to_world"><scale value="10"/><rotate y="1" angle="180"/>
    <translate z="2"/></transform><bsdf type="conductor"/></shape>)");
  RenderOptions o;
  o.progress = false;
  o.quiet = true;
  const RenderResult r = render_with(*scene, *make_aov(), o);
  const int shape = r.image.channel("shape_id"), mirror = r.image.channel("mirror_id");
  const int through = r.image.channel("through.shape_id");
  int mirror_pixels = 0;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      ASSERT_EQ(r.image.at(shape, x, y), 1) << x << "," << y;
      ASSERT_EQ(r.image.at(mirror, x, y), 1) << x << "," << y;
      // Reflected rays travel toward -z, past the camera, and miss the small
      // floor except near the image centre, where they hit it.
      const double t = r.image.at(through, x, y);
      EXPECT_TRUE(t == -1 || t == 0) << t;
      mirror_pixels += t == -1;
    }
  EXPECT_GT(mirror_pixels, 900) << "most reflections escape";
}

// twosided(conductor, diffuse): a mirror with a painted back. It has a delta
// lobe on one side only, so direct treats it as a mixed surface (direct light
// on the painted side, reflected emitters on the mirror side) and auto weighs
// direct against path in its pilot instead of sending the scene to path.
TEST(SpecularEdgeCases, MirrorWithPaintedBackCountsAsSpecular) {
  auto scene = scene_from(R"(
  <shape type="rectangle"><transform name="to_world"><rotate y="1" angle="180"/><translate z="1"/></transform>
    <bsdf type="twosided"><bsdf type="conductor"/><bsdf type="diffuse"/></bsdf></shape>)");
  EXPECT_TRUE(scene->has_delta_bsdf());
  EXPECT_NO_THROW(make_direct(DirectParams{})->check_scene(*scene));
  const IntegratorChoice choice = choose_integrator(*scene);
  EXPECT_NE(choice.reason.find("pilot"), std::string::npos) << choice.reason;
  EXPECT_NE(choice.reason.find("specular chains"), std::string::npos) << choice.reason;
}

using test::run_lfsim;
using test::ScratchDir;

TEST(SpecularEdgeCases, DefineBeforeTheSceneArgumentParses) {
  const ScratchDir dir("define_first");
  const fs::path out = dir.path() / "define_first.png";
  const auto r =
      run_lfsim({"render", "-q", "-D", "res=16", "-D", "spp=1", "cornellbox", "-o", out.string()}, dir.path());
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(out));
}

// --seed gives independent renders: another seed another image, the file's
// seed (0 for cornellbox) the same image as no --seed, and a negative seed
// is refused.
TEST(SpecularEdgeCases, SeedOptionSelectsIndependentRenders) {
  const ScratchDir dir("seed_option");
  const auto render = [&](const std::vector<std::string>& extra, const std::string& name) {
    const fs::path out = dir.path() / name;
    std::vector<std::string> args = {"render", "-q", "-D", "res=16", "-D", "spp=2", "cornellbox"};
    args.insert(args.end(), extra.begin(), extra.end());
    args.insert(args.end(), {"-o", out.string()});
    const auto r = run_lfsim(args, dir.path());
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return test::read_text(out);
  };
  const std::string plain = render({}, "plain.exr"), zero = render({"--seed", "0"}, "zero.exr"),
                    one = render({"--seed", "1"}, "one.exr"), one_again = render({"--seed", "1"}, "one_again.exr");
  ASSERT_FALSE(plain.empty());
  EXPECT_EQ(plain, zero);
  EXPECT_EQ(one, one_again);
  EXPECT_NE(plain, one);
  const auto r = run_lfsim({"render", "-q", "-D", "res=16", "cornellbox", "--seed", "-1", "-o",
                            (dir.path() / "bad.exr").string()},
                           dir.path());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "bad.exr"));
}

TEST(SpecularEdgeCases, OutputThatIsAFolderIsRejectedAndLeavesNothingBehind) {
  const ScratchDir dir("out_is_folder");
  const fs::path logs = dir.path() / "logs", outputs = dir.path() / "outputs";
  fs::create_directories(outputs / "image.png" / "inside");
  const auto r = run_lfsim({"render", "-q", "--spp", "1", "-D", "res=16", "cornellbox", "-o",
                            (outputs / "image.png").string()},
                           logs);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  int entries = 0;
  for (const auto& e : fs::directory_iterator(outputs)) entries += e.path().filename() != "image.png";
  EXPECT_EQ(entries, 0) << "a temporary file was left in " << outputs;
}

}  // namespace
