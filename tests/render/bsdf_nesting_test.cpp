// Deeply nested composite BSDFs shade in time linear in their nesting: 40
// twosided BSDFs around one diffuse (each level asked both its sides for
// their flags, 2^40 calls, and `direct` and `auto` never finished) render a
// 4 x 4 image byte-identical to a single twosided; blends that share nested
// blends by reference, whose every evaluation would reach 2^depth BSDFs, are
// refused at the first blend beyond the limit.
#include <gtest/gtest.h>

#include <string>

#include "run_lfsim.h"
#include "scratch_dir.h"

namespace lfsim::render {
namespace {

using lfsim::test::read_text;
using lfsim::test::run_lfsim;
using lfsim::test::ScratchDir;

const char* kHeader = R"(<scene version="3.0.0">
<sensor type="perspective"><float name="fov" value="40"/>
<transform name="to_world"><lookat origin="0,0,5" target="0,0,0" up="0,1,0"/></transform>
<film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/></film>
<sampler type="independent"><integer name="sample_count" value="4"/></sampler></sensor>
<emitter type="constant"/>
)";

std::string twosided_chain(int depth) {
  std::string xml = std::string(kHeader) + "<shape type=\"sphere\">\n";
  for (int k = 0; k < depth; ++k) xml += "<bsdf type=\"twosided\">\n";
  xml += "<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0.2, 0.5, 0.8\"/></bsdf>\n";
  for (int k = 0; k < depth; ++k) xml += "</bsdf>\n";
  return xml + "</shape>\n</scene>\n";
}

TEST(BsdfNesting, FortyNestedTwosidedRenderLikeOne) {
  ScratchDir dir("bsdf_nesting");
  const auto one = dir.write("one.xml", twosided_chain(1));
  const auto forty = dir.write("forty.xml", twosided_chain(40));
  for (const std::string integrator : {"direct", "auto", "path"}) {
    const auto a = dir.path() / ("one_" + integrator + ".exr");
    const auto b = dir.path() / ("forty_" + integrator + ".exr");
    const auto ra = run_lfsim({"render", one.string(), "-o", a.string(), "--integrator", integrator, "-q"},
                              dir.path() / ("log_one_" + integrator));
    const auto rb = run_lfsim({"render", forty.string(), "-o", b.string(), "--integrator", integrator, "-q"},
                              dir.path() / ("log_forty_" + integrator));
    ASSERT_EQ(ra.exit_code, 0) << ra.err;
    ASSERT_EQ(rb.exit_code, 0) << rb.err;
    // A twosided inside a twosided always sees its front side: the same
    // BSDF, the same samples (image_io.h: identical samples, identical files).
    const std::string bytes = read_text(a);
    EXPECT_GT(bytes.size(), 0u);
    EXPECT_TRUE(bytes == read_text(b)) << integrator;
  }
}

// Blend k blends blend k-1 with itself: its evaluation reaches 2^(k+1) - 1
// BSDFs. The header takes lines 1-6, b0 line 7, blend k line 7 + k.
std::string blend_dag(int levels) {
  std::string xml = std::string(kHeader) + "<bsdf type=\"diffuse\" id=\"b0\"/>\n";
  for (int k = 1; k <= levels; ++k)
    xml += "<bsdf type=\"blendbsdf\" id=\"b" + std::to_string(k) + "\"><ref id=\"b" + std::to_string(k - 1) +
           "\"/><ref id=\"b" + std::to_string(k - 1) + "\"/></bsdf>\n";
  return xml + "<shape type=\"sphere\"><ref id=\"b" + std::to_string(levels) + "\"/></shape>\n</scene>\n";
}

TEST(BsdfNesting, BlendsSharingNestedBlendsAreRefusedBeyondTheLimit) {
  ScratchDir dir("bsdf_nesting_blend");
  // Blend 12 (8191 > 4096) is the first refused.
  const auto scene = dir.write("dag.xml", blend_dag(40));
  const auto r = run_lfsim({"render", scene.string(), "-o", (dir.path() / "x.exr").string(), "-q"}, dir.path() / "log");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("dag.xml:19:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("id='b12'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("reaches 8191 nested BSDFs"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("at most 4096"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "x.exr"));
  // Eleven levels (4095) render.
  const auto eleven = dir.write("eleven.xml", blend_dag(11));
  const auto r11 = run_lfsim({"render", eleven.string(), "-o", (dir.path() / "y.exr").string(), "-q"},
                             dir.path() / "log11");
  EXPECT_EQ(r11.exit_code, 0) << r11.err;
}

}  // namespace
}  // namespace lfsim::render
