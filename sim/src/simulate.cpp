// simulate and merge (simulate.h): setup paid once (scene, BVH, ground
// truth), then one render per view, each finished by its log entry.
#include "lfsim/sim/simulate.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <regex>
#include <set>
#include <sstream>

#include <tbb/task_arena.h>

#include "hash.h"
#include "lfsim/core/fault.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"
#include "lfsim/render/image_io.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/renderer.h"
#include "lfsim/scenes/loader.h"
#include "lfsim/sim/exports.h"
#include "truth.h"

namespace fs = std::filesystem;

namespace lfsim::sim {

namespace {

constexpr const char* kPartial = ".lfsim-partial";
constexpr const char* kLock = ".lfsim-lock";

// An advisory lock (flock) on OUTPUT/.lfsim-lock, held while simulate works
// on OUTPUT, with the holder's pid in the file: a second simulate on the same
// folder is refused naming it. A file left by a killed run holds no lock and
// is taken over; it is rewritten (claim) only once the folder is accepted,
// so that a refused run leaves the folder as it found it. The file is
// removed on release when this run created or claimed it.
class FolderLock {
 public:
  explicit FolderLock(const fs::path& out) : path_(out / kLock) {
    for (int attempt = 0; attempt < 100; ++attempt) {
      fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
      created_ = fd_ >= 0;
      if (fd_ < 0 && errno == EEXIST) fd_ = ::open(path_.c_str(), O_RDWR | O_CLOEXEC);
      if (fd_ < 0 && errno == ENOENT) continue;  // removed by its holder meanwhile
      if (fd_ < 0) throw InputError(path_.string() + ": cannot open the lock file: " + std::strerror(errno));
      if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
        const int err = errno;
        const std::string pid = read_pid();
        if (created_) ::unlink(path_.c_str());
        ::close(fd_);
        fd_ = -1;
        if (err == EWOULDBLOCK)
          throw InputError(out.string() + ": another lfsim simulate" + (pid.empty() ? "" : " (pid " + pid + ")") +
                           " is writing into this folder (it holds " + path_.string() +
                           "); wait for it to finish, or choose another -o");
        throw InputError(path_.string() + ": cannot lock: " + std::strerror(err));
      }
      // The holder before us may have removed the file between our open and
      // our lock: then we locked a file nobody else can see; try again.
      struct stat a{}, b{};
      if (::fstat(fd_, &a) == 0 && ::stat(path_.c_str(), &b) == 0 && a.st_ino == b.st_ino && a.st_dev == b.st_dev) {
        if (created_) claim();
        return;
      }
      ::close(fd_);
      fd_ = -1;
    }
    throw InputError(path_.string() + ": cannot take the lock (the file keeps changing)");
  }
  ~FolderLock() {
    if (fd_ < 0) return;
    if (created_ || claimed_) ::unlink(path_.c_str());  // still locked: nobody else writes meanwhile
    ::close(fd_);
  }
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

  // Writes this process's pid into the file.
  void claim() {
    const std::string text = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size()))
      throw InputError(path_.string() + ": cannot write the lock file: " + std::strerror(errno));
    claimed_ = true;
  }

 private:
  std::string read_pid() const {
    char buf[32] = {};
    const ssize_t n = ::pread(fd_, buf, sizeof buf - 1, 0);
    std::string pid(buf, n > 0 ? static_cast<std::size_t>(n) : 0);
    while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
    return pid.find_first_not_of("0123456789") == std::string::npos ? pid : std::string();
  }
  fs::path path_;
  int fd_ = -1;
  bool created_ = false, claimed_ = false;
};

std::uint64_t mix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

// The sampler seed of (rig seed, view, exposure sub-frame).
std::uint64_t view_seed(std::uint64_t seed, std::size_t view, int step) {
  return mix64(mix64(seed) ^ mix64(view + 1) ^ (static_cast<std::uint64_t>(step) << 48));
}

std::string dump(const Json& j) { return j.dump(2) + "\n"; }

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string duration(double s) {
  if (s < 60) return fmt("%.0f s", s);
  if (s < 3600) return fmt("%.0f min ", std::floor(s / 60)) + fmt("%.0f s", std::fmod(s, 60));
  return fmt("%.0f h ", std::floor(s / 3600)) + fmt("%.0f min", std::fmod(s, 3600) / 60);
}

// Views done / total, views per second, time left.
class ViewProgress {
 public:
  ViewProgress(bool enabled, int total, int done)
      : enabled_(enabled && ::isatty(STDERR_FILENO)), total_(total), done_(done), start_done_(done) {
    draw();
  }
  void view_done() {
    ++done_;
    draw();
  }
  void finish() {
    if (enabled_) std::fputc('\n', stderr);
  }

