// Mitsuba 3 scenes as Mitsuba 3 writes them (tests/scenes/mitsuba3/): its
// documentation scenes use $spp, $resx, $resy without a <default> and get
// them from `mitsuba -D`, and a <ref> may name an object defined further
// down. The loaded tree, in-process; the same scenes through the lfsim binary
// (renders, exit codes, messages) are in tests/render/mitsuba_compat_cli_test.cpp
// (test_scenes also runs in a sanitizer build without the binary).
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "lfsim/scenes/loader.h"
#include "scene_test_util.h"

namespace lfsim::scenes {
namespace {

namespace fs = std::filesystem;
using testing::expect_input_error;
using testing::TempDir;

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

const Param* find_param(const NodePtr& node, const std::string& name) {
  for (const Param& p : node->params)
    if (p.name == name) return &p;
  return nullptr;
}

NodePtr child(const NodePtr& node, const std::string& category) {
  for (const NodePtr& c : node->children)
    if (c->category == category) return c;
  ADD_FAILURE() << "no " << category << " in " << node->describe();
  return nullptr;
}

// ---- Parameters given only by -D -------------------------------------------

TEST(MitsubaDefines, DocSceneTakesEveryDefineWhereItsNameIsUsed) {
  LoadOptions options;
  options.defines = {{"spp", "4"}, {"resx", "24"}, {"resy", "16"}};
  const NodePtr scene = load_scene_file(kScenes / "doc_parameters.xml", options);
  const NodePtr sensor = child(scene, "sensor");
  ASSERT_TRUE(sensor);
  const NodePtr sampler = child(sensor, "sampler");
  const NodePtr film = child(sensor, "film");
  ASSERT_TRUE(sampler && film);
  ASSERT_TRUE(find_param(sampler, "sample_count") && find_param(film, "width") && find_param(film, "height"));
  EXPECT_EQ(find_param(sampler, "sample_count")->i, 4);
  EXPECT_EQ(find_param(film, "width")->i, 24);
  EXPECT_EQ(find_param(film, "height")->i, 16);
}

TEST(MitsubaDefines, DefineGivesANameInAnIncludedFileAndWinsOverItsDefault) {
  // As Mitsuba's documentation scenes: the main file uses $spp before the
  // included file that declares its default.
  TempDir dir;
  dir.write("include/common.xml", R"(<scene version="3.0.0">
	<default name="spp" value="64"/>
	<default name="res" value="32"/>
	<film type="hdrfilm">
		<integer name="width" value="$res"/>
	</film>
</scene>)");
  dir.write("main.xml", R"(<scene version="3.0.0">
	<sensor type="perspective">
		<sampler type="independent">
			<integer name="sample_count" value="$spp"/>
		</sampler>
		<include filename="include/common.xml"/>
	</sensor>
</scene>)");
  LoadOptions options;
  options.defines = {{"spp", "4"}, {"res", "8"}};
  const NodePtr sensor = child(load_scene_file(dir.path() / "main.xml", options), "sensor");
  ASSERT_TRUE(sensor);
  EXPECT_EQ(find_param(child(sensor, "sampler"), "sample_count")->i, 4);
  EXPECT_EQ(find_param(child(sensor, "film"), "width")->i, 8);
  // Without the define of spp, $spp comes before any default of it.
  options.defines = {{"res", "8"}};
  const InputError e = expect_input_error([&] { load_scene_file(dir.path() / "main.xml", options); });
  EXPECT_EQ(e.where().line, 4);
  EXPECT_TRUE(contains(e.what(), "undefined $spp")) << e.what();
}

TEST(MitsubaDefines, DefineOfADeclaredDefaultThatNothingUsesIsAnError) {
  LoadOptions options;
  options.defines = {{"unused", "1"}};
  const InputError e = expect_input_error([&] {
    load_scene_string(R"(<scene version="3.0.0">
  <default name="unused" value="0"/>
  <default name="spp" value="4"/>
  <sensor type="perspective"><sampler type="independent"><integer name="sample_count" value="$spp"/></sampler></sensor>
</scene>)",
                      fs::temp_directory_path(), options);
  });
  EXPECT_EQ(std::string(e.what()),
            "-D unused=1: the scene never uses $unused; expected a name the scene uses as $name (it uses: $spp; it "
            "declares defaults: unused, spp)");
}

// ---- References to objects defined later ------------------------------------

// Everything a plugin sees of a node, without source locations: category,
// type, id, parameters with their values, children, recursively.
void describe_tree(const SceneNode& n, std::ostringstream& os, int depth) {
  LFSIM_CHECK(depth < 100);
  os << n.category << ":" << n.type << "#" << n.id << "{";
  for (const Param& p : n.params) {
    os << p.name << "=" << to_string(p.kind) << "(" << p.f << "," << p.i << "," << p.b << "," << p.s << ","
       << p.v.transpose() << "," << p.m.reshaped().transpose() << ",";
    if (p.object) describe_tree(*p.object, os, depth + 1);
    os << ");";
  }
  for (const NodePtr& c : n.children) describe_tree(*c, os, depth + 1);
  os << "}";
}

// Each top-level object by its id (the two files order the top level
// differently), and the rest of the top level in order.
std::map<std::string, std::string> top_level(const NodePtr& scene) {
  std::map<std::string, std::string> out;
  int anonymous = 0;
  for (const NodePtr& c : scene->children) {
    std::ostringstream os;
    describe_tree(*c, os, 0);
    out[c->id.empty() ? "#" + std::to_string(anonymous++) : c->id] = os.str();
  }
  return out;
}

TEST(MitsubaRefs, ForwardReferencesLoadTheSameTreeAsTheOrderedScene) {
  const NodePtr forward = load_scene_file(kScenes / "forward_refs.xml");
  const NodePtr ordered = load_scene_file(kScenes / "forward_refs_ordered.xml");
  const std::map<std::string, std::string> a = top_level(forward), b = top_level(ordered);
  EXPECT_EQ(a.size(), 10u);  // integrator, sensor and 8 objects with ids
  EXPECT_EQ(a, b);
  // In the forward file every ref comes before its object's definition.
  const fs::path file = kScenes / "forward_refs.xml";
  for (const char* id : {"floor_material", "balls", "white", "checker_diffuse", "checks"})
    EXPECT_LT(line_of(file, std::string("<ref ") + (std::string(id) == "checks" ? "name=\"reflectance\" " : "") +
                                (std::string(id) == "floor_material" ? "name=\"bsdf\" " : "") + "id=\"" + id + "\""),
              line_of(file, std::string("id=\"") + id + "\">"))
        << id;
}

TEST(MitsubaRefs, ForwardReferenceSharesTheDefinedNode) {
  const NodePtr scene = load_scene_file(kScenes / "forward_refs.xml");
  std::map<std::string, NodePtr> by_id;
  for (const NodePtr& c : scene->children)
    if (!c->id.empty()) by_id[c->id] = c;
  ASSERT_TRUE(by_id.count("floor") && by_id.count("floor_material") && by_id.count("lamp") && by_id.count("balls"));
  const Param* bsdf = find_param(by_id["floor"], "bsdf");
  ASSERT_TRUE(bsdf);
  EXPECT_EQ(bsdf->object, by_id["floor_material"]);
  EXPECT_EQ(child(by_id["floor_material"], "bsdf"), by_id["checker_diffuse"]);
  EXPECT_EQ(find_param(by_id["checker_diffuse"], "reflectance")->object, by_id["checks"]);
  EXPECT_EQ(child(by_id["ball_instance"], "shape"), by_id["balls"]);
  // One node for "white", in the lamp and in the sphere of the shapegroup.
  EXPECT_EQ(child(by_id["lamp"], "bsdf"), by_id["white"]);
  EXPECT_EQ(child(child(by_id["balls"], "shape"), "bsdf"), by_id["white"]);
}

TEST(MitsubaRefs, ForwardReferenceIntoALaterIncludedFile) {
  TempDir dir;
  dir.write("materials.xml", R"(<scene version="3.0.0">
	<bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.8, 0.1, 0.1"/></bsdf>
</scene>)");
  dir.write("main.xml", R"(<scene version="3.0.0">
	<shape type="sphere" id="ball"><ref name="bsdf" id="red"/></shape>
	<include filename="materials.xml"/>
</scene>)");
  const NodePtr scene = load_scene_file(dir.path() / "main.xml");
  ASSERT_EQ(scene->children.size(), 2u);
  EXPECT_EQ(find_param(scene->children[0], "bsdf")->object, scene->children[1]);
  EXPECT_EQ(scene->children[1]->id, "red");
}

TEST(MitsubaRefs, RefToTheEnclosingObjectIsACycle) {
  const InputError e = expect_input_error([] {
    load_scene_string(R"(<scene version="3.0.0">
  <bsdf type="twosided" id="loop">
    <ref id="loop"/>
  </bsdf>
</scene>)",
                      fs::temp_directory_path());
  });
  EXPECT_EQ(e.where().line, 3);
  EXPECT_TRUE(contains(e.what(), "reference cycle: 'loop' (<string>:2:3) -> 'loop' (<string>:2:3)")) << e.what();
}

}  // namespace
}  // namespace lfsim::scenes
