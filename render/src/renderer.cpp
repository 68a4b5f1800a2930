#include "lfsim/render/renderer.h"

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <thread>
#include <unistd.h>

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "lfsim/core/error.h"
#include "lfsim/render/image_io.h"
#include "lfsim/render/integrators.h"

namespace lfsim::render {
namespace {

std::string format_rate(double per_s) {
  char buf[64];
  if (per_s >= 1e9) std::snprintf(buf, sizeof buf, "%.2f G", per_s / 1e9);
  else if (per_s >= 1e6) std::snprintf(buf, sizeof buf, "%.2f M", per_s / 1e6);
  else if (per_s >= 1e3) std::snprintf(buf, sizeof buf, "%.2f k", per_s / 1e3);
  else std::snprintf(buf, sizeof buf, "%.0f ", per_s);
  return buf;
}

// Draws a progress bar on stderr from its own thread while tiles complete.
class ProgressBar {
 public:
  // A callback runs the thread too, terminal or not (RenderOptions::on_progress).
  ProgressBar(bool enabled, std::size_t total, std::string label,
              std::function<void(std::size_t, std::size_t)> callback = {})
      : enabled_(enabled && ::isatty(STDERR_FILENO)), total_(total), label_(std::move(label)),
        callback_(std::move(callback)) {
    if (enabled_ || callback_) thread_ = std::thread([this] { loop(); });
  }
  ~ProgressBar() { finish(); }
  void tick() { done_.fetch_add(1, std::memory_order_relaxed); }
  void finish() {
    if (!thread_.joinable()) return;
    {
      std::lock_guard<std::mutex> lock(m_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
    draw();
    if (enabled_) std::fputc('\n', stderr);
  }

 private:
  void loop() {
    std::unique_lock<std::mutex> lock(m_);
    while (!stop_) {
      draw();
      cv_.wait_for(lock, std::chrono::milliseconds(200));
    }
  }
  void draw() {
    const std::size_t d = done_.load();
    if (callback_) callback_(d, total_);
    if (!enabled_) return;
    const double f = total_ ? static_cast<double>(d) / total_ : 1.0;
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const int width = 30, fill = static_cast<int>(f * width);
    std::string bar(fill, '#');
    bar.resize(width, '-');
    const double eta = f > 0 ? el * (1 - f) / f : 0;
    std::fprintf(stderr, "\r%s [%s] %5.1f %%  %.1f s elapsed, %.1f s left ", label_.c_str(), bar.c_str(),
                 100 * f, el, eta);
    std::fflush(stderr);
  }
  bool enabled_;
  std::size_t total_;
  std::string label_;
  std::function<void(std::size_t, std::size_t)> callback_;
  std::atomic<std::size_t> done_{0};
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::thread thread_;
  std::mutex m_;
  std::condition_variable cv_;
  bool stop_ = false;
};

}  // namespace

std::string RenderResult::summary() const {
  char buf[512];
  std::snprintf(buf, sizeof buf, "rendered %dx%d with %s in %.2f s: %ssamples/s, %srays/s", image.width,
                image.height, integrator.c_str(), seconds, format_rate(samples / std::max(seconds, 1e-9)).c_str(),
                format_rate(rays / std::max(seconds, 1e-9)).c_str());
  std::string s = buf;
  if (nonfinite) s += "; warning: " + std::to_string(nonfinite) + " non-finite samples were dropped";
  if (no_preimage)
    s += "; " + std::to_string(no_preimage) + " pixels lie outside the camera model's valid radius (black)";
  for (const std::string& note : notes) s += "; " + note;
  return s;
}

RenderResult render_with(const Scene& scene, const Integrator& integrator, const RenderOptions& options) {
  RenderResult result;
  render_into(scene, integrator, options, result);
  return result;
}

void render_into(const Scene& scene, const Integrator& integrator, const RenderOptions& options,
                 RenderResult& result) {
  integrator.check_scene(scene);
  const Sensor& sensor = scene.sensor();
  const FilmSpec& film = sensor.film;
  result.integrator = integrator.name();
  // The image is the film's crop window; tiles are in film pixels.
  const int x0 = film.crop_x, y0 = film.crop_y, x1 = x0 + film.window_width(), y1 = y0 + film.window_height();
  if (x0 < 0 || y0 < 0 || x1 > film.width || y1 > film.height || x1 <= x0 || y1 <= y0)
    throw InputError("the film's crop window [" + std::to_string(x0) + ", " + std::to_string(x1) + ") x [" +
                     std::to_string(y0) + ", " + std::to_string(y1) + ") lies outside its " +
                     std::to_string(film.width) + "x" + std::to_string(film.height) + " pixels");
  auto channels = integrator.channels();
  if (film.pixel_format != PixelFormat::Rgb) {
    if (channels != std::vector<std::string>{"R", "G", "B"})
      throw InputError((film.pixel_format_where.known() ? film.pixel_format_where.str() + ": " : std::string()) +
                       "the film's pixel_format applies to radiance; the " +
                       integrator.name() + " integrator writes its own channels (expected pixel_format rgb)");
    if (has_alpha(film.pixel_format)) channels.push_back("A");
  }
  if (result.image.width != x1 - x0 || result.image.height != y1 - y0 || result.image.channels != channels)
    result.image.resize(x1 - x0, y1 - y0, channels);
  const int ts = std::max(1, options.tile_size);
  std::vector<Tile> tiles;
  for (int y = y0; y < y1; y += ts)
    for (int x = x0; x < x1; x += ts) tiles.push_back(Tile{x, y, std::min(x + ts, x1), std::min(y + ts, y1)});
  RenderStats stats;
  for (const auto& e : scene.emitters()) e->take_note();  // forget what a pilot render left
  const auto t0 = std::chrono::steady_clock::now();
  {
    ProgressBar bar(options.progress, tiles.size(), integrator.name(), options.on_progress);
    tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, tiles.size(), 1), [&](const auto& range) {
        for (std::size_t i = range.begin(); i != range.end(); ++i) {
          integrator.render_tile(scene, tiles[i], result.image, stats);
          bar.tick();
        }
      });
    });
  }
  convert_pixel_format(result.image, film.pixel_format);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  result.rays = stats.rays;
  result.samples = stats.samples;
  result.nonfinite = stats.nonfinite;
  result.no_preimage = stats.no_preimage;
  result.notes.clear();
  for (const auto& e : scene.emitters())
    if (std::string note = e->take_note(); !note.empty()) result.notes.push_back(std::move(note));
}

RenderResult render(const Scene& scene, const RenderOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  IntegratorChoice choice;
  {
    tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
    arena.execute([&] { choice = choose_integrator(scene); });
  }
  if (!options.quiet) std::fprintf(stderr, "%s\n", choice.reason.c_str());
  RenderResult r = render_with(scene, *choice.integrator, options);
  r.reason = choice.reason;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace lfsim::render