 private:
  void draw() {
    if (!enabled_) return;
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const int rendered = done_ - start_done_;
    const double rate = rendered > 0 ? rendered / el : 0;
    const double f = total_ ? static_cast<double>(done_) / total_ : 1;
    const int width = 30, fill = static_cast<int>(f * width);
    std::string bar(fill, '#');
    bar.resize(width, '-');
    std::string left = rate > 0 ? duration((total_ - done_) / rate) + " left" : "";
    std::fprintf(stderr, "\rsimulate [%s] %d/%d views, %.3g views/s, %s elapsed, %s   ", bar.c_str(), done_,
                 total_, rate, duration(el).c_str(), left.c_str());
    std::fflush(stderr);
  }
  bool enabled_;
  int total_, done_, start_done_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

// Creates OUTPUT when needed and locks it; a folder made here is removed
// again when the lock is refused.
std::unique_ptr<FolderLock> lock_output(const fs::path& out) {
  const bool created = fs::create_directories(out);
  try {
    return std::make_unique<FolderLock>(out);
  } catch (const InputError&) {
    std::error_code ec;
    if (created) fs::remove(out, ec);
    throw;
  }
}

// Temporary files of atomic writers (".<name>.tmp<pid>...").
bool is_temporary(const fs::path& p) {
  static const std::regex tmp(R"(^\..+\.tmp[0-9]+(\.[a-z]+)?$)");
  return std::regex_match(p.filename().string(), tmp);
}

// Leftover temporary files of killed writers.
void remove_temporaries(const fs::path& dir) {
  if (!fs::is_directory(dir)) return;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file() && is_temporary(e.path())) {
      std::error_code ec;
      fs::remove(e.path(), ec);
    }
  }
}

// A run killed before its state file was in place leaves nothing but
// .lfsim-partial (empty folders, a temporary file): the folder is still new.
bool unstarted(const fs::path& out) {
  for (const auto& e : fs::directory_iterator(out))
    if (e.path().filename() != kPartial && e.path().filename() != kLock) return false;
  if (!fs::is_directory(out / kPartial)) return true;  // the lock file alone
  for (const auto& e : fs::recursive_directory_iterator(out / kPartial))
    if (e.is_regular_file() && !is_temporary(e.path())) return false;
  return true;
}

// Undoes the folders and the state file of a run that rendered no view:
// all of `out` when the run created it, else what it added to an empty one.
void discard_new_run(const fs::path& out, bool existed) {
  std::error_code ec;
  if (!existed) {
    fs::remove_all(out, ec);
    return;
  }
  fs::remove_all(out / kPartial, ec);
  remove_temporaries(out);
  for (const char* sub : {"images", "aov"}) fs::remove(out / sub, ec);  // only when empty
}

void copy_atomic(const fs::path& from, const fs::path& to) {
  if (!fs::is_regular_file(from))
    throw InputError(from.string() + ": missing (the shard folder was changed after it finished)");
  fs::create_directories(to.parent_path());
  write_file_atomic(to, read_file(from));
}

// Reserved shape ids of the facets, so that a scene's own shapes never pass for one.
std::string facet_shape_name(int id) { return "lfsim_facet_" + std::to_string(id); }

std::string facets_xml(const MirrorArray& a) {
  std::string xml = "<scene version=\"3.0.0\">\n";
  for (const Facet& f : a.facets) {
    // The rectangle [-1, 1]^2 (front +z) scaled to the facet, z = n.
    Mat4 m = Mat4::Identity();
    m.block<3, 1>(0, 0) = 0.5 * f.width * f.right;
    m.block<3, 1>(0, 1) = 0.5 * f.height * f.up;
    m.block<3, 1>(0, 2) = f.n;
    m.block<3, 1>(0, 3) = f.centre;
    std::string values;
    char buf[40];
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) {
        std::snprintf(buf, sizeof buf, "%.17g", m(r, c));
        values += (values.empty() ? "" : " ") + std::string(buf);
      }
    std::snprintf(buf, sizeof buf, "%.17g", a.reflectance);
    xml += "  <shape type=\"rectangle\" id=\"" + facet_shape_name(f.id) + "\"><transform name=\"to_world\"><matrix value=\"" +
           values + "\"/></transform><bsdf type=\"conductor\"><float name=\"specular_reflectance\" value=\"" + buf +
           "\"/></bsdf></shape>\n";
  }
  for (const FrameTag& t : a.frame_tags) {
    std::string values;
    char buf[40];
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) {
        std::snprintf(buf, sizeof buf, "%.17g", t.T_world_tag(r, c));
        values += (values.empty() ? "" : " ") + std::string(buf);
      }
    std::snprintf(buf, sizeof buf, "%.17g", t.size);
    xml += "  <shape type=\"apriltag\"><integer name=\"id\" value=\"" + std::to_string(t.id) +
           "\"/><float name=\"size\" value=\"" + buf + "\"/><transform name=\"to_world\"><matrix value=\"" + values +
           "\"/></transform></shape>\n";
  }
  return xml + "</scene>\n";
}

struct Setup {
  std::unique_ptr<render::Scene> scene;
  CameraModel camera;
  std::shared_ptr<const render::Filter> filter;
  int spp = 1;
  std::shared_ptr<render::Integrator> integrator;
  std::string integrator_reason;
  std::vector<int> facet_shape;
  std::map<int, int> shape_to_facet;
  formats::Dataset dataset;
  formats::Truth truth;
  std::string dataset_text, truth_text;
  std::vector<std::string> exports;
};

