// SceneNode accessors: kind checks, defaults, and usage tracking
// (check_all_used rejects what no plugin read).
#include <gtest/gtest.h>

#include "lfsim/scenes/loader.h"
#include "lfsim/scenes/scene_desc.h"
#include "scene_test_util.h"

namespace lfsim::scenes {
namespace {

namespace fs = std::filesystem;
using testing::expect_input_error;

bool contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

// Child k of a scene holding `xml` (which starts on line 2).
NodePtr nth(const std::string& xml, std::size_t k) {
  const NodePtr scene =
      load_scene_string("<scene version=\"3.0.0\">\n" + xml + "\n</scene>", fs::temp_directory_path());
  EXPECT_GT(scene->children.size(), k);
  return scene->children.at(k);
}
NodePtr first(const std::string& xml) { return nth(xml, 0); }

TEST(SceneNodeAccess, TypedGettersAndDefaults) {
  const NodePtr s = first(R"(<sensor type="perspective">
  <float name="fov" value="45"/>
  <integer name="count" value="3"/>
  <boolean name="flag" value="true"/>
  <string name="mode" value="fast"/>
  <rgb name="color" value="0.1, 0.2, 0.3"/>
  <float name="gray" value="0.5"/>
  <point name="p" value="1, 2, 3"/>
  <vector name="v" value="4, 5, 6"/>
  <transform name="to_world"><translate x="1"/></transform>
</sensor>)");
  EXPECT_EQ(s->get_float("fov"), 45.0);
  EXPECT_EQ(s->get_float("count", 0.0), 3.0);  // integers are floats too
  EXPECT_EQ(s->get_integer("count", 0), 3);
  EXPECT_TRUE(s->get_boolean("flag", false));
  EXPECT_EQ(s->get_string("mode"), "fast");
  EXPECT_EQ(s->get_rgb("color", Vec3::Zero()), Vec3(0.1, 0.2, 0.3));
  EXPECT_EQ(s->get_rgb("gray", Vec3::Zero()), Vec3(0.5, 0.5, 0.5));
  EXPECT_EQ(s->get_point("p", Vec3::Zero()), Vec3(1, 2, 3));
  EXPECT_EQ(s->get_vector("v", Vec3::Zero()), Vec3(4, 5, 6));
  EXPECT_EQ(s->get_transform("to_world", Mat4::Identity())(0, 3), 1.0);
  // Absent parameters give the default and are remembered as known names.
  EXPECT_EQ(s->get_float("near_clip", 0.01), 0.01);
  EXPECT_EQ(s->get_integer("absent_i", 7), 7);
  EXPECT_FALSE(s->get_boolean("absent_b", false));
  EXPECT_EQ(s->get_string("absent_s", "dflt"), "dflt");
  EXPECT_EQ(s->get_rgb("absent_c", Vec3(1, 2, 3)), Vec3(1, 2, 3));
  EXPECT_EQ(s->find("absent"), nullptr);
  EXPECT_NO_THROW(s->check_all_used());
  EXPECT_NE(std::find(s->queried.begin(), s->queried.end(), "near_clip"), s->queried.end());
}

TEST(SceneNodeAccess, WrongKindIsAnErrorAtTheParameter) {
  const NodePtr s = first(R"(<sensor type="perspective">
  <string name="fov" value="wide"/>
  <float name="count" value="3"/>
  <rgb name="c" value="1, 1, 1"/>
  <bsdf type="diffuse" name="b"/>
</sensor>)");
  const InputError e = expect_input_error([&] { s->get_float("fov", 45.0); });
  EXPECT_EQ(e.where().line, 3);
  EXPECT_EQ(e.detail(), "parameter 'fov' of sensor 'perspective' must be a float, got a string");
  EXPECT_TRUE(contains(expect_input_error([&] { s->get_integer("count", 0); }).detail(),
                       "must be an integer, got a float"));
  EXPECT_TRUE(contains(expect_input_error([&] { s->get_float("c", 0); }).detail(),
                       "must be a float, got an rgb"));
  EXPECT_TRUE(contains(expect_input_error([&] { s->get_rgb("fov", Vec3::Zero()); }).detail(),
                       "must be an rgb or a float, got a string"));
  EXPECT_TRUE(contains(expect_input_error([&] { s->get_string("b", ""); }).detail(),
                       "must be a string, got an object (bsdf 'diffuse')"));
  EXPECT_TRUE(contains(expect_input_error([&] { s->get_transform("c", Mat4::Identity()); }).detail(),
                       "must be a transform, got an rgb"));
  EXPECT_TRUE(contains(expect_input_error([&] { s->get_boolean("count", false); }).detail(),
                       "must be a boolean, got a float"));
}

TEST(SceneNodeAccess, MissingRequiredParameterNamesNodeAndName) {
  const NodePtr s = first("<shape type=\"sphere\"/>");
  const InputError e = expect_input_error([&] { s->get_float("radius"); });
  EXPECT_EQ(e.where().line, 2);
  EXPECT_TRUE(contains(e.what(), "<string>:2:1: shape 'sphere': missing parameter 'radius'"))
      << e.what();
  EXPECT_TRUE(contains(expect_input_error([&] { s->get_string("mode"); }).detail(),
                       "missing parameter 'mode'"));
  EXPECT_TRUE(contains(expect_input_error([&] { s->get_filename("filename"); }).detail(),
                       "missing parameter 'filename'"));
}

TEST(SceneNodeAccess, GetFilenameReturnsTheResolvedPath) {
  testing::TempDir dir;
  dir.write("mesh.obj", "o m\n");
  const NodePtr scene = load_scene_string(
      R"(<scene version="3.0.0"><shape type="obj"><string name="filename" value="mesh.obj"/></shape></scene>)",
      dir.path());
  const NodePtr s = scene->children.at(0);
  EXPECT_EQ(fs::path(s->get_filename("filename")), dir.path() / "mesh.obj");
  EXPECT_NO_THROW(s->check_all_used());
}

TEST(SceneNodeAccess, FailFormats) {
  const NodePtr s = first(R"(<sensor type="perspective" id="cam">
  <float name="fov" value="400"/>
</sensor>)");
  EXPECT_EQ(s->describe(), "sensor 'perspective' id='cam' (<string>:2)");
  const InputError node_error = expect_input_error([&] { s->fail("needs a film"); });
  EXPECT_EQ(std::string(node_error.what()),
            "<string>:2:1: sensor 'perspective' id='cam': needs a film");
  const Param* fov = s->find("fov");
  ASSERT_NE(fov, nullptr);
  const InputError param_error = expect_input_error([&] { s->fail(*fov, "expected (0, 180)"); });
  EXPECT_EQ(std::string(param_error.what()),
            "<string>:3:3: parameter 'fov' of sensor 'perspective': expected (0, 180)");
}

// ---- Usage tracking --------------------------------------------------------

const char* kRectangle = R"(<shape type="rectangle">
  <transform name="to_world"><scale value="2"/></transform>
  <boolean name="flip_normals" value="true"/>
  <float name="foo" value="1"/>
</shape>)";

TEST(SceneNodeUsage, UnreadParameterIsAnErrorNamingItsLineAndTheKnownNames) {
  const NodePtr s = first(kRectangle);
  s->get_transform("to_world", Mat4::Identity());
  s->get_boolean("flip_normals", false);
  const InputError e = expect_input_error([&] { s->check_all_used(); });
  EXPECT_EQ(e.where().line, 5);
  EXPECT_EQ(e.detail(),
            "unused parameter 'foo' of shape 'rectangle'; this plugin reads: to_world, "
            "flip_normals");
}

TEST(SceneNodeUsage, PassesOnceEverythingIsRead) {
  const NodePtr s = first(kRectangle);
  s->get_transform("to_world", Mat4::Identity());
  s->get_boolean("flip_normals", false);
  s->get_float("foo", 0);
  EXPECT_NO_THROW(s->check_all_used());
}

TEST(SceneNodeUsage, NothingReadListsNoNames) {
  const NodePtr s = first(kRectangle);
  const InputError e = expect_input_error([&] { s->check_all_used(); });
  EXPECT_EQ(e.where().line, 3);
  EXPECT_EQ(e.detail(),
            "unused parameter 'to_world' of shape 'rectangle'; this plugin reads no parameters");
}

TEST(SceneNodeUsage, HasDoesNotCountAsReading) {
  const NodePtr s = first(R"(<shape type="sphere"><float name="radius" value="1"/></shape>)");
  EXPECT_TRUE(s->has("radius"));
  EXPECT_FALSE(s->has("center"));
  EXPECT_THROW(s->check_all_used(), InputError);
  s->get_float("radius");
  EXPECT_NO_THROW(s->check_all_used());
}

TEST(SceneNodeUsage, IntegerReadAsFloatCountsAsRead) {
  const NodePtr s = first(R"(<shape type="sphere"><integer name="n" value="1"/></shape>)");
  EXPECT_EQ(s->get_float("n", 0), 1.0);
  EXPECT_NO_THROW(s->check_all_used());
}

TEST(SceneNodeUsage, UnreadChildIsAnError) {
  const NodePtr s = first(R"(<shape type="sphere">
  <bsdf type="diffuse"/>
  <emitter type="area"/>
</shape>)");
  EXPECT_EQ(s->children_of("bsdf").size(), 1u);
  const InputError e = expect_input_error([&] { s->check_all_used(); });
  EXPECT_EQ(e.where().line, 4);
  EXPECT_EQ(e.detail(), "unused emitter 'area' inside shape 'sphere'; this plugin reads: <bsdf>");
  EXPECT_EQ(s->child_of("emitter")->type, "area");
  EXPECT_NO_THROW(s->check_all_used());
}

TEST(SceneNodeUsage, ChildOfAllowsAtMostOne) {
  const NodePtr s = first(R"(<sensor type="perspective">
  <film type="hdrfilm"/>
  <film type="hdrfilm"/>
</sensor>)");
  EXPECT_EQ(s->child_of("sampler"), nullptr);
  const InputError e = expect_input_error([&] { s->child_of("film"); });
  EXPECT_EQ(e.where().line, 4);
  EXPECT_TRUE(contains(e.detail(), "more than one film")) << e.what();
}

TEST(SceneNodeUsage, NamedObjectIsAParameter) {
  const NodePtr s = first(R"(<bsdf type="diffuse">
  <texture type="bitmap" name="reflectance"/>
</bsdf>)");
  EXPECT_THROW(s->check_all_used(), InputError);
  const Param* p = s->find("reflectance");
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->kind, ValueKind::Object);
  EXPECT_NO_THROW(s->check_all_used());
}

