// Loader: the tree, typed values, transforms and source locations of valid
// scenes, and the errors of malformed values.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "lfsim/scenes/loader.h"
#include "scene_test_util.h"

namespace lfsim::scenes {
namespace {

using testing::expect_input_error;

NodePtr load(const std::string& xml, const LoadOptions& options = {}) {
  return load_scene_string(xml, std::filesystem::temp_directory_path(), options);
}

// One shape holding `body`; returns the shape.
NodePtr shape_with(const std::string& body) {
  const NodePtr scene =
      load("<scene version=\"3.0.0\">\n<shape type=\"sphere\">\n" + body + "\n</shape>\n</scene>");
  EXPECT_EQ(scene->children.size(), 1u);
  return scene->children.at(0);
}

const Param& param(const NodePtr& node, const std::string& name) {
  for (const Param& p : node->params)
    if (p.name == name) return p;
  ADD_FAILURE() << "no parameter " << name;
  static const Param none;
  return none;
}

void expect_matrix_near(const Mat4& actual, const Mat4& expected, double tol = 1e-12) {
  EXPECT_LE((actual - expected).cwiseAbs().maxCoeff(), tol) << "actual:\n"
                                                            << actual << "\nexpected:\n"
                                                            << expected;
}

// An error from a shape body: checks the message and the 1-based line within
// the whole document (the body starts on line 3).
void expect_body_error(const std::string& body, int line, const std::string& message) {
  const InputError e = expect_input_error([&] { shape_with(body); });
  EXPECT_EQ(e.where().line, line) << e.what();
  EXPECT_NE(std::string(e.what()).find(message), std::string::npos)
      << "message: " << e.what() << "\nexpected to contain: " << message;
}

// ---- Tree ------------------------------------------------------------------

TEST(LoaderTree, CategoriesTypesIdsAndOrder) {
  const NodePtr scene = load(R"(<scene version="3.0.0">
  <integrator type="path"/>
  <sensor type="perspective" id="cam">
    <film type="hdrfilm"><rfilter type="gaussian"/></film>
    <sampler type="independent"/>
  </sensor>
  <shape type="rectangle" id="floor">
    <bsdf type="diffuse"/>
  </shape>
  <emitter type="constant"/>
</scene>)");
  EXPECT_EQ(scene->category, "scene");
  EXPECT_EQ(scene->type, "");
  EXPECT_EQ(scene->version, "3.0.0");
  ASSERT_EQ(scene->children.size(), 4u);
  EXPECT_EQ(scene->child_used.size(), 4u);
  EXPECT_EQ(scene->children[0]->category, "integrator");
  EXPECT_EQ(scene->children[0]->type, "path");
  const NodePtr sensor = scene->children[1];
  EXPECT_EQ(sensor->category, "sensor");
  EXPECT_EQ(sensor->id, "cam");
  ASSERT_EQ(sensor->children.size(), 2u);
  EXPECT_EQ(sensor->children[0]->category, "film");
  ASSERT_EQ(sensor->children[0]->children.size(), 1u);
  EXPECT_EQ(sensor->children[0]->children[0]->type, "gaussian");
  EXPECT_EQ(sensor->children[1]->category, "sampler");
  EXPECT_EQ(scene->children[2]->id, "floor");
  EXPECT_EQ(scene->children[2]->children.at(0)->type, "diffuse");
  EXPECT_EQ(scene->children[3]->category, "emitter");
}

TEST(LoaderTree, LocationsAreLineAndColumnOfTheElement) {
  const NodePtr scene = load("<scene version=\"3.0.0\">\n"
                             "  <shape type=\"sphere\">\n"
                             "\t\t<float name=\"radius\" value=\"2\"/>\n"
                             "  </shape>\n"
                             "</scene>\n");
  EXPECT_EQ(scene->where.file, "<string>");
  EXPECT_EQ(scene->where.line, 1);
  EXPECT_EQ(scene->where.column, 1);
  const NodePtr shape = scene->children.at(0);
  EXPECT_EQ(shape->where.line, 2);
  EXPECT_EQ(shape->where.column, 3);
  EXPECT_EQ(param(shape, "radius").where.line, 3);
  EXPECT_EQ(param(shape, "radius").where.column, 3);
  EXPECT_EQ(shape->describe(), "shape 'sphere' (<string>:2)");
}

TEST(LoaderTree, NamedNestedObjectIsAnObjectParameter) {
  const NodePtr bsdf = load(R"(<scene version="3.0.0">
  <bsdf type="diffuse">
    <texture type="bitmap" name="reflectance">
      <float name="scale" value="2"/>
    </texture>
  </bsdf>
</scene>)")->children.at(0);
  EXPECT_TRUE(bsdf->children.empty());
  const Param& p = param(bsdf, "reflectance");
  EXPECT_EQ(p.kind, ValueKind::Object);
  ASSERT_TRUE(p.object);
  EXPECT_EQ(p.object->category, "texture");
  EXPECT_EQ(p.object->type, "bitmap");
  EXPECT_EQ(param(p.object, "scale").f, 2.0);
  EXPECT_EQ(p.where.line, 3);
}

TEST(LoaderTree, CommentsAndXmlDeclarationAreIgnored) {
  const NodePtr scene = load(R"(<?xml version="1.0" encoding="utf-8"?>
<!-- a comment before the root -->
<scene version="3.1.2">
  <!-- <shape type="ignored"/> -->
  <shape type="sphere"/>
</scene>)");
  EXPECT_EQ(scene->version, "3.1.2");
  ASSERT_EQ(scene->children.size(), 1u);
  EXPECT_EQ(scene->children[0]->where.line, 5);
}

// ---- Values ----------------------------------------------------------------

TEST(LoaderValues, EveryKind) {
  const NodePtr s = shape_with(R"(
    <float name="f" value=" -2.5e-1 "/>
    <integer name="i" value="-7"/>
    <integer name="plus" value="+3"/>
    <boolean name="t" value="true"/>
    <boolean name="fl" value="false"/>
    <string name="str" value="hello world"/>
    <rgb name="c3" value="0.1, 0.2, 0.3"/>
    <rgb name="cs" value="0.4 0.5 0.6"/>
    <rgb name="c1" value="0.7"/>
    <point name="p" value="1, 2, 3"/>
    <point name="pxyz" x="4" z="6"/>
    <vector name="v" x="-1" y="0.5" z="2"/>
    <vector name="vb" value="3"/>)");
  EXPECT_EQ(param(s, "f").kind, ValueKind::Float);
  EXPECT_DOUBLE_EQ(param(s, "f").f, -0.25);
  EXPECT_EQ(param(s, "i").kind, ValueKind::Integer);
  EXPECT_EQ(param(s, "i").i, -7);
  EXPECT_EQ(param(s, "i").f, -7.0);
  EXPECT_EQ(param(s, "plus").i, 3);
  EXPECT_EQ(param(s, "t").kind, ValueKind::Boolean);
  EXPECT_TRUE(param(s, "t").b);
  EXPECT_FALSE(param(s, "fl").b);
  EXPECT_EQ(param(s, "str").kind, ValueKind::String);
  EXPECT_EQ(param(s, "str").s, "hello world");
  EXPECT_EQ(param(s, "c3").kind, ValueKind::Rgb);
  EXPECT_EQ(param(s, "c3").v, Vec3(0.1, 0.2, 0.3));
  EXPECT_EQ(param(s, "cs").v, Vec3(0.4, 0.5, 0.6));
  EXPECT_EQ(param(s, "c1").v, Vec3(0.7, 0.7, 0.7));
  EXPECT_EQ(param(s, "p").kind, ValueKind::Point);
  EXPECT_EQ(param(s, "p").v, Vec3(1, 2, 3));
  EXPECT_EQ(param(s, "pxyz").v, Vec3(4, 0, 6));
  EXPECT_EQ(param(s, "v").kind, ValueKind::Vector);
  EXPECT_EQ(param(s, "v").v, Vec3(-1, 0.5, 2));
  EXPECT_EQ(param(s, "vb").v, Vec3(3, 3, 3));
  // Document order is kept.
  ASSERT_EQ(s->params.size(), 13u);
  EXPECT_EQ(s->params.front().name, "f");
  EXPECT_EQ(s->params.back().name, "vb");
}

TEST(LoaderValues, MalformedNumbersNameTheAttributeAndWhatWasExpected) {
  expect_body_error(R"(<float name="r" value="1.5cm"/>)", 3,
                    "attribute 'value' of <float name=\"r\">: expected a number, got '1.5cm'");
  expect_body_error(R"(<float name="r" value="1,5"/>)", 3, "expected a number, got '1,5'");
  expect_body_error(R"(<float name="r" value=""/>)", 3, "expected a number, got ''");
  expect_body_error(R"(<float name="r" value="0x10"/>)", 3, "expected a number");
  expect_body_error(R"(<float name="r" value="nan"/>)", 3, "expected a finite number");
  expect_body_error(R"(<float name="r" value="-inf"/>)", 3, "expected a finite number");
  expect_body_error(R"(<float name="r" value="1e999"/>)", 3, "expected a finite number");
  expect_body_error(R"(<integer name="n" value="2.5"/>)", 3, "expected an integer, got '2.5'");
  expect_body_error(R"(<integer name="n" value="1e3"/>)", 3, "expected an integer");
  expect_body_error(R"(<integer name="n" value="99999999999999999999"/>)", 3,
                    "expected an integer within 64 bits");
  expect_body_error(R"(<boolean name="b" value="True"/>)", 3, "expected true or false, got 'True'");
  expect_body_error(R"(<boolean name="b" value="1"/>)", 3, "expected true or false");
  expect_body_error(R"(<rgb name="c" value="1, 2"/>)", 3, "got 2 value(s)");
  expect_body_error(R"(<rgb name="c" value="1,,2"/>)", 3, "got '' in '1,,2'");
  expect_body_error(R"(<rgb name="c" value="1, red, 2"/>)", 3, "got 'red'");
  expect_body_error(R"(<point name="p" value="1, 2, 3" x="1"/>)", 3, "both value and x/y/z");
  expect_body_error(R"(<point name="p"/>)", 3, "has no value");
  expect_body_error(R"(<vector name="v" x="1" y="up"/>)", 3, "attribute 'y' of <vector name=\"v\">");
  expect_body_error(R"(<float value="1"/>)", 3, "<float> has no name attribute");
  expect_body_error(R"(<float name="r"/>)", 3, "has no value attribute");
  expect_body_error(R"(<float name="r" value="1" unit="m"/>)", 3,
                    "unknown attribute 'unit' on <float>; expected one of: name, value");
  expect_body_error(R"(<float name="r" value="1"><float name="q" value="2"/></float>)", 3,
                    "expected <float name=\"r\"> to have no children");
}

TEST(LoaderValues, ErrorsPointAtTheAttributeLine) {
  const InputError e = expect_input_error([] {
    load("<scene version=\"3.0.0\">\n"
         "  <shape type=\"sphere\">\n"
         "    <float\n"
         "       name=\"radius\"\n"
         "       value=\"one\"/>\n"
         "  </shape>\n"
         "</scene>\n");
  });
  EXPECT_EQ(e.where().line, 5);
  EXPECT_EQ(e.where().column, 8);
  EXPECT_EQ(std::string(e.what()).rfind("<string>:5:8: ", 0), 0u) << e.what();
}

TEST(LoaderValues, CrLfLineEndingsAndMultiLineValuesKeepLocations) {
  const InputError e = expect_input_error([] {
    load("\xEF\xBB\xBF<scene version=\"3.0.0\">\r\n"
         "  <shape type=\"sphere\">\r\n"
         "    <string name=\"note\" value=\"two\r\nlines\"/><float name=\"r\"\r\n"
         "      value=\"x\"/>\r\n"
         "  </shape>\r\n"
         "</scene>\r\n");
  });
  EXPECT_EQ(e.where().line, 5);
  EXPECT_EQ(e.where().column, 7);
  const NodePtr scene = load("<scene version=\"3.0.0\">\r\n\r\n <shape type=\"sphere\"/>\r\n</scene>");
  EXPECT_EQ(scene->children.at(0)->where.line, 3);
  EXPECT_EQ(scene->children.at(0)->where.column, 2);
}

TEST(LoaderValues, DuplicateParameterNamesBothLines) {
  const InputError e = expect_input_error([] {
    load(R"(<scene version="3.0.0">
  <shape type="sphere">
    <float name="radius" value="1"/>
    <point name="center" value="0, 0, 0"/>
    <transform name="radius"/>
  </shape>
</scene>)");
  });
  EXPECT_EQ(e.where().line, 5);
  EXPECT_NE(std::string(e.what()).find("duplicate parameter 'radius'"), std::string::npos);
  EXPECT_NE(std::string(e.what()).find("first given at <string>:3:5"), std::string::npos)
      << e.what();
}

TEST(LoaderValues, UnknownTagListsTheAllowedOnes) {
  const InputError e = expect_input_error([] {
    load("<scene version=\"3.0.0\">\n<shape type=\"sphere\">\n<color name=\"x\" "
         "value=\"1\"/>\n</shape>\n</scene>");
  });
  EXPECT_EQ(e.where().line, 3);
  const std::string what = e.what();
  EXPECT_NE(what.find("unknown tag <color>"), std::string::npos) << what;
  EXPECT_NE(what.find("shape, bsdf, texture, emitter, sensor, film, rfilter, sampler, integrator"),
            std::string::npos)
      << what;
  EXPECT_NE(what.find("float, integer, boolean, string, rgb, point, vector, transform"),
            std::string::npos)
      << what;
}

TEST(LoaderValues, RootAndVersion) {
  EXPECT_NE(std::string(expect_input_error([] { load("<scene/>"); }).what())
                .find("no version attribute"),
            std::string::npos);
  EXPECT_NE(std::string(expect_input_error([] { load("<scene version=\"4.0.0\"/>"); }).what())
                .find("unsupported scene version '4.0.0'"),
            std::string::npos);
  EXPECT_NE(std::string(expect_input_error([] { load("<scene version=\"3.0\"/>"); }).what())
                .find("unsupported scene version"),
            std::string::npos);
  EXPECT_NE(std::string(expect_input_error([] { load("<shape type=\"sphere\"/>"); }).what())
                .find("root element is <shape>"),
            std::string::npos);
  EXPECT_NE(std::string(expect_input_error([] { load(""); }).what()).find("empty document"),
            std::string::npos);
  const InputError syntax = expect_input_error([] { load("<scene version=\"3.0.0\">\n<shape>"); });
  EXPECT_NE(std::string(syntax.what()).find("XML syntax error"), std::string::npos);
  EXPECT_EQ(syntax.where().file, "<string>");
}

TEST(LoaderValues, ObjectsNeedAType) {
  EXPECT_NE(std::string(expect_input_error([] {
              load("<scene version=\"3.0.0\"><shape id=\"a\"/></scene>");
            }).what())
                .find("<shape> has no type attribute"),
            std::string::npos);
  EXPECT_NE(std::string(expect_input_error([] {
              load("<scene version=\"3.0.0\"><shape type=\" \"/></scene>");
            }).what())
                .find("attribute 'type' of <shape> is empty"),
            std::string::npos);
}

// ---- Transforms ------------------------------------------------------------

Mat4 to_world(const std::string& ops) {
  const NodePtr s = shape_with("<transform name=\"to_world\">" + ops + "</transform>");
  EXPECT_EQ(param(s, "to_world").kind, ValueKind::Transform);
  return param(s, "to_world").m;
}

TEST(LoaderTransform, EmptyIsIdentity) { expect_matrix_near(to_world(""), Mat4::Identity(), 0); }

TEST(LoaderTransform, TranslateThenRotateIsLeftMultiplied) {
  // M = Rz(90 deg) * T(1, 2, 3): the translation is rotated as well.
  Mat4 expected;
  expected << 0, -1, 0, -2,  //
      1, 0, 0, 1,            //
      0, 0, 1, 3,            //
      0, 0, 0, 1;
  expect_matrix_near(to_world(R"(<translate x="1" y="2" z="3"/><rotate z="1" angle="90"/>)"),
                     expected);
  expect_matrix_near(to_world(R"(<translate value="1, 2, 3"/><rotate value="0 0 1" angle="90"/>)"),
                     expected);
  // The other order: T(1, 2, 3) * Rz(90 deg).
  Mat4 other;
  other << 0, -1, 0, 1,  //
      1, 0, 0, 2,        //
      0, 0, 1, 3,        //
      0, 0, 0, 1;
  expect_matrix_near(to_world(R"(<rotate z="1" angle="90"/><translate x="1" y="2" z="3"/>)"),
                     other);
}

TEST(LoaderTransform, RotateAboutXAndNormalisesTheAxis) {
  Mat4 rx;
  rx << 1, 0, 0, 0,  //
      0, 0, -1, 0,   //
      0, 1, 0, 0,    //
      0, 0, 0, 1;
  expect_matrix_near(to_world(R"(<rotate x="1" angle="90"/>)"), rx);
  expect_matrix_near(to_world(R"(<rotate x="5" angle="90"/>)"), rx);
  // 180 deg about (1, 1, 0)/sqrt(2) swaps x and y and flips z.
  Mat4 flip;
  flip << 0, 1, 0, 0,  //
      1, 0, 0, 0,      //
      0, 0, -1, 0,     //
      0, 0, 0, 1;
  expect_matrix_near(to_world(R"(<rotate x="1" y="1" angle="180"/>)"), flip);
}

TEST(LoaderTransform, ScaleDefaultsMissingComponentsToOne) {
  Mat4 expected = Mat4::Identity();
  expected(0, 0) = 2;
  expect_matrix_near(to_world(R"(<scale x="2"/>)"), expected, 0);
  expected(1, 1) = 2;
  expected(2, 2) = 2;
  expect_matrix_near(to_world(R"(<scale value="2"/>)"), expected, 0);
  expected(1, 1) = 3;
  expected(2, 2) = 4;
  expect_matrix_near(to_world(R"(<scale value="2, 3, 4"/>)"), expected, 0);
  // Scale after translate scales the offset.
  Mat4 st = Mat4::Identity();
  st.diagonal() << 2, 2, 2, 1;
  st.block<3, 1>(0, 3) = Vec3(2, 0, 0);
  expect_matrix_near(to_world(R"(<translate x="1"/><scale value="2"/>)"), st, 0);
}

TEST(LoaderTransform, MatrixIsRowMajor) {
  // Invertible (a to_world must be): 1..12 with 10 and 11 swapped.
  Mat4 expected;
  expected << 1, 2, 3, 4,  //
      5, 6, 7, 8,          //
      9, 11, 10, 12,       //
      0, 0, 0, 1;
  expect_matrix_near(to_world(R"(<matrix value="1 2 3 4 5 6 7 8 9 11 10 12 0 0 0 1"/>)"),
                     expected, 0);
  Mat4 m3 = Mat4::Identity();
  m3.topLeftCorner<3, 3>() << 1, 2, 3, 4, 5, 6, 7, 8, 10;
  expect_matrix_near(to_world(R"(<matrix value="1, 2, 3, 4, 5, 6, 7, 8, 10"/>)"), m3, 0);
  // Then translated: T * M.
  Mat4 tm = m3;
  tm.block<3, 1>(0, 3) = Vec3(0, 0, 1);
  expect_matrix_near(to_world(R"(<matrix value="1 2 3 4 5 6 7 8 10"/><translate z="1"/>)"), tm, 0);
}

TEST(LoaderTransform, LookatGivesMitsubaColumns) {
  // Looking from (1, 2, 3) along +x with up ~ +z: Mitsuba's columns are
  // left = normalize(up x dir) = +y, new up = dir x left = +z, dir = +x.
  Mat4 expected;
  expected << 0, 0, 1, 1,  //
      1, 0, 0, 2,          //
      0, 1, 0, 3,          //
      0, 0, 0, 1;
  expect_matrix_near(to_world(R"(<lookat origin="1, 2, 3" target="3, 2, 3" up="0.5, 0, 2"/>)"),
                     expected);
  // Composed after a translation (lookat is just another operation).
  Mat4 shifted = expected;
  shifted(0, 3) += 10;
  expect_matrix_near(to_world(R"(<lookat origin="1, 2, 3" target="3, 2, 3" up="0, 0, 1"/>
                                 <translate x="10"/>)"),
                     shifted);
}

TEST(LoaderTransform, Errors) {
  expect_body_error(R"(<transform name="to_world"><translat x="1"/></transform>)", 3,
                    "unknown transform operation <translat> in <transform name=\"to_world\">; "
                    "expected one of: translate, rotate, scale, matrix, lookat");
  expect_body_error(R"(<translate x="1"/>)", 3, "transform operations go inside <transform>");
  expect_body_error(R"(<transform name="to_world"><rotate x="1"/></transform>)", 3,
                    "<rotate> has no angle");
  expect_body_error(R"(<transform name="to_world"><rotate angle="10" x="0"/></transform>)", 3,
                    "axis is zero");
  expect_body_error(R"(<transform name="to_world"><matrix value="1 2 3 4"/></transform>)", 3,
                    "expected 16 numbers (4x4, row-major) or 9 (3x3), got 4 value(s)");
  expect_body_error(
      R"(<transform name="to_world"><lookat origin="1,1,1" target="1,1,1" up="0,1,0"/></transform>)",
      3, "target equals origin");
  expect_body_error(
      R"(<transform name="to_world"><lookat origin="0,0,0" target="0,2,0" up="0,-1,0"/></transform>)",
      3, "parallel to the viewing direction");
  expect_body_error(R"(<transform name="to_world"><lookat origin="0,0,0" target="0,0,1"/></transform>)",
                    3, "<lookat> has no up attribute");
  expect_body_error(R"(<transform name="to_world"><scale/></transform>)", 3, "<scale> has no value");
  expect_body_error(R"(<transform name="to_world"><scale value="2" factor="3"/></transform>)", 3,
                    "unknown attribute 'factor' on <scale>");
  expect_body_error(R"(<transform><scale value="2"/></transform>)", 3,
                    "<transform> has no name attribute");
}

TEST(LoaderTransform, ErrorLineIsTheOperationsLine) {
  const InputError e = expect_input_error([] {
    load(R"(<scene version="3.0.0">
  <shape type="sphere">
    <transform name="to_world">
      <translate x="1"/>
      <rotate y="1" angle="ninety"/>
    </transform>
  </shape>
</scene>)");
  });
  EXPECT_EQ(e.where().line, 5);
  EXPECT_NE(std::string(e.what()).find("attribute 'angle' of <rotate>: expected a number"),
            std::string::npos)
      << e.what();
}

}  // namespace
}  // namespace lfsim::scenes
