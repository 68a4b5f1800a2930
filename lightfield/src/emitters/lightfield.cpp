// lightfield: an emitter on a shape whose radiance is a captured light field
// (docs/lightfield.md "The light-field emitter"). A ray that reaches the
// shape's front side gets the slab's radiance for that ray, looked up by a
// novel-view method; a ray outside the captured rays' coverage gets
// `fallback`. The slab is opened once per file and shared (mapped, read
// only); lookups take no lock.
static const char* kDoc = R"(lightfield  (emitter, nested in a shape)
  filename     string   a light slab (lfsim lightfield build), or a folder: an lfsim dataset (truth
                        poses, else its calibration gated by the pose covariances), a COLMAP text
                        model or an HCI benchmark scene, built into a slab when the scene loads   required
  method       string   nearest, nearest-kdtree, quadrilinear, blend or refocus (the methods of
                        lfsim lightfield render that need no pass over a whole image)   default quadrilinear
  scale        float    factor on the slab's radiance (its pixels decoded to linear)     default 1
  fallback     rgb | float | "nearest"  radiance of rays outside the captured rays' coverage, or
                        the string nearest: the nearest captured data, as lfsim lightfield render
                        fills such pixels (either way counted and reported after the render)  default 0
  focal_depth  float    the focal plane's depth along the slab's normal, metres            default the slab's
A ray (origin o, direction d) that reaches the shape from its front is the line o + t d: its
crossings of the slab's camera plane and focal plane give (s, t, u, v), whatever the shape's
place and the camera's pose. Light sampling samples the shape's area, with the slab's radiance
along the line from the shading point through the sampled point.
Example: <shape type="rectangle"><emitter type="lightfield"><string name="filename" value="redball.slab"/>
  <string name="method" value="quadrilinear"/></emitter></shape>)";

#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>
#include <unistd.h>
#include <vector>

#include "lfsim/core/error.h"
#include "lfsim/lightfield/build.h"
#include "lfsim/lightfield/capture.h"
#include "lfsim/lightfield/ray_lookup.h"
#include "lfsim/render/base/emitter.h"
#include "lfsim/render/base/shape.h"
#include "lfsim/render/registry.h"