TEST(SceneNodeUsage, ChildrenOfMarksOnlyThatCategory) {
  const NodePtr scene = load_scene_string(R"(<scene version="3.0.0">
  <bsdf type="diffuse" id="w"/>
  <shape type="sphere"><ref id="w"/></shape>
  <shape type="cube"><ref id="w"/></shape>
</scene>)",
                                          fs::temp_directory_path());
  EXPECT_EQ(scene->children_of("shape").size(), 2u);
  const InputError e = expect_input_error([&] { scene->check_all_used(); });
  EXPECT_TRUE(contains(e.detail(), "unused bsdf 'diffuse' inside scene")) << e.what();
  EXPECT_EQ(scene->children_of("bsdf").size(), 1u);
  EXPECT_NO_THROW(scene->check_all_used());
  // A referenced node is one object: both shapes see the same node.
  EXPECT_EQ(scene->children[1]->children[0], scene->children[2]->children[0]);
}

// Where a child appears: a <ref> is named at the ref, not at the referenced
// object's definition; an object written inline at its own line.
TEST(SceneNodeUsage, ReferencedChildrenAreNamedAtTheirRef) {
  const NodePtr s = nth(R"(<bsdf type="diffuse" id="w"/>
  <bsdf type="conductor" id="m"/>
  <shape type="sphere">
    <ref id="w"/>
    <bsdf type="plastic"/>
    <ref name="coat" id="m"/>
  </shape>)",
                        2);
  ASSERT_EQ(s->children.size(), 2u);
  const SceneNode& w = *s->children[0];
  const SceneNode& plastic = *s->children[1];
  const SceneNode& m = *s->find("coat")->object;
  EXPECT_EQ(w.where.line, 2);  // the definition
  EXPECT_EQ(s->child_location(0).line, 5);
  EXPECT_FALSE(s->child_location(0) == w.where);  // referenced
  EXPECT_EQ(s->child_location(1).line, 6);
  EXPECT_TRUE(s->child_location(1) == plastic.where);  // written inline
  EXPECT_EQ(m.where.line, 3);
  const auto entries = s->entries_of("bsdf");
  ASSERT_EQ(entries.size(), 3u);
  EXPECT_EQ(entries[2].first.get(), &m);
  EXPECT_EQ(entries[2].second.line, 7);  // the named ref
  // The errors that name a child use that place.
  const InputError two = expect_input_error([&] { s->child_of("bsdf"); });
  EXPECT_EQ(two.where().line, 6);
  const NodePtr t = nth(R"(<bsdf type="diffuse" id="w"/>
  <shape type="sphere">
    <bsdf type="plastic"/>
    <ref name="second" id="w"/>
  </shape>)",
                        1);
  const InputError named = expect_input_error([&] { t->child_of("bsdf"); });
  EXPECT_EQ(named.where().line, 5);  // the named ref, not the definition on line 2
  // One object referenced twice: the second reference is the one too many.
  const NodePtr twice = nth(R"(<bsdf type="diffuse" id="w"/>
  <shape type="sphere">
    <ref id="w"/>
    <ref id="w"/>
  </shape>)",
                            1);
  const InputError dup = expect_input_error([&] { twice->child_of("bsdf"); });
  EXPECT_EQ(dup.where().line, 5);
  const NodePtr u = nth(R"(<emitter type="area" id="glow"/>
  <shape type="sphere">
    <ref id="glow"/>
  </shape>)",
                        1);
  const InputError unused = expect_input_error([&] { u->check_all_used(); });
  EXPECT_EQ(unused.where().line, 4);
  EXPECT_TRUE(contains(unused.detail(), "unused emitter 'area' inside shape 'sphere'")) << unused.what();
}

TEST(ValueKindNames, AllKinds) {
  EXPECT_STREQ(to_string(ValueKind::Float), "float");
  EXPECT_STREQ(to_string(ValueKind::Integer), "integer");
  EXPECT_STREQ(to_string(ValueKind::Boolean), "boolean");
  EXPECT_STREQ(to_string(ValueKind::String), "string");
  EXPECT_STREQ(to_string(ValueKind::Rgb), "rgb");
  EXPECT_STREQ(to_string(ValueKind::Point), "point");
  EXPECT_STREQ(to_string(ValueKind::Vector), "vector");
  EXPECT_STREQ(to_string(ValueKind::Transform), "transform");
  EXPECT_STREQ(to_string(ValueKind::Object), "object");
}

}  // namespace
}  // namespace lfsim::scenes
