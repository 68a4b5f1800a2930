// Loader: defaults and $name substitution, include, id/ref, filename
// resolution and the built-in scene lookup.
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>

#include "lfsim/scenes/loader.h"
#include "scene_test_util.h"

namespace lfsim::scenes {
namespace {

namespace fs = std::filesystem;
using testing::expect_input_error;
using testing::TempDir;

NodePtr load(const std::string& xml, const LoadOptions& options = {}) {
  return load_scene_string(xml, fs::temp_directory_path(), options);
}

const Param& param(const NodePtr& node, const std::string& name) {
  for (const Param& p : node->params)
    if (p.name == name) return p;
  ADD_FAILURE() << "no parameter " << name << " in " << node->describe();
  static const Param none;
  return none;
}

bool contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

// ---- Defaults --------------------------------------------------------------

const char* kDefaults = R"(<scene version="3.0.0">
  <default name="spp" value="64"/>
  <default name="res" value="R"/>
  <default name="res_x" value="640"/>
  <default name="kind" value="sphere"/>
  <default name="twice" value="$spp$spp"/>
  <sampler type="independent">
    <integer name="sample_count" value="$spp"/>
  </sampler>
  <shape type="$kind">
    <string name="a" value="img_$res_x.png"/>
    <string name="b" value="$res-x"/>
    <string name="c" value="cost $5 and a lone $"/>
    <string name="d" value="$twice"/>
  </shape>
</scene>)";

TEST(LoaderDefaults, SubstitutedInAnyAttributeWithTheLongestName) {
  const NodePtr scene = load(kDefaults);
  ASSERT_EQ(scene->children.size(), 2u);
  EXPECT_EQ(param(scene->children[0], "sample_count").i, 64);
  const NodePtr shape = scene->children[1];
  EXPECT_EQ(shape->type, "sphere");
  EXPECT_EQ(param(shape, "a").s, "img_640.png");  // $res_x, not $res followed by "_x"
  EXPECT_EQ(param(shape, "b").s, "R-x");
  EXPECT_EQ(param(shape, "c").s, "cost $5 and a lone $");
  EXPECT_EQ(param(shape, "d").s, "6464");
}

TEST(LoaderDefaults, DefinesOverrideDeclaredDefaults) {
  LoadOptions options;
  options.defines["spp"] = "16";
  options.defines["kind"] = "cube";
  const NodePtr scene = load(kDefaults, options);
  EXPECT_EQ(param(scene->children[0], "sample_count").i, 16);
  EXPECT_EQ(scene->children[1]->type, "cube");
  // A default declared in terms of another sees the override.
  EXPECT_EQ(param(scene->children[1], "d").s, "1616");
}

TEST(LoaderDefaults, DefineThatNoNameUsesIsAnError) {
  LoadOptions options;
  options.defines["sppp"] = "16";
  const InputError e = expect_input_error([&] { load(kDefaults, options); });
  EXPECT_EQ(std::string(e.what()),
            "-D sppp=16: the scene never uses $sppp; expected a name the scene uses as $name (it uses: $spp, $kind, "
            "$res_x, $res, $twice; it declares defaults: spp, res, res_x, kind, twice)");
}

TEST(LoaderDefaults, DefineGivesANameWithoutADefault) {
  LoadOptions options;
  options.defines["count"] = "12";
  const NodePtr scene = load(R"(<scene version="3.0.0">
  <sampler type="independent"><integer name="sample_count" value="$count"/></sampler>
</scene>)",
                             options);
  EXPECT_EQ(param(scene->children[0], "sample_count").i, 12);
}

TEST(LoaderDefaults, UndefinedNameIsAnErrorAtItsLine) {
  const InputError e = expect_input_error([] {
    load(R"(<scene version="3.0.0">
  <default name="spp" value="64"/>
  <sampler type="independent">
    <integer name="sample_count" value="$sppx"/>
  </sampler>
</scene>)");
  });
  EXPECT_EQ(e.where().line, 4);
  EXPECT_TRUE(contains(e.what(), "undefined $sppx")) << e.what();
  EXPECT_TRUE(contains(e.what(), "declared so far: spp")) << e.what();
}

const char* kUseBeforeDefault = R"(<scene version="3.0.0">
  <sampler type="$spp"/>
  <default name="spp" value="64"/>
</scene>)";