namespace lfsim::lightfield {
namespace {

namespace fs = std::filesystem;
using render::Color;
using render::SurfaceInteraction;

// A folder becomes a slab in the system's temporary folder, opened and
// unlinked at once: the mapping keeps its pages, nothing is left behind.
std::shared_ptr<const LightField> slab_from_folder(const fs::path& folder, std::optional<double> focal_depth) {
  const bool dataset = fs::exists(folder / "dataset.json");
  Capture capture;
  if (dataset && fs::exists(folder / "truth.json")) {
    capture = capture_from_dataset(folder, PoseSource::kTruth);
  } else if (dataset) {
    capture = capture_from_dataset(folder, PoseSource::kCalibration);
    const CovarianceGate g = covariance_gate(folder, {}, 0.5, focal_depth, capture);
    if (!g.passed) {
      std::string why;
      for (const std::string& r : g.refused) why += "\n  " + r;
      throw InputError(folder.string() + ": the calibration's pose uncertainty is too large for a light field (" +
                       g.summary + "):" + why + "\nbuild the slab with `lfsim lightfield build` to choose otherwise");
    }
  } else {
    capture = capture_from_folder(folder);
  }
  std::error_code ec;
  const std::string pattern = (fs::temp_directory_path(ec) / "lfsim-emitter-XXXXXX").string();
  std::vector<char> name(pattern.begin(), pattern.end());
  name.push_back('\0');
  const int fd = mkstemp(name.data());
  if (fd < 0)
    throw InputError(folder.string() + ": cannot create a temporary file in " + fs::temp_directory_path(ec).string() +
                     " for its light field");
  close(fd);
  const fs::path made(name.data()), tmp = made.string() + ".slab";
  try {
    fs::rename(made, tmp);
    BuildOptions o;
    o.focal_depth = focal_depth;
    build_slab(capture, tmp, o);
    auto lf = std::make_shared<const LightField>(LightField::open(tmp));
    fs::remove(tmp);  // the mapping keeps the pages
    return lf;
  } catch (...) {
    fs::remove(made, ec);
    fs::remove(tmp, ec);
    throw;
  }
}

// What identifies a light field's input: its path, and the modification
// times and sizes of the file or of a folder's files that the build reads.
std::string input_key(const fs::path& path, std::optional<double> focal_depth) {
  std::error_code ec;
  fs::path canonical = fs::weakly_canonical(path, ec);
  if (ec || canonical.empty()) canonical = fs::absolute(path, ec).lexically_normal();
  std::string key = canonical.string();
  const auto stamp = [&](const fs::path& f) {
    std::error_code e;
    const auto t = fs::last_write_time(f, e);
    const auto n = fs::is_regular_file(f, e) ? fs::file_size(f, e) : 0;
    key += "|" + f.filename().string() + ":" + std::to_string(t.time_since_epoch().count()) + ":" + std::to_string(n);
  };
  stamp(canonical);
  if (fs::is_directory(canonical, ec)) {
    for (const char* f : {"dataset.json", "truth.json", "calibration.json", "cameras.txt", "images.txt", "parameters.cfg"})
      stamp(canonical / f);
    char depth[64];
    std::snprintf(depth, sizeof depth, "|focal %.17g", focal_depth.value_or(-1.0));
    key += depth;
  }
  return key;
}

// One LightField per input (and focal depth, for folders) for the whole
// process while any scene holds it. Loading happens when a scene is built,
// never while rendering: the lock is not on the render path.
std::shared_ptr<const LightField> open_shared(const fs::path& path, std::optional<double> focal_depth) {
  static std::mutex mutex;
  static std::map<std::string, std::weak_ptr<const LightField>> cache;
  const std::string key = input_key(path, focal_depth);
  std::lock_guard<std::mutex> lock(mutex);
  for (auto it = cache.begin(); it != cache.end();) it = it->second.expired() ? cache.erase(it) : std::next(it);
  if (auto it = cache.find(key); it != cache.end())
    if (auto lf = it->second.lock()) return lf;
  std::error_code ec;
  std::shared_ptr<const LightField> lf = fs::is_directory(path, ec) ? slab_from_folder(path, focal_depth)
                                                                    : std::make_shared<const LightField>(LightField::open(path));
  cache[key] = lf;
  return lf;
}

class LightFieldEmitter final : public render::ShapeEmitter {
 public:
  // fill: uncovered rays get the nearest data (scaled) instead of `fallback`.
  LightFieldEmitter(std::shared_ptr<const LightField> lf, const RayOptions& options, double scale, Color fallback,
                    bool fill, std::string label)
      : lookup_(std::move(lf), options), scale_(scale), fallback_(fallback), fill_(fill), label_(std::move(label)) {
    // The slab's mean radiance over its unmasked pixels, for emits().
    const auto& lut = srgb_decode_table();
    double sum = 0;
    std::uint64_t n = 0;
    for (const ViewData& v : lookup_.light_field().views())
      for (std::size_t i = 0; i < std::size_t(v.camera.width) * v.camera.height; i += 7)
        if (v.rgba[i * 4 + 3]) {
          sum += lut[v.rgba[i * 4]] + lut[v.rgba[i * 4 + 1]] + lut[v.rgba[i * 4 + 2]];
          ++n;
        }
    mean_radiance_ = n ? scale_ * sum / (3.0 * n) : 0.0;
  }

  std::string what() const override { return "a lightfield emitter"; }
  // Light samples (toward a shading point) and rays that reached the shape
  // are counted apart: the note speaks of each.
  Color radiance(const Vec3& p, const Vec3& d, bool light_sample) const override {
    return lookup(p, d, light_sample ? 1 : 0, nullptr);
  }
  int coverage(const SurfaceInteraction& l) const override {
    if (l.ng.dot(l.wi) <= 0) return -1;
    bool covered = false;
    lookup(l.p, -l.wi, -1, &covered);
    return covered ? 1 : 0;
  }
  bool emits() const override {
    return (mean_radiance_ > 0 || (!fill_ && (fallback_ > 0).any())) && shape() && shape()->area() > 0;
  }
  std::string take_note() const override {
    std::uint64_t n[2] = {0, 0}, out[2] = {0, 0};
    for (Counts& c : counts_)
      for (int k = 0; k < 2; ++k) {
        n[k] += c.rays[k].exchange(0);
        out[k] += c.uncovered[k].exchange(0);
      }
    if (out[0] == 0 && out[1] == 0) return {};
    const char* given = fill_ ? "the nearest captured data (fallback nearest)" : "the fallback radiance";
    std::string note = "lightfield emitter '" + label_ + "' on shape '" + (shape() ? shape()->name : "?") + "': ";
    char buf[256];
    std::snprintf(buf, sizeof buf, "%llu of %llu rays that reached it (%.2f %%)", static_cast<unsigned long long>(out[0]),
                  static_cast<unsigned long long>(n[0]), 100.0 * out[0] / std::max<std::uint64_t>(n[0], 1));
    note += buf;
    std::snprintf(buf, sizeof buf, " and %llu of %llu light samples toward shading points (%.2f %%)",
                  static_cast<unsigned long long>(out[1]), static_cast<unsigned long long>(n[1]),
                  100.0 * out[1] / std::max<std::uint64_t>(n[1], 1));
    if (n[1]) note += buf;
    return note + " lay outside the captured rays and got " + given;
  }

