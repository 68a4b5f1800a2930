// Emission beyond 1e30 per channel (radiance 1e39 rendered as infinity in the
// EXR, with exit 0) is refused at its line for every emitter, and the image
// writer refuses any sample that is not a finite float, leaving no file.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "lfsim/core/error.h"
#include "lfsim/render/image_io.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

namespace lfsim::render {
namespace {

using lfsim::test::run_lfsim;
using lfsim::test::ScratchDir;

// The emitter sits on line 3.
std::string scene(const std::string& emitter) {
  return "<scene version=\"3.0.0\">\n"
         "<sensor type=\"perspective\"><float name=\"fov\" value=\"40\"/><transform name=\"to_world\"><lookat "
         "origin=\"0,0,5\" target=\"0,0,0\" up=\"0,1,0\"/></transform><film type=\"hdrfilm\"><integer name=\"width\" "
         "value=\"4\"/><integer name=\"height\" value=\"4\"/></film></sensor>\n" +
         emitter + "\n<shape type=\"rectangle\"/>\n</scene>\n";
}

std::string emitter(const std::string& kind, const std::string& v) {
  if (kind == "constant") return "<emitter type=\"constant\"><rgb name=\"radiance\" value=\"" + v + "\"/></emitter>";
  if (kind == "point")
    return "<emitter type=\"point\"><point name=\"position\" x=\"0\" y=\"0\" z=\"1\"/><rgb name=\"intensity\" value=\"" +
           v + "\"/></emitter>";
  if (kind == "spot")
    return "<emitter type=\"spot\"><transform name=\"to_world\"><lookat origin=\"0,0,1\" target=\"0,0,0\" up=\"0,1,0\"/></transform>"
           "<rgb name=\"intensity\" value=\"" + v + "\"/></emitter>";
  if (kind == "directional")
    return "<emitter type=\"directional\"><vector name=\"direction\" x=\"0\" y=\"0\" z=\"-1\"/><rgb "
           "name=\"irradiance\" value=\"" + v + "\"/></emitter>";
  // area
  return "<shape type=\"sphere\"><point name=\"center\" x=\"0\" y=\"0\" z=\"1\"/><float name=\"radius\" "
         "value=\"0.2\"/><emitter type=\"area\"><rgb name=\"radiance\" value=\"" + v + "\"/></emitter></shape>";
}

TEST(EmissionRange, EveryEmitterRefusesEmissionBeyondTheLimitAtItsLine) {
  ScratchDir dir("emission_range");
  int n = 0;
  for (const std::string kind : {"constant", "point", "spot", "directional", "area"}) {
    for (const std::string v : {"1e31", "1e38", "1e39", "1e300", "0.5, 2e30, 0.5"}) {
      const auto file = dir.write("s" + std::to_string(n) + ".xml", scene(emitter(kind, v)));
      const auto out = dir.path() / ("s" + std::to_string(n) + ".exr");
      const auto r = run_lfsim({"render", file.string(), "-o", out.string(), "-q"}, dir.path() / ("log" + std::to_string(n)));
      ++n;
      EXPECT_EQ(r.exit_code, 2) << kind << " " << v << ": " << r.err;
      EXPECT_NE(r.err.find(file.filename().string() + ":3:"), std::string::npos) << r.err;
      EXPECT_NE(r.err.find("at most 1e30"), std::string::npos) << r.err;
      EXPECT_FALSE(std::filesystem::exists(out));
    }
    // At the limit the render succeeds and every stored value is finite.
    const auto file = dir.write("ok" + std::to_string(n) + ".xml", scene(emitter(kind, "1e30")));
    const auto out = dir.path() / ("ok" + std::to_string(n) + ".exr");
    const auto r = run_lfsim({"render", file.string(), "-o", out.string(), "-q"}, dir.path() / ("logok" + std::to_string(n)));
    ++n;
    ASSERT_EQ(r.exit_code, 0) << kind << ": " << r.err;
    const ImageBuffer img = read_image(out);
    for (double v : img.data) EXPECT_TRUE(std::isfinite(v)) << kind;
  }
}

TEST(EmissionRange, ImageWriterRefusesSamplesThatAreNotFiniteFloats) {
  ScratchDir dir("emission_range_writer");
  const double bad_values[] = {std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                               std::nan(""), 1e39, -1e39};
  for (const std::string ext : {".exr", ".png"}) {
    for (double bad : bad_values) {
      ImageBuffer img;
      img.resize(3, 2, {"R", "G", "B"});
      for (double& v : img.data) v = 0.25;
      img.at(1, 2, 1) = bad;
      const auto path = dir.path() / ("bad" + ext);
      try {
        write_image(path, img);
        ADD_FAILURE() << bad << " written to " << ext;
      } catch (const InputError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("pixel (2, 1) channel G"), std::string::npos) << what;
        EXPECT_NE(what.find("nothing written"), std::string::npos) << what;
      }
      EXPECT_FALSE(std::filesystem::exists(path));
    }
    // The largest float is written as it is.
    ImageBuffer img;
    img.resize(3, 2, {"R", "G", "B"});
    for (double& v : img.data) v = 0.25;
    img.at(0, 0, 0) = std::numeric_limits<float>::max();
    EXPECT_NO_THROW(write_image(dir.path() / ("max" + ext), img));
  }
}

}  // namespace
}  // namespace lfsim::render
