// independent (and every other Mitsuba sampler name): lfsim's one sampler,
// an Owen-scrambled Sobol (0,2)-sequence padded per dimension pair
// (sampler.h), which is at least as good as each of them.
static const char* kDoc = R"(independent | stratified | multijitter | orthogonal | ldsampler | low_discrepancy  (sampler)
  sample_count   integer   samples per pixel (1..65536)             default 4
  seed           integer   seed of the scrambles (>= 0)              default 0
All names use lfsim's Owen-scrambled Sobol sampler; seeds are deterministic per (seed, pixel, sample, dimension).
Example: <sampler type="independent"><integer name="sample_count" value="64"/></sampler>)";

#include "lfsim/render/base/sensor.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {

// Mitsuba's other sampler names.
const char* const kAliases[] = {"stratified", "multijitter", "orthogonal", "ldsampler", "low_discrepancy"};

LFSIM_EXPORT_PLUGIN_ALIASES(SamplerSpec, "sampler", "independent", kAliases, kDoc,
                            [](const scenes::SceneNode& n, Builder&) {
  auto s = std::make_shared<SamplerSpec>();
  const long long spp = n.get_integer("sample_count", 4);
  if (spp < 1 || spp > 65536) n.fail(*n.find("sample_count"), "sample_count must lie in 1..65536");
  const long long seed = n.get_integer("seed", 0);
  if (seed < 0) n.fail(*n.find("seed"), "seed must be >= 0");
  s->sample_count = static_cast<int>(spp);
  s->seed = static_cast<std::uint64_t>(seed);
  return s;
});

}  // namespace lfsim::render