TEST(LoaderDefaults, UseBeforeDeclarationIsUndefinedWithoutADefine) {
  const InputError e = expect_input_error([&] { load(kUseBeforeDefault); });
  EXPECT_EQ(e.where().line, 2);
  EXPECT_TRUE(contains(e.what(), "undefined $spp")) << e.what();
  EXPECT_TRUE(contains(e.what(), "(declared so far: none; defined: none)")) << e.what();
}

TEST(LoaderDefaults, DefineGivesANameUsedBeforeItsDefault) {
  LoadOptions options;
  options.defines["spp"] = "8";
  EXPECT_EQ(load(kUseBeforeDefault, options)->children[0]->type, "8");
}

TEST(LoaderDefaults, DeclaredTwiceInOneFileIsAnError) {
  const InputError e = expect_input_error([] {
    load(R"(<scene version="3.0.0">
  <default name="spp" value="64"/>
  <default name="spp" value="32"/>
</scene>)");
  });
  EXPECT_EQ(e.where().line, 3);
  EXPECT_TRUE(contains(e.what(), "first at <string>:2:")) << e.what();
}

TEST(LoaderDefaults, NameMustBeAnIdentifier) {
  const InputError e = expect_input_error(
      [] { load("<scene version=\"3.0.0\"><default name=\"a-b\" value=\"1\"/></scene>"); });
  EXPECT_TRUE(contains(e.what(), "default name 'a-b' cannot be used as $name")) << e.what();
}

// ---- Include ---------------------------------------------------------------

TEST(LoaderInclude, SplicesChildrenInPlaceAndSharesIdsAndDefaults) {
  TempDir dir;
  dir.write("parts/objects.xml", R"(<scene version="3.0.0">
  <default name="radius" value="0.5"/>
  <bsdf type="diffuse" id="white"/>
  <shape type="sphere" id="ball">
    <float name="radius" value="$radius"/>
    <float name="scale" value="$scale"/>
  </shape>
  <include filename="more.xml"/>
</scene>)");
  dir.write("parts/more.xml", R"(<scene version="3.0.0">
  <emitter type="point"/>
</scene>)");
  const fs::path main = dir.write("main.xml", R"(<scene version="3.0.0">
  <default name="scale" value="3"/>
  <default name="radius" value="7"/>
  <integrator type="path"/>
  <include filename="parts/objects.xml"/>
  <shape type="rectangle">
    <ref name="bsdf" id="white"/>
  </shape>
</scene>)");
  const NodePtr scene = load_scene_file(main);
  ASSERT_EQ(scene->children.size(), 5u);
  EXPECT_EQ(scene->child_used.size(), 5u);
  EXPECT_EQ(scene->children[0]->category, "integrator");
  EXPECT_EQ(scene->children[1]->category, "bsdf");
  EXPECT_EQ(scene->children[2]->id, "ball");
  EXPECT_EQ(scene->children[3]->category, "emitter");
  EXPECT_EQ(scene->children[4]->type, "rectangle");
  // The includer's declaration comes first and wins; defaults cross files.
  EXPECT_EQ(param(scene->children[2], "radius").f, 7.0);
  EXPECT_EQ(param(scene->children[2], "scale").f, 3.0);
  // The ref in the main file finds the id from the included file.
  EXPECT_EQ(param(scene->children[4], "bsdf").object, scene->children[1]);
  // Locations inside an included file name that file.
  EXPECT_EQ(fs::path(scene->children[2]->where.file).filename(), "objects.xml");
  EXPECT_EQ(scene->children[2]->where.line, 4);
  EXPECT_EQ(fs::path(scene->children[3]->where.file).filename(), "more.xml");
  EXPECT_EQ(scene->children[3]->where.line, 2);
  EXPECT_EQ(fs::path(scene->children[4]->where.file).filename(), "main.xml");
}

TEST(LoaderInclude, IncludeInsideAnObjectAddsToThatObject) {
  TempDir dir;
  dir.write("params.xml", R"(<scene version="3.0.0">
  <float name="radius" value="2"/>
</scene>)");
  const fs::path main = dir.write("main.xml", R"(<scene version="3.0.0">
  <shape type="sphere"><include filename="params.xml"/></shape>
</scene>)");
  EXPECT_EQ(param(load_scene_file(main)->children.at(0), "radius").f, 2.0);
}