 private:
  RayLookup lookup_;
  double scale_;
  Color fallback_;
  bool fill_;
  std::string label_;
  double mean_radiance_ = 0;
  // The rays served and those given the fallback, one pair per thread slot on
  // its own cache line: relaxed increments that threads do not contend for.
  struct alignas(64) Counts {
    std::atomic<std::uint64_t> rays[2] = {0, 0}, uncovered[2] = {0, 0};  // [0] rays that reached it, [1] light samples
  };
  static constexpr std::size_t kSlots = 32;
  mutable std::array<Counts, kSlots> counts_;
  static std::size_t slot() {
    static std::atomic<std::size_t> next{0};
    thread_local const std::size_t s = next.fetch_add(1, std::memory_order_relaxed) % kSlots;
    return s;
  }

  // The slab's radiance along the line through p with direction d. The
  // lookup starts the line on the camera plane, so that the focal plane lies
  // ahead wherever the shape is; a line that does not run toward the focal
  // plane (parallel to the planes or backwards) holds no captured ray.
  // kind: 0 a ray that reached the shape, 1 a light sample (both counted), -1 not counted.
  Color lookup(const Vec3& p, const Vec3& d, int kind, bool* covered_out) const {
    const formats::SlabPlanes& planes = lookup_.light_field().planes();
    const double dn = d.dot(planes.normal);
    bool covered = false;
    float rgb[3] = {0, 0, 0};
    if (dn > 1e-12) {
      const Vec3 o = p - d * ((p - planes.origin).dot(planes.normal) / dn);
      covered = lookup_.radiance(o, d, rgb, fill_);
    } else if (fill_) {
      lookup_.radiance(p, d, rgb, true);  // the nearest view's data in the ray's direction
    }
    if (covered_out) *covered_out = covered;
    if (kind >= 0) {
      Counts& c = counts_[slot()];
      c.rays[kind].fetch_add(1, std::memory_order_relaxed);
      if (!covered) c.uncovered[kind].fetch_add(1, std::memory_order_relaxed);
    }
    if (!covered && !fill_) return fallback_;
    return Color(rgb[0], rgb[1], rgb[2]) * scale_;
  }
};

}  // namespace

LFSIM_EXPORT_PLUGIN(render::Emitter, "emitter", "lightfield", kDoc, [](const scenes::SceneNode& n, render::Builder&) {
  const scenes::Param* file = n.find("filename");
  if (!file) n.fail("missing parameter 'filename': a light slab or a dataset folder");
  if (file->kind != scenes::ValueKind::String) n.fail(*file, "expected <string name=\"filename\" value=\"...\"/>");
  RayOptions o;
  const std::string method = n.get_string("method", "quadrilinear");
  const std::optional<Method> m = method_from_name(method);
  if (!m || *m == Method::kDepth)
    n.fail(*n.find("method"), "method '" + method + "': expected nearest, nearest-kdtree, quadrilinear, blend or "
                              "refocus (depth estimates a depth map per image, which single rays do not have)");
  o.method = *m;
  if (n.has("focal_depth")) {
    if (o.method == Method::kNearestKdtree)
      n.fail(*n.find("focal_depth"), "nearest-kdtree finds the nearest ray in the slab's own planes; focal_depth does not apply to it");
    o.focal_depth = n.get_float("focal_depth");
    if (!(*o.focal_depth > 0) || !std::isfinite(*o.focal_depth))
      n.fail(*n.find("focal_depth"), "focal_depth must be a positive depth in metres");
  }
  const double scale = n.get_float("scale", 1.0);
  if (!(scale >= 0) || !std::isfinite(scale)) n.fail(*n.find("scale"), "scale must be finite and non-negative");
  Color fallback = Color::Zero();
  bool fill = false;
  if (const scenes::Param* f = n.find("fallback"); f && f->kind == scenes::ValueKind::String) {
    if (f->s != "nearest") n.fail(*f, "fallback '" + f->s + "': expected a radiance (rgb or float) or the string nearest");
    fill = true;
  } else if (f) {
    fallback = n.get_rgb("fallback", Color::Zero());
    if ((fallback < 0).any() || !fallback.isFinite().all()) n.fail(*f, "fallback must be finite and non-negative");
  }
  try {
    auto lf = open_shared(file->s, o.focal_depth);
    return std::make_shared<LightFieldEmitter>(std::move(lf), o, scale, fallback, fill, fs::path(file->s).filename().string());
  } catch (const InputError& e) {
    n.fail(*file, e.where().known() ? e.where().str() + ": " + e.detail() : e.detail());
  } catch (const std::exception& e) {  // a file system or OpenCV error while reading or building it
    n.fail(*file, std::string("cannot load the light field: ") + e.what());
  }
});

}  // namespace lfsim::lightfield