void set_view_sensor(Setup& s, const Rigid3& T_world_cam, std::uint64_t seed, int spp,
                     std::vector<Rigid3> T_world_cam_rows = {}) {
  auto sensor = std::make_shared<render::CameraSensor>(s.camera, T_world_cam);
  sensor->set_row_poses(std::move(T_world_cam_rows));
  sensor->film.width = s.camera.width;
  sensor->film.height = s.camera.height;
  sensor->film.filter = s.filter;
  sensor->sampler.sample_count = spp;
  sensor->sampler.seed = seed;
  s.scene->set_sensor(sensor);
}

formats::Dataset dataset_of(const Rig& rig, const Setup& s) {
  formats::Dataset d;
  if (rig.dataset.intrinsics) d.camera = s.camera;
  d.images.encoding = rig.images.encoding;
  d.images.bits = rig.images.bits;
  d.images.sensor_model = rig.sensor.enabled;
  if (rig.sensor.enabled) {
    d.images.adc_bits = rig.sensor.adc_bits;
    d.images.black_level_dn = rig.sensor.black_level_dn;
    d.images.gain_e_per_dn = rig.sensor.gain();
  }
  // Markers: the most common family is the default.
  std::map<std::string, int> families;
  for (const formats::TruthTag& t : s.truth.tags) ++families[t.family];
  int best = 0;
  for (const auto& [f, n] : families)
    if (n > best) best = n, d.default_family = f;
  for (const formats::TruthTag& t : s.truth.tags) {
    formats::MarkerInfo m{t.id, t.family, t.size, std::nullopt};
    if (rig.dataset.marker_map) m.T_world_tag = t.T_world_tag;
    d.markers.push_back(m);
  }
  // Boards: their layouts always, their poses when the marker map is known.
  for (const formats::TruthBoard& b : s.truth.boards) {
    formats::BoardInfo bi{b.name, b.layout, std::nullopt};
    if (rig.dataset.marker_map) bi.T_world_board = b.T_world_board;
    d.boards.push_back(bi);
  }
  if (rig.mirrors) {
    d.facet_count = static_cast<int>(rig.mirrors->facets.size());
    if (rig.dataset.facet_layout)
      for (const formats::TruthFacet& f : s.truth.facets) d.facet_layout.push_back(f);
  }
  for (const View& v : rig.views) {
    formats::ViewInfo vi;
    vi.name = v.name;
    vi.file = "images/" + v.name + ".png";
    vi.exposure_s = rig.exposure_s;
    if (rig.line_delay_s > 0) vi.rolling_shutter = formats::RollingShutter{v.time_s, rig.line_delay_s};
    d.views.push_back(vi);
  }
  return d;
}

// The film alone holds three doubles a pixel (render/base/integrator.h): a
// camera whose film cannot fit in this machine's memory is refused before
// anything is written, instead of failing in the first view's allocation.
void check_film_fits(const Rig& rig, const CameraModel& camera) {
  const double film_bytes = 24.0 * camera.width * camera.height;
  const double memory = static_cast<double>(::sysconf(_SC_PHYS_PAGES)) * static_cast<double>(::sysconf(_SC_PAGESIZE));
  if (memory > 0 && film_bytes > memory) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "camera %dx%d: its film alone takes %.1f GB, more than this machine's %.1f GB",
                  camera.width, camera.height, film_bytes / 1e9, memory / 1e9);
    throw InputError(rig.file.string() + ": " + buf + "; expected a smaller camera (width, height)");
  }
}