TEST(LoaderInclude, ErrorsInsideAnIncludedFileNameThatFile) {
  TempDir dir;
  dir.write("sub/bad.xml", "<scene version=\"3.0.0\">\n\n  <shape type=\"sphere\">\n"
                           "    <float name=\"radius\" value=\"x\"/>\n  </shape>\n</scene>\n");
  const fs::path main = dir.write("main.xml", R"(<scene version="3.0.0">
  <include filename="sub/bad.xml"/>
</scene>)");
  const InputError e = expect_input_error([&] { load_scene_file(main); });
  EXPECT_EQ(e.where().file, (dir.path() / "sub/bad.xml").string());
  EXPECT_EQ(e.where().line, 4);
}

TEST(LoaderInclude, CycleIsAnError) {
  TempDir dir;
  dir.write("b.xml", R"(<scene version="3.0.0">
  <include filename="a.xml"/>
</scene>)");
  const fs::path a = dir.write("a.xml", R"(<scene version="3.0.0">
  <include filename="b.xml"/>
</scene>)");
  const InputError e = expect_input_error([&] { load_scene_file(a); });
  EXPECT_EQ(fs::path(e.where().file).filename(), "b.xml");
  EXPECT_EQ(e.where().line, 2);
  EXPECT_TRUE(contains(e.what(), "include cycle: a.xml -> b.xml -> a.xml")) << e.what();
}

TEST(LoaderInclude, SelfIncludeIsACycle) {
  TempDir dir;
  const fs::path a = dir.write("a.xml", R"(<scene version="3.0.0">
  <include filename="./a.xml"/>
</scene>)");
  EXPECT_TRUE(contains(expect_input_error([&] { load_scene_file(a); }).what(), "include cycle"));
}

TEST(LoaderInclude, SameFileTwiceIsNotACycle) {
  TempDir dir;
  dir.write("part.xml", R"(<scene version="3.0.0">
  <default name="r" value="1"/>
  <shape type="sphere"><float name="radius" value="$r"/></shape>
</scene>)");
  const fs::path main = dir.write("main.xml", R"(<scene version="3.0.0">
  <include filename="part.xml"/>
  <include filename="part.xml"/>
</scene>)");
  EXPECT_EQ(load_scene_file(main)->children.size(), 2u);
}

TEST(LoaderInclude, MissingFileNamesThePathTried) {
  TempDir dir;
  const fs::path main = dir.write("main.xml", "<scene version=\"3.0.0\">\n\n"
                                              "  <include filename=\"nope.xml\"/>\n</scene>");
  const InputError e = expect_input_error([&] { load_scene_file(main); });
  EXPECT_EQ(e.where().line, 3);
  EXPECT_TRUE(contains(e.what(), (dir.path() / "nope.xml").string())) << e.what();
}

TEST(LoaderInclude, IncludedRootMustBeAScene) {
  TempDir dir;
  dir.write("part.xml", "<shape type=\"sphere\"/>");
  const fs::path main =
      dir.write("main.xml", "<scene version=\"3.0.0\">\n<include filename=\"part.xml\"/>\n</scene>");
  const InputError e = expect_input_error([&] { load_scene_file(main); });
  EXPECT_EQ(fs::path(e.where().file).filename(), "part.xml");
  EXPECT_TRUE(contains(e.what(), "root element is <shape> (included from ")) << e.what();
  EXPECT_TRUE(contains(e.what(), "main.xml:2:1)")) << e.what();
}

// ---- Ids and refs ----------------------------------------------------------

TEST(LoaderRefs, NamedAndUnnamedRefsShareTheObject) {
  const NodePtr scene = load(R"(<scene version="3.0.0">
  <bsdf type="diffuse" id="white">
    <texture type="checkerboard" name="reflectance" id="checks"/>
  </bsdf>
  <shape type="sphere"><ref name="bsdf" id="white"/></shape>
  <shape type="cube"><ref id="white"/></shape>
  <bsdf type="twosided"><ref name="nested" id="checks"/></bsdf>
</scene>)");
  ASSERT_EQ(scene->children.size(), 4u);
  const NodePtr white = scene->children[0];
  EXPECT_EQ(white->id, "white");
  const Param& named = param(scene->children[1], "bsdf");
  EXPECT_EQ(named.kind, ValueKind::Object);
  EXPECT_EQ(named.object, white);
  EXPECT_EQ(named.where.line, 5);
  ASSERT_EQ(scene->children[2]->children.size(), 1u);
  EXPECT_EQ(scene->children[2]->children[0], white);
  EXPECT_EQ(scene->children[2]->child_used.size(), 1u);
  // A nested object's id is registered too.
  EXPECT_EQ(param(scene->children[3], "nested").object, param(white, "reflectance").object);
  // Plugins find a named BSDF by its category, as Mitsuba does (its own
  // scenes write <ref name="bsdf" id="..."/>); textures stay named parameters.
  EXPECT_EQ(scene->children[1]->child_of("bsdf"), white);
  EXPECT_TRUE(param(scene->children[1], "bsdf").used);
  EXPECT_EQ(white->child_of("texture"), nullptr);
}

