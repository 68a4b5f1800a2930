// Older scene versions (scenes/src/legacy.h): Mitsuba 0.5/0.6 scenes are
// upgraded to the Mitsuba 3 spelling when read; <path> search folders;
// textures declared at the top level and referenced from a BSDF.
//
// The upgraded scenes are checked against trees lfsim reads from Mitsuba 3
// files written independently (scenes/data), sRGB values against the
// IEC 61966-2-1 transfer function written out here, uv transforms against
// Mitsuba 0.5's formula uv' = (uscale u + uoffset, vscale v + voffset).
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "lfsim/scenes/loader.h"
#include "scene_test_util.h"

namespace lfsim::scenes {
namespace {

namespace fs = std::filesystem;
using testing::expect_input_error;
using testing::TempDir;

const fs::path kLegacy = fs::path(LFSIM_TEST_DATA) / "legacy";

NodePtr load(const std::string& xml, const fs::path& dir = fs::temp_directory_path()) {
  return load_scene_string(xml, dir);
}

const Param* param(const NodePtr& node, const std::string& name) {
  for (const Param& p : node->params)
    if (p.name == name) return &p;
  return nullptr;
}

std::set<std::string> param_names(const NodePtr& node) {
  std::set<std::string> names;
  for (const Param& p : node->params) names.insert(p.name);
  return names;
}

bool contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

// ---- Tree comparison -------------------------------------------------------
// Same plugins, ids, parameter names, kinds and values (within 1e-12),
// children in the same order. Parameter order may differ: the upgrade appends
// what it creates. A to_uv transform acts on (u, v, 0, 1) and only its u and v
// rows matter, so its z row and column are not compared (the Mitsuba 3 file
// writes <scale value="10"/>, Mitsuba 0.5's uvscale scales u and v).

void expect_same_tree(const NodePtr& a, const NodePtr& b, const std::string& path) {
  ASSERT_TRUE(a && b) << path;
  EXPECT_EQ(a->category, b->category) << path;
  EXPECT_EQ(a->type, b->type) << path;
  EXPECT_EQ(a->id, b->id) << path;
  EXPECT_EQ(param_names(a), param_names(b)) << path << ": " << a->describe() << " vs " << b->describe();
  constexpr double kTol = 1e-12;
  for (const Param& pa : a->params) {
    const Param* pb = param(b, pa.name);
    if (!pb) continue;
    const std::string where = path + "/" + pa.name + " (" + pa.where.str() + " vs " + pb->where.str() + ")";
    EXPECT_EQ(pa.kind, pb->kind) << where;
    switch (pa.kind) {
      case ValueKind::Float: EXPECT_NEAR(pa.f, pb->f, kTol) << where; break;
      case ValueKind::Integer: EXPECT_EQ(pa.i, pb->i) << where; break;
      case ValueKind::Boolean: EXPECT_EQ(pa.b, pb->b) << where; break;
      case ValueKind::String: EXPECT_EQ(pa.s, pb->s) << where; break;
      case ValueKind::Rgb:
      case ValueKind::Point:
      case ValueKind::Vector:
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(pa.v[k], pb->v[k], kTol) << where << " component " << k;
        break;
      case ValueKind::Transform:
        for (int r = 0; r < 4; ++r)
          for (int c = 0; c < 4; ++c) {
            if (pa.name == "to_uv" && (r == 2 || c == 2)) continue;
            EXPECT_NEAR(pa.m(r, c), pb->m(r, c), kTol) << where << " entry (" << r << ", " << c << ")";
          }
        break;
      case ValueKind::Object: expect_same_tree(pa.object, pb->object, where); break;
    }
  }
  ASSERT_EQ(a->children.size(), b->children.size()) << path << ": " << a->describe();
  for (size_t k = 0; k < a->children.size(); ++k)
    expect_same_tree(a->children[k], b->children[k], path + "/" + std::to_string(k) + ":" + a->children[k]->type);
}

TEST(LegacyScenes, CornellBoxIn05SpellingEqualsTheMitsuba3File) {
  const NodePtr old = load_scene_file(kLegacy / "cornellbox-0.5.xml");
  const NodePtr ref = load_scene_file(builtin_scene_path("cornellbox"));
  EXPECT_EQ(old->version, "0.5.0");
  ASSERT_EQ(old->children.size(), ref->children.size());
  expect_same_tree(old, ref, "scene");
}

TEST(LegacyScenes, MatpreviewIn06SpellingEqualsTheMitsuba3File) {
  const NodePtr old = load_scene_file(kLegacy / "matpreview-0.6.xml");
  const NodePtr ref = load_scene_file(builtin_scene_path("matpreview"));
  ASSERT_EQ(old->children.size(), ref->children.size());
  expect_same_tree(old, ref, "scene");
  // The environment map was found through <path>, in the original's folder.
  const NodePtr envmap = old->children[2];
  ASSERT_EQ(envmap->type, "envmap");
  ASSERT_TRUE(param(envmap, "filename"));
  EXPECT_EQ(fs::path(param(envmap, "filename")->s),
            fs::absolute(builtin_scene_path("matpreview")).lexically_normal().parent_path() / "matpreview_sky.exr");
}

// ---- Colours ---------------------------------------------------------------

// IEC 61966-2-1: linear = c / 12.92 up to c = 0.04045, else ((c + 0.055) / 1.055)^2.4.
double srgb_decode(double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); }

Vec3 loaded_rgb(const std::string& value_xml, const std::string& version = "0.5.0") {
  const NodePtr scene = load("<scene version=\"" + version + "\"><bsdf type=\"test\">" + value_xml + "</bsdf></scene>");
  const Param* p = param(scene->children.at(0), "c");
  if (!p) {
    ADD_FAILURE() << "no parameter c";
    return Vec3::Zero();
  }
  EXPECT_EQ(p->kind, ValueKind::Rgb);
  return p->v;
}

TEST(LegacyColours, SrgbHexAndNumbersAreDecodedWithTheSrgbCurve) {
  // 0x40 = 64, 0x80 = 128, 0xc0 = 192 (bytes / 255), and the extremes.
  const Vec3 hex = loaded_rgb(R"(<srgb name="c" value="#4080C0"/>)");
  EXPECT_NEAR(hex[0], srgb_decode(64 / 255.0), 1e-15);
  EXPECT_NEAR(hex[1], srgb_decode(128 / 255.0), 1e-15);
  EXPECT_NEAR(hex[2], srgb_decode(192 / 255.0), 1e-15);
  const Vec3 ends = loaded_rgb(R"(<srgb name="c" value="#00ff00"/>)");
  EXPECT_EQ(ends[0], 0.0);
  EXPECT_NEAR(ends[1], 1.0, 1e-15);
  EXPECT_EQ(ends[2], 0.0);
  // Both branches of the curve: 0.02 is on the linear segment.
  const Vec3 nums = loaded_rgb(R"(<srgb name="c" value="0.02, 0.5, 1"/>)");
  EXPECT_NEAR(nums[0], 0.02 / 12.92, 1e-16);
  EXPECT_NEAR(nums[1], std::pow(0.555 / 1.055, 2.4), 1e-15);
  EXPECT_NEAR(nums[1], 0.2140411404822325, 1e-12);  // the standard's value for sRGB 0.5
  EXPECT_NEAR(nums[2], 1.0, 1e-15);
  const Vec3 gray = loaded_rgb(R"(<srgb name="c" value="0.25"/>)");
  EXPECT_NEAR(gray[0], srgb_decode(0.25), 1e-15);
  EXPECT_EQ(gray[0], gray[1]);
  EXPECT_EQ(gray[1], gray[2]);
}

TEST(LegacyColours, HexRgbIsLinearAndIntentIsAccepted) {
  const Vec3 hex = loaded_rgb(R"(<rgb name="c" value="#336699" intent="illuminant"/>)");
  EXPECT_NEAR(hex[0], 51 / 255.0, 1e-15);
  EXPECT_NEAR(hex[1], 102 / 255.0, 1e-15);
  EXPECT_NEAR(hex[2], 153 / 255.0, 1e-15);
  const InputError bad = expect_input_error([] { loaded_rgb("<rgb name=\"c\" value=\"0.5\"\n intent=\"glow\"/>"); });
  EXPECT_EQ(bad.where().line, 2) << bad.what();
  EXPECT_TRUE(contains(bad.what(), "expected reflectance or illuminant")) << bad.what();
}

TEST(LegacyColours, BadSrgbValuesFailAtTheirLine) {
  for (const char* value : {"#12345g", "#1234", "0.5, 0.5", "0.5, x, 1"}) {
    const InputError e = expect_input_error(
        [&] { load(std::string("<scene version=\"0.5.0\">\n<bsdf type=\"test\">\n<srgb name=\"c\" value=\"") + value +
                   "\"/></bsdf></scene>"); });
    EXPECT_EQ(e.where().line, 3) << e.what();
    EXPECT_TRUE(contains(e.what(), "<srgb name=\"c\">")) << e.what();
  }
}

// ---- Names and plugins -----------------------------------------------------

TEST(LegacyNames, CamelCaseBecomesSnakeCaseExceptDefaults) {
  const NodePtr scene = load(R"(<scene version="0.5.0">
    <default name="sampleCount" value="7"/>
    <shape type="test">
      <float name="toWorldX" value="0"/> <integer name="sampleCount" value="$sampleCount"/>
      <float name="intIOR" value="0"/> <float name="extIOR" value="0"/> <string name="fovAxis" value="x"/>
      <float name="nearClip" value="0"/> <integer name="maxDepth" value="0"/> <integer name="rrDepth" value="0"/>
      <boolean name="hideEmitters" value="true"/> <float name="specularReflectance" value="0"/>
      <float name="diffuseReflectance" value="0"/> <integer name="shapeIndex" value="0"/>
      <boolean name="faceNormals" value="true"/> <boolean name="flipNormals" value="true"/>
      <float name="focusDistance" value="0"/> <float name="apertureRadius" value="0"/>
      <float name="alphaU" value="0"/> <integer name="cropOffsetX" value="0"/> <float name="radius" value="0"/>
    </shape></scene>)");
  const NodePtr shape = scene->children.at(0);
  const std::set<std::string> expected = {
      "to_world_x", "sample_count", "int_ior", "ext_ior", "fov_axis", "near_clip", "max_depth", "rr_depth",
      "hide_emitters", "specular_reflectance", "diffuse_reflectance", "shape_index", "face_normals",
      "flip_normals", "focus_distance", "aperture_radius", "alpha_u", "crop_offset_x", "radius"};
  EXPECT_EQ(param_names(shape), expected);
  EXPECT_EQ(param(shape, "sample_count")->i, 7);  // $sampleCount: the default kept its name
}

TEST(LegacyNames, Version3HintsAtTheMitsuba05Spelling) {
  const InputError e = expect_input_error([] {
    load("<scene version=\"3.0.0\">\n<shape type=\"sphere\">\n  <transform name=\"toWorld\"/>\n</shape></scene>");
  });
  EXPECT_EQ(e.where().file, "<string>");
  EXPECT_EQ(e.where().line, 3) << e.what();
  EXPECT_TRUE(contains(e.what(), "'toWorld' is the Mitsuba 0.5 spelling of 'to_world'")) << e.what();
  EXPECT_TRUE(contains(e.what(), "version=\"0.5.0\"")) << e.what();
  const InputError tag = expect_input_error([] {
    load("<scene version=\"3.0.0\"><sensor type=\"perspective\">\n<transform name=\"to_world\">"
         "<lookAt origin=\"0,0,1\" target=\"0,0,0\" up=\"0,1,0\"/></transform></sensor></scene>");
  });
  EXPECT_EQ(tag.where().line, 2) << tag.what();
  EXPECT_TRUE(contains(tag.what(), "<lookAt> is the Mitsuba 0.5 spelling of <lookat>")) << tag.what();
  const InputError srgb = expect_input_error(
      [] { load("<scene version=\"3.0.0\"><bsdf type=\"diffuse\">\n<srgb name=\"reflectance\" value=\"#ffffff\"/></bsdf></scene>"); });
  EXPECT_EQ(srgb.where().line, 2) << srgb.what();
  EXPECT_TRUE(contains(srgb.what(), "<srgb> is Mitsuba 0.5's sRGB-encoded colour")) << srgb.what();
}

TEST(LegacyPlugins, RenamesDefaultsAndDroppedParameters) {
  const NodePtr scene = load(R"(<scene version="0.5.0">
    <integrator type="volpath"><integer name="maxDepth" value="3"/></integrator>
    <integrator type="direct"><integer name="shadingSamples" value="4"/><integer name="bsdfSamples" value="2"/></integrator>
    <sampler type="halton"><integer name="sampleCount" value="8"/></sampler>
    <sampler type="ldsampler"><integer name="dimension" value="6"/></sampler>
    <film type="tiledhdrfilm"><boolean name="attachLog" value="true"/><string name="pixelFormat" value="luminanceAlpha"/></film>
    <bsdf type="conductor"/>
    <bsdf type="roughconductor"><rgb name="eta" value="1"/></bsdf>
    <bsdf type="diffuse"><float name="diffuseReflectance" value="0.3"/></bsdf>
    <bsdf type="plastic"><float name="diffuseReflectance" value="0.3"/></bsdf>
    <emitter type="envmap"><boolean name="cache" value="true"/></emitter>
    <texture type="bitmap"><string name="wrapModeU" value="clamp"/><string name="wrapModeV" value="clamp"/></texture>
    <sensor type="perspective"><float name="focusDistance" value="2"/></sensor>
  </scene>)");
  const auto& c = scene->children;
  ASSERT_EQ(c.size(), 12u);
  EXPECT_EQ(c[0]->type, "path");
  EXPECT_EQ(param_names(c[0]), std::set<std::string>{"max_depth"});
  EXPECT_EQ(param(c[1], "emitter_samples")->i, 4);
  EXPECT_EQ(param(c[1], "bsdf_samples")->i, 2);
  EXPECT_FALSE(param(c[1], "shading_samples"));
  EXPECT_EQ(c[2]->type, "ldsampler");
  EXPECT_TRUE(param_names(c[3]).empty());
  EXPECT_EQ(c[4]->type, "hdrfilm");
  EXPECT_EQ(param_names(c[4]), std::set<std::string>{"pixel_format"});
  EXPECT_EQ(param(c[4], "pixel_format")->s, "luminance_alpha");  // 0.5 spells the value in camelCase too
  ASSERT_TRUE(param(c[5], "material"));
  EXPECT_EQ(param(c[5], "material")->s, "Cu");  // Mitsuba 0.5's default conductor
  EXPECT_EQ(param_names(c[6]), std::set<std::string>{"eta"});
  EXPECT_EQ(param_names(c[7]), std::set<std::string>{"reflectance"});
  EXPECT_EQ(param_names(c[8]), std::set<std::string>{"diffuse_reflectance"});
  EXPECT_TRUE(param_names(c[9]).empty());
  EXPECT_EQ(param_names(c[10]), std::set<std::string>{"wrap_mode"});
  EXPECT_EQ(param(c[10], "wrap_mode")->s, "clamp");
  EXPECT_TRUE(param_names(c[11]).empty());
}

TEST(LegacyPlugins, ParametersThatWouldChangeTheImageAreRefusedAtTheirLine) {
  const auto fails_at = [](const std::string& body, const std::string& message) {
    const InputError e = expect_input_error([&] { load("<scene version=\"0.5.0\">\n" + body + "</scene>"); });
    EXPECT_EQ(e.where().line, 3) << e.what();
    EXPECT_TRUE(contains(e.what(), message)) << e.what();
  };
  fails_at("<integrator type=\"path\">\n<boolean name=\"strictNormals\" value=\"true\"/></integrator>",
           "strict_normals (Mitsuba 0.5's strictNormals) = true");
  fails_at("<emitter type=\"point\">\n<float name=\"samplingWeight\" value=\"2\"/></emitter>", "sampling_weight");
  fails_at("\n<film type=\"ldrfilm\"/>", "film 'ldrfilm'");
  fails_at("<texture type=\"bitmap\"><string name=\"wrapModeU\" value=\"clamp\"/>\n<string name=\"wrapModeV\" "
           "value=\"repeat\"/></texture>",
           "wrap modes 'clamp' in u and 'repeat' in v");
}

// ---- Texture coordinates ---------------------------------------------------

Mat4 to_uv_of(const std::string& params) {
  const NodePtr scene = load("<scene version=\"0.5.0\"><texture type=\"checkerboard\">" + params + "</texture></scene>");
  const Param* p = param(scene->children.at(0), "to_uv");
  if (!p) {
    ADD_FAILURE() << "no to_uv from " << params;
    return Mat4::Identity();
  }
  EXPECT_EQ(p->kind, ValueKind::Transform);
  EXPECT_EQ(scene->children[0]->params.size(), 1u) << "the u/v parameters are replaced by to_uv";
  return p->m;
}

TEST(LegacyTextures, UvScaleAndOffsetBecomeToUvInMitsuba05Order) {
  const Mat4 m = to_uv_of(R"(<float name="uscale" value="2"/><float name="vscale" value="3"/>
                             <float name="uoffset" value="0.5"/><float name="voffset" value="0.25"/>)");
  for (const Vec2& uv : {Vec2(0, 0), Vec2(1, 0), Vec2(0.3, 0.7), Vec2(-2, 5)}) {
    const Vec4 out = m * Vec4(uv.x(), uv.y(), 0, 1);
    EXPECT_NEAR(out.x(), 2 * uv.x() + 0.5, 1e-15);
    EXPECT_NEAR(out.y(), 3 * uv.y() + 0.25, 1e-15);
  }
  // uvscale is the default of both scales; uscale overrides it for u.
  const Mat4 both = to_uv_of(R"(<float name="uvscale" value="4"/><float name="uscale" value="5"/>)");
  const Vec4 out = both * Vec4(0.5, 0.5, 0, 1);
  EXPECT_NEAR(out.x(), 2.5, 1e-15);
  EXPECT_NEAR(out.y(), 2.0, 1e-15);
  const Mat4 shift = to_uv_of(R"(<float name="voffset" value="-1"/>)");
  EXPECT_NEAR((shift * Vec4(0.2, 0.2, 0, 1)).y(), -0.8, 1e-15);
  EXPECT_NEAR((shift * Vec4(0.2, 0.2, 0, 1)).x(), 0.2, 1e-15);
}

TEST(LegacyTextures, BadUvParametersFailAtTheOriginalLine) {
  const InputError nan = expect_input_error(
      [] { load("<scene version=\"0.5.0\"><texture type=\"bitmap\">\n\n<float name=\"uscale\" value=\"2x\"/></texture></scene>"); });
  EXPECT_EQ(nan.where().line, 3) << nan.what();
  const InputError both = expect_input_error([] {
    load("<scene version=\"0.5.0\"><texture type=\"bitmap\">\n<float name=\"uvscale\" value=\"2\"/>\n"
         "<transform name=\"toUV\"/></texture></scene>");
  });
  EXPECT_EQ(both.where().line, 2) << both.what();
  EXPECT_TRUE(contains(both.what(), "to_uv")) << both.what();
  // A value the loader reads after substitution is reported where the 0.5
  // parameter was, although the upgrade wrote it into a new <scale>.
  const InputError late = expect_input_error([] {
    load("<scene version=\"0.5.0\"><default name=\"s\" value=\"abc\"/><texture type=\"bitmap\">\n\n"
         "<float name=\"uscale\" value=\"$s\"/></texture></scene>");
  });
  EXPECT_EQ(late.where().line, 3) << late.what();
}

TEST(LegacyLocations, ErrorsInRenamedElementsNameTheirLine) {
  const InputError e = expect_input_error([] {
    load("<scene version=\"0.5.0\"><sensor type=\"perspective\"><transform name=\"toWorld\">\n\n\n"
         "  <lookAt origin=\"0, 0, 1\" target=\"0, 0, 1\" up=\"0, 1, 0\"/></transform></sensor></scene>");
  });
  EXPECT_EQ(e.where().line, 4) << e.what();
  EXPECT_GT(e.where().column, 2) << e.what();
  EXPECT_TRUE(contains(e.what(), "target equals origin")) << e.what();
}

// ---- Versions --------------------------------------------------------------

TEST(LegacyVersions, AcceptedAndRefused) {
  for (const char* v : {"0.4.0", "0.5.0", "0.6.0", "2.0.0", "2.1.0", "3.0.0", "3.5.2"})
    EXPECT_NO_THROW(load(std::string("<scene version=\"") + v + "\"/>")) << v;
  for (const char* v : {"0.3.0", "0.7.0", "1.0.0", "4.0.0", "0.5", "3.0", "3.0.0.1", "a.b.c", ""}) {
    const InputError e = expect_input_error([&] { load(std::string("<scene\n version=\"") + v + "\"/>"); });
    EXPECT_EQ(e.where().line, 2) << v << ": " << e.what();
    EXPECT_TRUE(contains(e.what(), std::string("unsupported scene version '") + v + "'")) << e.what();
  }
  EXPECT_TRUE(contains(expect_input_error([] { load("<scene version=\"0.3.0\"/>"); }).what(),
                       "older than Mitsuba 0.4.0"));
  EXPECT_TRUE(contains(expect_input_error([] { load("<scene version=\"4.0.0\"/>"); }).what(), "newer"));
}

TEST(LegacyVersions, EachIncludedFileIsReadInItsOwnVersion) {
  TempDir dir;
  dir.write("old.xml", "<scene version=\"0.5.0\"><float name=\"nearClip\" value=\"2\"/></scene>");
  const NodePtr scene = load_scene_file(dir.write(
      "main.xml", "<scene version=\"3.0.0\"><sensor type=\"perspective\"><include filename=\"old.xml\"/>"
                  "<float name=\"far_clip\" value=\"9\"/></sensor></scene>"));
  EXPECT_EQ(param_names(scene->children.at(0)), (std::set<std::string>{"near_clip", "far_clip"}));
  dir.write("new.xml", "<scene version=\"3.0.0\">\n<float name=\"nearClip\" value=\"2\"/></scene>");
  const InputError e = expect_input_error([&] {
    load_scene_file(dir.write("main2.xml", "<scene version=\"0.5.0\"><sensor type=\"perspective\">"
                                           "<include filename=\"new.xml\"/></sensor></scene>"));
  });
  EXPECT_EQ(e.where().file, (dir.path() / "new.xml").string()) << e.what();
  EXPECT_EQ(e.where().line, 2) << e.what();
}

// ---- <path> ----------------------------------------------------------------

std::string shape_with(const std::string& file) {
  return "<shape type=\"obj\"><string name=\"filename\" value=\"" + file + "\"/></shape>";
}

std::string filename_of(const NodePtr& shape) { return param(shape, "filename")->s; }

TEST(SearchPath, FindsFilesInDeclaredFoldersLatestFirstThenTheFilesFolder) {
  TempDir dir;
  dir.write("assets/only_in_assets.obj", "");
  dir.write("assets/everywhere.obj", "");
  dir.write("more/everywhere.obj", "");
  dir.write("everywhere.obj", "");
  dir.write("here.obj", "");
  const NodePtr scene = load_scene_file(dir.write("main.xml", "<scene version=\"3.0.0\">"
                                                              "<path value=\"assets\"/><path value=\"more\"/>" +
                                                                  shape_with("only_in_assets.obj") +
                                                                  shape_with("everywhere.obj") +
                                                                  shape_with("here.obj") + "</scene>"));
  const fs::path root = fs::absolute(dir.path()).lexically_normal();
  EXPECT_EQ(filename_of(scene->children.at(0)), (root / "assets/only_in_assets.obj").string());
  EXPECT_EQ(filename_of(scene->children.at(1)), (root / "more/everywhere.obj").string());  // latest <path> first
  EXPECT_EQ(filename_of(scene->children.at(2)), (root / "here.obj").string());
}

TEST(SearchPath, RelativeToTheDeclaringFileAndKeptAfterItsInclude) {
  TempDir dir;
  dir.write("parts/textures/wood.png", "");
  dir.write("parts/inc.xml", "<scene version=\"0.5.0\"><path value=\"textures\"/></scene>");
  const NodePtr scene = load_scene_file(dir.write(
      "main.xml", "<scene version=\"3.0.0\"><include filename=\"parts/inc.xml\"/>" + shape_with("wood.png") + "</scene>"));
  EXPECT_EQ(filename_of(scene->children.at(0)),
            (fs::absolute(dir.path()).lexically_normal() / "parts/textures/wood.png").string());
  // Includes are looked up through the search path too.
  dir.write("lib/lights.xml", "<scene version=\"3.0.0\"><emitter type=\"constant\"/></scene>");
  const NodePtr with_include = load_scene_file(
      dir.write("main2.xml", "<scene version=\"3.0.0\"><path value=\"lib\"/><include filename=\"lights.xml\"/></scene>"));
  EXPECT_EQ(with_include->children.at(0)->type, "constant");
}

// Mitsuba's own scenes (its Cornell box of 0.6: mts1-fragments/*.xml name
// "meshes/cbox_floor.obj" beside the main file) resolve names in included
// fragments against the main scene file's folder: lfsim looks there after the
// fragment's own folder.
TEST(SearchPath, NamesInAnIncludedFragmentFallBackToTheMainFilesFolder) {
  TempDir dir;
  dir.write("meshes/floor.obj", "");
  dir.write("fragments/meshes/own.obj", "");
  dir.write("meshes/own.obj", "");
  dir.write("fragments/shapes.xml", "<scene version=\"0.6.0\">" + shape_with("meshes/floor.obj") +
                                        shape_with("meshes/own.obj") + "</scene>");
  const NodePtr scene = load_scene_file(
      dir.write("main.xml", "<scene version=\"0.6.0\"><include filename=\"fragments/shapes.xml\"/></scene>"));
  const fs::path root = fs::absolute(dir.path()).lexically_normal();
  EXPECT_EQ(filename_of(scene->children.at(0)), (root / "meshes/floor.obj").string());
  EXPECT_EQ(filename_of(scene->children.at(1)), (root / "fragments/meshes/own.obj").string())
      << "the fragment's own folder comes first";
  // Missing everywhere: both folders are named, the fragment's first.
  dir.write("fragments/bad.xml", "<scene version=\"3.0.0\">\n" + shape_with("meshes/none.obj") + "</scene>");
  const InputError e = expect_input_error([&] {
    load_scene_file(dir.write("main2.xml", "<scene version=\"3.0.0\"><include filename=\"fragments/bad.xml\"/></scene>"));
  });
  const std::string what = e.what();
  const size_t own = what.find("(the folder of this file)"), main = what.find("(the folder of the main scene file)");
  EXPECT_NE(own, std::string::npos) << what;
  EXPECT_NE(main, std::string::npos) << what;
  EXPECT_LT(own, main) << what;
  EXPECT_EQ(e.where().line, 2) << what;
}

TEST(SearchPath, MissingFileNamesEveryFolderSearched) {
  TempDir dir;
  fs::create_directories(dir.path() / "a");
  fs::create_directories(dir.path() / "b");
  const InputError e = expect_input_error([&] {
    load_scene_file(dir.write("main.xml", "<scene version=\"3.0.0\">\n<path value=\"a\"/>\n<path value=\"b\"/>\n" +
                                              shape_with("nope.obj") + "</scene>"));
  });
  const std::string what = e.what();
  const fs::path root = fs::absolute(dir.path()).lexically_normal();
  EXPECT_EQ(e.where().line, 4) << what;
  EXPECT_TRUE(contains(what, "'nope.obj'")) << what;
  const size_t b = what.find("'" + (root / "b").string() + "' (<path> at " + (dir.path() / "main.xml").string() + ":3:");
  const size_t a = what.find("'" + (root / "a").string() + "' (<path> at " + (dir.path() / "main.xml").string() + ":2:");
  const size_t self = what.find("'" + dir.path().string() + "' (the folder of this file)");
  EXPECT_NE(b, std::string::npos) << what;
  EXPECT_NE(a, std::string::npos) << what;
  EXPECT_NE(self, std::string::npos) << what;
  EXPECT_TRUE(b < a && a < self) << "expected the search order b, a, the file's folder: " << what;
}

TEST(SearchPath, BadDeclarationsFailAtTheirLine) {
  TempDir dir;
  const InputError missing = expect_input_error(
      [&] { load_scene_file(dir.write("m.xml", "<scene version=\"3.0.0\">\n<path value=\"no_such_folder\"/></scene>")); });
  EXPECT_EQ(missing.where().line, 2) << missing.what();
  EXPECT_TRUE(contains(missing.what(), "<path> folder not found")) << missing.what();
  const InputError nested = expect_input_error(
      [] { load("<scene version=\"3.0.0\"><shape type=\"obj\">\n<path value=\".\"/></shape></scene>"); });
  EXPECT_EQ(nested.where().line, 2) << nested.what();
  EXPECT_TRUE(contains(nested.what(), "directly inside <scene>")) << nested.what();
}

// ---- Textures declared at the top level ------------------------------------

TEST(TextureReferences, ATopLevelTextureIsSharedByTheBsdfsThatReferToIt) {
  for (const char* version : {"3.0.0", "0.5.0"}) {
    const bool old = std::string(version) == "0.5.0";
    const NodePtr scene = load(std::string("<scene version=\"") + version + R"(">
      <texture type="checkerboard" id="checks"><rgb name="color0" value="0.9"/></texture>
      <shape type="rectangle"><bsdf type="diffuse"><ref name="reflectance" id="checks"/></bsdf></shape>
      <shape type="sphere"><bsdf type="plastic"><ref name=")" +
                               (old ? "diffuseReflectance" : "diffuse_reflectance") + R"(" id="checks"/></bsdf></shape>
    </scene>)");
    ASSERT_EQ(scene->children.size(), 3u);
    const NodePtr texture = scene->children[0];
    const Param* diffuse = param(scene->children[1]->children.at(0), "reflectance");
    ASSERT_TRUE(diffuse);
    EXPECT_EQ(diffuse->kind, ValueKind::Object);
    EXPECT_EQ(diffuse->object, texture);
    const Param* plastic = param(scene->children[2]->children.at(0), "diffuse_reflectance");
    ASSERT_TRUE(plastic);
    EXPECT_EQ(plastic->object, texture);
  }
}

}  // namespace
}  // namespace lfsim::scenes