Setup prepare(const Rig& rig, const SimulateOptions& options) {
  Setup s;
  render::SceneOptions so;
  so.load.defines = rig.defines;
  so.integrator_override = rig.render.integrator;
  so.spp_override = rig.render.spp;
  scenes::NodePtr root = scenes::load_scene_file(rig.scene_path, so.load);
  if (rig.mirrors) {
    scenes::NodePtr extra = scenes::load_scene_string(facets_xml(*rig.mirrors), rig.file.parent_path());
    for (auto& child : extra->children) {
      root->children.push_back(child);
      root->child_used.push_back(false);
    }
  }
  s.scene = render::build_scene(*root, so);
  const render::Sensor& scene_sensor = s.scene->sensor();
  if (rig.camera) {
    s.camera = *rig.camera;
  } else if (scene_sensor.camera_model()) {
    s.camera = *scene_sensor.camera_model();
  } else {
    throw InputError(rig.file.string() + ": the scene's sensor '" + scene_sensor.plugin +
                     "' has no pinhole camera model for ground truth; give the rig a 'camera'");
  }
  check_film_fits(rig, s.camera);
  // Every view is rendered through the rig's pinhole camera: what the
  // scene's sensor adds beyond its camera model would be dropped silently.
  {
    std::string dropped;
    if (scene_sensor.needs_lens_sample()) dropped = "its lens aperture (depth of field)";
    else if (scene_sensor.film.window_width() != scene_sensor.film.width ||
             scene_sensor.film.window_height() != scene_sensor.film.height)
      dropped = "its film's crop window";
    else if (scene_sensor.film.pixel_format != render::PixelFormat::Rgb)
      dropped = "its film's pixel_format";
    if (!dropped.empty())
      throw InputError(rig.file.string() + ": the scene's sensor '" + scene_sensor.plugin + "' has " + dropped +
                       ", which simulate does not reproduce (each view is rendered through the rig's pinhole "
                       "camera, full frame, rgb); remove it from the scene");
  }
  s.filter = scene_sensor.film.filter;
  s.spp = scene_sensor.sampler.sample_count;
  if (rig.motion_blur.enabled && rig.motion_blur.steps > s.spp)
    throw InputError(rig.motion_blur.where, "motion_blur: " + std::to_string(rig.motion_blur.steps) +
                                                " steps exceed the " + std::to_string(s.spp) +
                                                " samples per pixel of each view (" +
                                                (rig.render.spp > 0 ? "render.spp or --spp" : "the scene's sampler") +
                                                "); expected at most one step per sample");
  if (rig.mirrors) {
    s.facet_shape.assign(rig.mirrors->facets.size(), -1);
    for (std::size_t i = 0; i < s.scene->shapes().size(); ++i)
      for (const Facet& f : rig.mirrors->facets)
        if (s.scene->shapes()[i]->name == facet_shape_name(f.id)) {
          s.facet_shape[f.id] = static_cast<int>(i);
          s.shape_to_facet[static_cast<int>(i)] = f.id;
        }
    for (int shape : s.facet_shape) LFSIM_CHECK_GE(shape, 0);
  }
  // Two markers with one code would be told apart by nothing (a frame tag
  // reusing a scene tag's id, or a scene with a repeated tag).
  {
    std::map<std::pair<std::string, int>, std::string> seen;
    for (const auto& shape : s.scene->shapes()) {
      std::vector<const scenes::TagMarker*> markers;
      if (shape->marker) markers.push_back(shape->marker.get());
      for (const auto& t : shape->board_tags) markers.push_back(t.get());
      for (const scenes::TagMarker* m : markers) {
        const auto key = std::make_pair(m->family, m->id);
        const auto [it, fresh] = seen.emplace(key, shape->name);
        if (!fresh)
          throw InputError(rig.file.string() + ": tag " + key.first + " id " + std::to_string(key.second) +
                           " appears twice in the scene ('" + it->second + "' and '" + shape->name +
                           "'); mirrors.frame_tags.ids and the scene's tags must be distinct");
      }
    }
  }

  TruthContext ctx{s.scene.get(), s.camera, &rig, s.facet_shape};
  check_camera_positions(ctx);
  s.truth = compute_truth(ctx);
  s.dataset = dataset_of(rig, s);
  s.dataset_text = formats::dataset_text(s.dataset);
  s.truth_text = formats::truth_text(s.truth);

  s.exports = rig.exports;
  for (const auto& e : options.exports)
    if (std::find(s.exports.begin(), s.exports.end(), e) == s.exports.end()) s.exports.push_back(e);
  if (std::find(s.exports.begin(), s.exports.end(), "hci") != s.exports.end()) {
    const std::string why = hci_refusal(s.dataset, s.truth);
    if (!why.empty()) throw InputError(rig.file.string() + ": cannot export to the HCI layout: " + why);
  }
  // Refused before rendering, as HCI is: radial-tangential has no k3.
  for (const char* e : {"euroc", "kalibr"})
    if (std::find(s.exports.begin(), s.exports.end(), e) != s.exports.end()) {
      const std::string why = radtan_refusal(s.dataset.camera ? *s.dataset.camera : s.truth.camera, e == std::string("euroc") ? "EuRoC" : "Kalibr");
      if (!why.empty()) throw InputError(rig.file.string() + ": cannot export to " + e + ": " + why);
    }

  // The integrator: auto decides once, on the first view, for every view
  // (and every shard), so all views share one choice.
  set_view_sensor(s, rig.views.front().T_world_cam, view_seed(rig.render.seed, 0, 0), s.spp);
  tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
  render::IntegratorChoice choice;
  arena.execute([&] { choice = render::choose_integrator(*s.scene); });
  s.integrator = choice.integrator;
  s.integrator_reason = choice.reason;
  if (s.integrator->channels() != std::vector<std::string>{"R", "G", "B"})
    throw InputError(rig.file.string() + ": integrator '" + s.integrator->name() + "' (render.integrator, the scene's "
                     "or --integrator) writes " + std::to_string(s.integrator->channels().size()) +
                     " channels; simulate renders RGB images: expected auto, path or direct (the rig's `aov: true` "
                     "writes the AOVs beside the images)");
  s.integrator->check_scene(*s.scene);
  return s;
}

// Rolling shutter: row r at the pose of time t_row0 + r * line_delay_s
// (none for a global shutter).
std::vector<Rigid3> row_poses(const Rig& rig, const CameraModel& camera, double t_row0) {
  std::vector<Rigid3> rows;
  if (rig.line_delay_s == 0) return rows;
  rows.reserve(static_cast<std::size_t>(camera.height));
  for (int r = 0; r < camera.height; ++r) rows.push_back(pose_at_time(rig.views, t_row0 + r * rig.line_delay_s));
  return rows;
}