TEST(LoaderRefs, UnknownIdListsTheKnownIds) {
  const InputError e = expect_input_error([] {
    load(R"(<scene version="3.0.0">
  <bsdf type="diffuse" id="white"/>
  <bsdf type="diffuse" id="black"/>
  <shape type="sphere"><ref id="gray"/></shape>
</scene>)");
  });
  EXPECT_EQ(e.where().line, 4);
  EXPECT_TRUE(contains(e.what(), "unknown id 'gray'")) << e.what();
  EXPECT_TRUE(contains(e.what(), "white, black")) << e.what();
}

TEST(LoaderRefs, ReferenceBeforeDefinitionIsResolved) {
  const NodePtr scene = load(R"(<scene version="3.0.0">
  <shape type="sphere"><ref id="white"/></shape>
  <bsdf type="diffuse" id="white"/>
</scene>)");
  ASSERT_EQ(scene->children.size(), 2u);
  EXPECT_EQ(scene->children[0]->child_of("bsdf"), scene->children[1]);
  // Where the child appears is the ref, not the definition.
  EXPECT_EQ(scene->children[0]->child_location(0).line, 2);
}

TEST(LoaderRefs, DuplicateIdIsAnErrorNamingTheFirst) {
  const InputError e = expect_input_error([] {
    load(R"(<scene version="3.0.0">
  <bsdf type="diffuse" id="white"/>
  <shape type="sphere">
    <bsdf type="conductor" id="white"/>
  </shape>
</scene>)");
  });
  EXPECT_EQ(e.where().line, 4);
  EXPECT_TRUE(contains(e.what(), "duplicate id 'white'; first defined at <string>:2:3")) << e.what();
}

TEST(LoaderRefs, RefToTheEnclosingObjectIsAnError) {
  const InputError e = expect_input_error([] {
    load(R"(<scene version="3.0.0">
  <bsdf type="twosided" id="loop">
    <ref id="loop"/>
  </bsdf>
</scene>)");
  });
  EXPECT_EQ(e.where().line, 3);
  EXPECT_TRUE(contains(e.what(), "reference cycle: 'loop' (<string>:2:3) -> 'loop'")) << e.what();
}

TEST(LoaderRefs, RefAtSceneLevelIsAnError) {
  const InputError e = expect_input_error([] {
    load("<scene version=\"3.0.0\"><bsdf type=\"diffuse\" id=\"w\"/><ref id=\"w\"/></scene>");
  });
  EXPECT_TRUE(contains(e.what(), "<ref> directly inside <scene>")) << e.what();
}

// ---- Filenames -------------------------------------------------------------

TEST(LoaderFilename, ResolvedAgainstTheContainingFilesFolder) {
  TempDir dir;
  dir.write("meshes/a.obj", "o a\n");
  dir.write("parts/meshes/b.obj", "o b\n");
  dir.write("parts/objects.xml", R"(<scene version="3.0.0">
  <shape type="obj"><string name="filename" value="meshes/b.obj"/></shape>
</scene>)");
  const fs::path main = dir.write("main.xml", R"(<scene version="3.0.0">
  <shape type="obj"><string name="filename" value="meshes/a.obj"/></shape>
  <include filename="parts/objects.xml"/>
  <shape type="obj"><string name="filename" value="../)" +
                                                  dir.path().filename().string() +
                                                  R"(/meshes/a.obj"/></shape>
</scene>)");
  const NodePtr scene = load_scene_file(main);
  ASSERT_EQ(scene->children.size(), 3u);
  const fs::path a = (dir.path() / "meshes/a.obj").lexically_normal();
  EXPECT_EQ(fs::path(param(scene->children[0], "filename").s), a);
  EXPECT_TRUE(fs::path(param(scene->children[0], "filename").s).is_absolute());
  EXPECT_EQ(fs::path(param(scene->children[1], "filename").s),
            (dir.path() / "parts/meshes/b.obj").lexically_normal());
  EXPECT_EQ(fs::path(param(scene->children[2], "filename").s), a);  // normalised
  // Other string parameters are left alone.
  const NodePtr other = load_scene_string(
      R"(<scene version="3.0.0"><shape type="obj"><string name="file" value="meshes/a.obj"/></shape></scene>)",
      dir.path());
  EXPECT_EQ(param(other->children.at(0), "file").s, "meshes/a.obj");
}

