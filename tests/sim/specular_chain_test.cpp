// auto's choice on the built-in mirror rig and on the hidden-light box: the
// pilot weighs direct, which follows mirrors and glass as specular chains,
// against path, and says why. An empty shard (more shards than views) makes
// simulate choose the integrator without rendering a view.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "lfsim/sim/rig.h"
#include "lfsim/sim/simulate.h"
#include "scratch_dir.h"

namespace lfsim::sim {
namespace {

SimulateReport choice_only(const std::string& rig_name, const std::string& integrator, int spp = 0) {
  Rig rig = load_rig(rig_name);
  apply_overrides(rig, spp, integrator);
  const test::ScratchDir dir("specular_chain_" + rig_name);
  SimulateOptions o;
  o.output = dir.path() / "ds";
  o.threads = 2;
  o.quiet = true;
  o.progress = false;
  o.shard_count = static_cast<int>(rig.views.size()) + 1;
  o.shard = o.shard_count;
  const SimulateReport r = simulate(rig, o);
  EXPECT_EQ(r.views_rendered, 0);
  std::printf("[specular chain] %s, %s at %d spp: %s -> %s\n", rig_name.c_str(), integrator.c_str(),
              rig.render.spp, r.reason.c_str(), r.integrator.c_str());
  return r;
}

// The mirror rig renders with direct: its facets are followed as specular
// chains, and the frame tags and the tags in the facets get direct light.
TEST(SpecularChainRig, MirrorRigRendersWithDirect) {
  const SimulateReport r = choice_only("tagroom-mirrors", "");
  EXPECT_EQ(r.integrator, "direct") << r.reason;
}

// auto on the mirror rig's scene no longer sends it to path for its mirrors:
// it runs the pilot, names the specular chains and the indirect light direct
// leaves out, and decides by the expected error and the rays counted. On the
// tag room (white walls, one ceiling panel) half the light is indirect, so
// for an image (relMSE) path wins at the rig's samples, as it does in the
// tag room without mirrors.
TEST(SpecularChainRig, AutoWeighsDirectWithChainsOnTheMirrorRig) {
  for (int spp : {0 /* the rig's */, 1}) {
    const SimulateReport r = choice_only("tagroom-mirrors", "auto", spp);
    EXPECT_NE(r.reason.find("pilot"), std::string::npos) << r.reason;
    EXPECT_NE(r.reason.find("specular chains"), std::string::npos) << r.reason;
    EXPECT_NE(r.reason.find("indirect light"), std::string::npos) << r.reason;
    EXPECT_EQ(r.reason.find("is a mirror or smooth glass"), std::string::npos) << "the old blanket rule: " << r.reason;
    // One sample: path's variance outweighs the indirect light direct misses.
    if (spp == 1) {
      EXPECT_EQ(r.integrator, "direct") << r.reason;
    }
  }
}

// mybox hides its light in a shade: almost everything the camera sees is lit
// indirectly, and its glass pillar's caustics need path.
TEST(SpecularChainRig, AutoPicksPathOnTheHiddenLightBox) {
  const SimulateReport r = choice_only("mybox-grid", "auto");
  EXPECT_EQ(r.integrator, "path") << r.reason;
  EXPECT_NE(r.reason.find("auto chose path"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("which direct leaves out"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("specular chains"), std::string::npos) << r.reason;
}

}  // namespace
}  // namespace lfsim::sim