// Renders one view: images/<name>.png, aov/<name>.exr, then its log entry.
Json render_view(const Rig& rig, Setup& s, std::size_t index, const fs::path& out, int threads) {
  const View& view = rig.views[index];
  render::RenderOptions ro;
  ro.threads = threads;
  ro.progress = false;
  ro.quiet = true;
  const auto t0 = std::chrono::steady_clock::now();
  render::RenderResult result;
  render::ImageBuffer radiance;
  std::uint64_t rays = 0, samples = 0;
  const int steps = rig.motion_blur.enabled ? rig.motion_blur.steps : 1;
  for (int step = 0; step < steps; ++step) {
    Rigid3 T = view.T_world_cam;
    // Stratified times across the exposure, centred on the view's time.
    const double dt = rig.motion_blur.enabled ? rig.exposure_s * ((step + 0.5) / steps - 0.5) : 0.0;
    if (rig.motion_blur.enabled) T = pose_at_time(rig.views, view.time_s + dt);
    // spp / steps each (prepare() refused steps > spp): each sub-frame's
    // mean weighs its equal share of the exposure.
    set_view_sensor(s, T, view_seed(rig.render.seed, index, step), sub_frame_spp(s.spp, steps, step),
                    row_poses(rig, s.camera, view.time_s + dt));
    render::render_into(*s.scene, *s.integrator, ro, result);
    rays += result.rays;
    samples += result.samples;
    if (step == 0) {
      radiance = result.image;
    } else {
      for (std::size_t i = 0; i < radiance.data.size(); ++i) radiance.data[i] += result.image.data[i];
    }
  }
  if (steps > 1)
    for (double& v : radiance.data) v /= steps;

  std::vector<std::uint16_t> samples_out;
  if (rig.sensor.enabled) {
    const render::ImageBuffer dn = expose(radiance, s.camera, rig.exposure_s, rig.sensor, rig.render.seed,
                                          static_cast<std::uint32_t>(index));
    samples_out = encode(dn, rig.sensor, rig.images);
  } else {
    samples_out = encode(radiance, rig.sensor, rig.images);
  }
  render::write_png(out / "images" / (view.name + ".png"), s.camera.width, s.camera.height, 3, rig.images.bits,
                    samples_out);

  if (rig.aov) {
    set_view_sensor(s, view.T_world_cam, view_seed(rig.render.seed, index, 0), 1, row_poses(rig, s.camera, view.time_s));
    auto aov = render::make_aov(true);
    render::RenderResult a;
    render::render_into(*s.scene, *aov, ro, a);
    const std::vector<std::string> keep = {"depth",      "normal.X",   "normal.Y",   "normal.Z",
                                           "position.X", "position.Y", "position.Z", "tag_id",
                                           "facet_id",   "through.position.X", "through.position.Y",
                                           "through.position.Z", "through.tag_id"};
    render::ImageBuffer o;
    o.resize(a.image.width, a.image.height, keep);
    // facet_id comes from mirror_id, with shape indices mapped to facet ids.
    std::vector<int> src(keep.size());
    std::size_t facet_c = 0;
    for (std::size_t c = 0; c < keep.size(); ++c) {
      if (keep[c] == "facet_id") facet_c = c;
      src[c] = a.image.channel(keep[c] == "facet_id" ? "mirror_id" : keep[c]);
    }
    for (int y = 0; y < o.height; ++y)
      for (int x = 0; x < o.width; ++x)
        for (std::size_t c = 0; c < keep.size(); ++c) {
          double v = a.image.at(src[c], x, y);
          if (c == facet_c) {
            const auto it = s.shape_to_facet.find(static_cast<int>(v));
            v = it == s.shape_to_facet.end() ? -1 : it->second;
          }
          o.at(static_cast<int>(c), x, y) = v;
        }
    render::write_image(out / "aov" / (view.name + ".exr"), o);
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  Json log{{"name", view.name},
           {"seconds", seconds},
           {"samples", samples},
           {"rays", rays},
           {"spp", s.spp},
           {"exposure_steps", steps},
           {"integrator", s.integrator->name()},
           {"seed", view_seed(rig.render.seed, index, 0)}};
  write_json_file_atomic(out / kPartial / "log" / (view.name + ".json"), log);
  return log;
}

Json log_document(const std::string& rig_name, const std::string& integrator, const std::string& reason,
                  double setup_s, const Json& views) {
  return Json{{"lfsim_version", LFSIM_VERSION}, {"rig", rig_name},  {"integrator", integrator},
              {"reason", reason},               {"setup_s", setup_s}, {"views", views}};
}

// The files every finished dataset has, in the order that keeps the
// manifest last.
void finish_dataset(const fs::path& out, const std::string& dataset_text, const std::string& truth_text,
                    const std::vector<std::string>& exports, const Json& log) {
  remove_temporaries(out);
  write_file_atomic(out / "truth.json", truth_text);
  if (!exports.empty()) {
    // Read back as the exports' readers see the files (image paths under this folder).
    const fs::path root = fs::absolute(out).lexically_normal();
    const formats::Dataset dataset =
        formats::dataset_from_json(Json::parse(dataset_text), (out / "dataset.json").string(), root);
    const formats::Truth truth = formats::truth_from_json(Json::parse(truth_text), (out / "truth.json").string());
    for (const auto& e : exports) {
      if (e == "colmap") export_colmap(out, dataset, truth);
      else if (e == "tum") export_tum(out, dataset, truth);
      else if (e == "hci") export_hci(out, dataset, truth);
      else if (e == "euroc") export_euroc(out, dataset, truth);
      else if (e == "kalibr") export_kalibr(out, dataset, truth);
    }
  }
  write_json_file_atomic(out / "log.json", log);
  write_file_atomic(out / "dataset.json", dataset_text);
  std::error_code ec;
  fs::remove_all(out / kPartial, ec);
  remove_temporaries(out);
}

}  // namespace