TEST(LoaderFilename, StringsResolveAgainstBaseDir) {
  TempDir dir;
  dir.write("tex.png", "not really a png");
  const NodePtr scene = load_scene_string(R"(<scene version="3.0.0">
  <texture type="bitmap"><string name="filename" value="tex.png"/></texture>
</scene>)",
                                          dir.path());
  EXPECT_EQ(fs::path(param(scene->children.at(0), "filename").s),
            (dir.path() / "tex.png").lexically_normal());
}

TEST(LoaderFilename, MissingFileIsAnErrorNamingThePathTried) {
  TempDir dir;
  const InputError e = expect_input_error([&] {
    load_scene_string(R"(<scene version="3.0.0">
  <texture type="bitmap">
    <string name="filename" value="textures/missing.png"/>
  </texture>
</scene>)",
                      dir.path());
  });
  EXPECT_EQ(e.where().line, 3);
  EXPECT_TRUE(contains(e.what(), (dir.path() / "textures/missing.png").string())) << e.what();
}

TEST(LoaderFilename, ADirectoryIsNotAFile) {
  TempDir dir;
  fs::create_directories(dir.path() / "folder");
  const InputError e = expect_input_error([&] {
    load_scene_string(
        R"(<scene version="3.0.0"><shape type="obj"><string name="filename" value="folder"/></shape></scene>)",
        dir.path());
  });
  EXPECT_TRUE(contains(e.what(), "file not found")) << e.what();
}

TEST(LoaderFile, MissingSceneFile) {
  const InputError e = expect_input_error([] { load_scene_file("/nonexistent/scene.xml"); });
  EXPECT_TRUE(contains(e.what(), "/nonexistent/scene.xml")) << e.what();
}

TEST(LoaderFile, LocationsNameTheFileAsGiven) {
  TempDir dir;
  const fs::path path = dir.write("s.xml", "<scene version=\"3.0.0\">\n  <shap type=\"x\"/>\n</scene>");
  const InputError e = expect_input_error([&] { load_scene_file(path); });
  EXPECT_EQ(std::string(e.what()).rfind(path.string() + ":2:3: unknown tag <shap>", 0), 0u)
      << e.what();
}

// ---- Built-in scenes -------------------------------------------------------

TEST(BuiltinScenes, NamesMatchTheSceneFolderAndResolve) {
  std::vector<std::string> expected;
  for (const auto& entry : fs::directory_iterator(LFSIM_SCENE_DIR))
    if (entry.path().extension() == ".xml") expected.push_back(entry.path().stem().string());
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(builtin_scene_names(), expected);
  for (const std::string& name : builtin_scene_names()) {
    const fs::path path = builtin_scene_path(name);
    EXPECT_EQ(path, fs::path(LFSIM_SCENE_DIR) / (name + ".xml"));
    EXPECT_EQ(resolve_scene_argument(name), path);
    // Every built-in scene is valid input for the loader. The light-field
    // scenes name a slab the user builds (-D slab=...); the loader only
    // resolves that name to an existing file, so any existing file will do.
    LoadOptions options;
    std::ifstream in(path);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (text.find("<default name=\"slab\"") != std::string::npos) options.defines["slab"] = path.string();
    EXPECT_NO_THROW(load_scene_file(path, options)) << name;
  }
}

TEST(BuiltinScenes, UnknownNameOrMissingFileIsAnError) {
  EXPECT_TRUE(builtin_scene_path("no_such_scene").empty());
  EXPECT_TRUE(builtin_scene_path("").empty());
  const InputError e = expect_input_error([] { resolve_scene_argument("no_such_scene"); });
  EXPECT_TRUE(contains(e.what(), "scene 'no_such_scene' is neither a file nor a built-in scene "
                                 "(built-in: "))
      << e.what();
}

TEST(BuiltinScenes, AnExistingFileIsTakenAsIs) {
  TempDir dir;
  const fs::path path = dir.write("mine.xml", "<scene version=\"3.0.0\"/>");
  EXPECT_EQ(resolve_scene_argument(path.string()), path);
}

}  // namespace
}  // namespace lfsim::scenes