void SimulateOptions::Check() const {
  if (shard_count < 1 || shard < 1 || shard > shard_count)
    throw InputError("--shard " + std::to_string(shard) + "/" + std::to_string(shard_count) +
                     ": expected K/N with 1 <= K <= N");
  if (output.empty()) throw InputError("simulate: an output folder is required (-o DATASET)");
  for (const auto& e : exports)
    if (e != "colmap" && e != "tum" && e != "hci" && e != "euroc" && e != "kalibr")
      throw InputError("--export " + e + ": expected colmap, tum, hci, euroc or kalibr");
}

namespace {

// A finished shard: its views' log and shard.json (what merge reads), and
// the partial run's state removed.
void finish_shard(const Rig& rig, const SimulateOptions& options, const Setup& s, const std::vector<std::size_t>& mine,
                  const Json& log) {
  const fs::path out = options.output;
  Json names = Json::array();
  for (std::size_t i : mine) names.push_back(rig.views[i].name);
  Json shard{{"format", "lfsim-shard"},   {"version", 1},
             {"shard", options.shard},    {"shard_count", options.shard_count},
             {"fingerprint", rig.fingerprint}, {"views", names},
             {"aov", rig.aov},            {"exports", s.exports},
             {"log", log},                {"dataset_json", s.dataset_text},
             {"truth_json", s.truth_text}};
  remove_temporaries(out);
  write_json_file_atomic(out / "log.json", log);
  write_json_file_atomic(out / "shard.json", shard);
  std::error_code ec;
  fs::remove_all(out / kPartial, ec);
}

}  // namespace

SimulateReport simulate(const Rig& rig, const SimulateOptions& options) {
  options.Check();
  const auto t_setup = std::chrono::steady_clock::now();
  Setup s = prepare(rig, options);
  SimulateReport report;
  report.views_total = static_cast<int>(rig.views.size());
  report.integrator = s.integrator->name();
  report.reason = s.integrator_reason;
  const fs::path out = options.output;
  const bool sharded = options.shard_count > 1;

  // The output folder: new, a partial run of this rig (and shard), or a
  // finished dataset of this rig. Anything else is refused.
  const std::string state_text = dump(Json{{"fingerprint", rig.fingerprint},
                                          {"shard", options.shard},
                                          {"shard_count", options.shard_count},
                                          {"rig", rig.file.string()}});
  const fs::path state = out / kPartial / "state.json";
  const fs::path finished = out / (sharded ? "shard.json" : "dataset.json");
  if (fs::exists(out) && !fs::is_directory(out)) throw InputError(out.string() + ": exists and is not a folder");
  // Taken before the folder is looked at: two runs on one folder would both
  // take it for their own partial run.
  const bool existed = fs::exists(out);
  const std::unique_ptr<FolderLock> lock = lock_output(out);
  if (fs::exists(finished)) {
    // shard.json is simulate's own manifest; a finished dataset is told by its truth.json.
    const Json j = sharded ? read_json_file(finished) : Json::object();
    std::string fp = sharded ? j.value("fingerprint", "") : "";
    if (!sharded) {
      formats::read_dataset(out);  // a malformed manifest is refused here
      if (const std::optional<formats::Truth> t = formats::read_truth(out); t && t->simulation)
        fp = t->simulation->fingerprint;
    }
    if (fp != rig.fingerprint)
      throw InputError(out.string() + ": holds a finished dataset of another rig (or another lfsim version); "
                       "choose another -o or remove it");
    if (sharded && (j.value("shard", 0) != options.shard || j.value("shard_count", 0) != options.shard_count))
      throw InputError(out.string() + ": holds finished shard " + std::to_string(j.value("shard", 0)) + "/" +
                       std::to_string(j.value("shard_count", 0)) + ", not " + std::to_string(options.shard) + "/" +
                       std::to_string(options.shard_count) + "; choose another -o");
    // A run killed after its manifest, before its cleanup, left these (and
    // its lock file, removed on release once claimed).
    lock->claim();
    std::error_code ec;
    fs::remove_all(out / kPartial, ec);
    remove_temporaries(out);
    if (!options.quiet) std::fprintf(stderr, "%s: already finished; nothing to render\n", out.string().c_str());
    report.complete = true;
    return report;
  }
  if (fs::exists(state)) {
    if (read_file(state) != state_text)
      throw InputError(out.string() + ": holds a partial run of another rig or shard (" + state.string() +
                       "); rerun that command, or choose another -o");
  } else if (!unstarted(out)) {
    throw InputError(out.string() + ": exists and is not empty; simulate writes only into a new folder or "
                     "resumes its own partial run");
  }
  // A run that starts here and fails before any view is done removes what it
  // made (the folder too when the lock made it).
  const bool started_here = !fs::exists(state);
  lock->claim();
  // The state file first: until it exists, the folder holds nothing else.
  fs::create_directories(out / kPartial);
  if (!fs::exists(state)) write_file_atomic(state, state_text);
  fs::create_directories(out / kPartial / "log");
  fs::create_directories(out / "images");
  if (rig.aov) fs::create_directories(out / "aov");
  remove_temporaries(out);
  report.setup_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_setup).count();

  std::vector<std::size_t> mine;
  for (std::size_t i = 0; i < rig.views.size(); ++i)
    if (static_cast<int>(i % options.shard_count) == options.shard - 1) mine.push_back(i);
  report.views_shard = static_cast<int>(mine.size());
  auto log_path = [&](std::size_t i) { return out / kPartial / "log" / (rig.views[i].name + ".json"); };
  int done = 0;
  for (std::size_t i : mine) done += fs::exists(log_path(i));
  if (!options.quiet) {
    std::fprintf(stderr, "%s\n", s.integrator_reason.c_str());
    std::fprintf(stderr, "rig %s: %d views (%d in this shard, %d already done), setup %.2f s\n", rig.name.c_str(),
                 report.views_total, report.views_shard, done, report.setup_s);
  }
  ViewProgress progress(options.progress && !options.quiet, report.views_shard, done);
  int views_done = done;
  if (options.on_progress) {
    try {
      options.on_progress(views_done, report.views_shard);
    } catch (...) {
      if (started_here && done == 0) discard_new_run(out, existed);
      throw;
    }
  }
  for (std::size_t i : mine) {
    if (fs::exists(log_path(i))) continue;
    Json log;
    try {
      log = render_view(rig, s, i, out, options.threads);
    } catch (...) {
      if (started_here && done == 0 && report.views_rendered == 0) discard_new_run(out, existed);
      throw;
    }
    report.render_s += log["seconds"].get<double>();
    ++report.views_rendered;
    progress.view_done();
    if (options.on_progress) options.on_progress(++views_done, report.views_shard);
  }
  progress.finish();

  Json logs = Json::array();
  for (std::size_t i : mine) logs.push_back(read_json_file(log_path(i)));
  Json log = log_document(rig.name, s.integrator->name(), s.integrator_reason, report.setup_s, logs);
  if (!rig.parameters.empty()) log["parameters"] = rig.parameters;  // the rig's parameter values in force
  if (!sharded) {
    finish_dataset(out, s.dataset_text, s.truth_text, s.exports, log);
  } else {
    finish_shard(rig, options, s, mine, log);
  }
  report.complete = true;
  if (!options.quiet) {
    const double per_view = report.views_rendered ? report.render_s / report.views_rendered : 0;
    std::fprintf(stderr, "%s: %d views rendered in %.1f s (%.2f s per view, %.3g views/s), setup %.2f s\n",
                 out.string().c_str(), report.views_rendered, report.render_s, per_view,
                 per_view > 0 ? 1 / per_view : 0.0, report.setup_s);
  }
  return report;
}

namespace {

// One key of a shard.json, of type T: an InputError naming the file and the
// key when it is missing or of another type (a shard folder edited by hand).
template <typename T>
T shard_field(const Json& doc, const fs::path& dir, const std::string& key, const char* expected) {
  const fs::path file = dir / "shard.json";
  const auto it = doc.find(key);
  if (it == doc.end()) throw InputError(file.string() + ": key '" + key + "' is missing; expected " + expected);
  try {
    return it->get<T>();
  } catch (const Json::exception&) {
    throw InputError(file.string() + ": key '" + key + "': expected " + expected + ", got " + it->type_name());
  }
}

}  // namespace

void merge(const std::vector<fs::path>& shards, const fs::path& output, bool quiet) {
  if (shards.empty()) throw InputError("merge: no shard folders given");
  std::vector<Json> docs;
  for (const auto& dir : shards) {
    const fs::path f = dir / "shard.json";
    if (!fs::exists(f))
      throw InputError(dir.string() + ": no shard.json (not a finished shard of 'lfsim simulate --shard K/N')");
    const Json j = read_json_file(f);
    if (j.value("format", "") != "lfsim-shard") throw InputError(f.string() + ": not an lfsim shard manifest");
    docs.push_back(j);
  }
  const int n = shard_field<int>(docs[0], shards[0], "shard_count", "an integer");
  const std::string fp = shard_field<std::string>(docs[0], shards[0], "fingerprint", "a string");
  std::map<int, std::size_t> by_index;
  for (std::size_t i = 0; i < docs.size(); ++i) {
    const std::string where = (shards[i] / "shard.json").string();
    if (shard_field<std::string>(docs[i], shards[i], "fingerprint", "a string") != fp ||
        shard_field<int>(docs[i], shards[i], "shard_count", "an integer") != n)
      throw InputError(where + ": a shard of another rig or another split than " + (shards[0] / "shard.json").string());
    const int k = shard_field<int>(docs[i], shards[i], "shard", "an integer");
    if (by_index.count(k))
      throw InputError(where + ": shard " + std::to_string(k) + "/" + std::to_string(n) + " given twice (also " +
                       shards[by_index[k]].string() + ")");
    by_index[k] = i;
  }
  std::string missing;
  for (int k = 1; k <= n; ++k)
    if (!by_index.count(k)) missing += " " + std::to_string(k);
  if (!missing.empty()) throw InputError("merge: shards missing of " + std::to_string(n) + ":" + missing);
  if (fs::exists(output) && (!fs::is_directory(output) || !fs::is_empty(output))) {
    if (!fs::exists(output / "dataset.json"))
      throw InputError(output.string() + ": exists and is not empty; merge writes into a new folder");
  }
  const std::string dataset_text = shard_field<std::string>(docs[0], shards[0], "dataset_json", "a string");
  const std::string truth_text = shard_field<std::string>(docs[0], shards[0], "truth_json", "a string");
  const bool aov = shard_field<bool>(docs[0], shards[0], "aov", "true or false");
  // Every key read below, checked before anything is written.
  for (std::size_t i = 0; i < docs.size(); ++i) {
    shard_field<std::vector<std::string>>(docs[i], shards[i], "views", "an array of view names");
    const Json log = shard_field<Json>(docs[i], shards[i], "log", "the run's log");
    if (!log.is_object() || !log.contains("views") || !log["views"].is_array())
      throw InputError((shards[i] / "shard.json").string() + ": key 'log.views': expected an array");
    for (const Json& l : log["views"])
      if (!l.is_object() || !l.contains("name") || !l["name"].is_string())
        throw InputError((shards[i] / "shard.json").string() + ": key 'log.views[].name': expected a string");
  }
  shard_field<std::vector<std::string>>(docs[0], shards[0], "exports", "an array of export names");
  Json dataset_doc;
  try {
    dataset_doc = Json::parse(dataset_text);
  } catch (const Json::exception& e) {
    throw InputError((shards[0] / "shard.json").string() + ": key 'dataset_json': expected the text of a dataset.json (" +
                     e.what() + ")");
  }
  const formats::Dataset dataset =
      formats::dataset_from_json(dataset_doc, (shards[0] / "shard.json").string() + ": dataset_json", fs::path());
  // Every file to copy, and every view's log, found before anything is written.
  std::vector<std::pair<fs::path, fs::path>> copies;  // shard file, merged file
  std::map<std::string, Json> logs;
  for (const auto& [k, i] : by_index) {
    for (const auto& name_j : docs[i]["views"]) {
      const std::string name = name_j.get<std::string>();
      copies.emplace_back(shards[i] / "images" / (name + ".png"), output / "images" / (name + ".png"));
      if (aov) copies.emplace_back(shards[i] / "aov" / (name + ".exr"), output / "aov" / (name + ".exr"));
    }
    for (const auto& l : docs[i]["log"]["views"]) logs[l["name"].get<std::string>()] = l;
  }
  for (const auto& c : copies)
    if (!fs::is_regular_file(c.first))
      throw InputError(c.first.string() + ": missing (the shard folder was changed after it finished)");
  Json views = Json::array();
  for (const formats::ViewInfo& v : dataset.views) {
    const std::string name = v.name;
    if (!logs.count(name)) throw InputError("merge: view " + name + " is in no shard");
    views.push_back(logs[name]);
  }
  Json log = docs[0]["log"];
  log["views"] = views;
  log["merged_from"] = n;
  std::vector<std::string> exports = docs[0]["exports"].get<std::vector<std::string>>();
  // A failure while writing (a shard file changed under the merge, a full
  // disk) removes what the merge made: the folder when it made it, its
  // contents when it was empty. A merge over an earlier merged dataset
  // leaves it to be merged again.
  std::error_code ec;
  const bool existed = fs::exists(output, ec), was_empty = existed && fs::is_empty(output, ec);
  try {
    for (const auto& [from, to] : copies) copy_atomic(from, to);
    finish_dataset(output, dataset_text, truth_text, exports, log);
  } catch (...) {
    if (!existed) {
      fs::remove_all(output, ec);
    } else if (was_empty) {
      std::vector<fs::path> made;
      for (const auto& e : fs::directory_iterator(output, ec)) made.push_back(e.path());
      for (const fs::path& p : made) fs::remove_all(p, ec);
    }
    throw;
  }
  if (!quiet) std::fprintf(stderr, "merged %d shards into %s (%zu views)\n", n, output.string().c_str(), views.size());
}

}  // namespace lfsim::sim
