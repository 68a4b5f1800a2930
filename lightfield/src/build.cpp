// Building a light slab (build.h).
#include "lfsim/lightfield/build.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <numeric>

#include <Eigen/Eigenvalues>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <tbb/task_arena.h>

#include "focal_sweep.h"
#include "lfsim/core/error.h"
#include "lfsim/lightfield/evaluate.h"
#include "lfsim/lightfield/lightfield.h"
#include "lfsim/render/image_io.h"

namespace lfsim::lightfield {

namespace fs = std::filesystem;

formats::SlabPlanes fit_planes(const std::vector<Rigid3>& poses) {
  LFSIM_CHECK(!poses.empty());
  formats::SlabPlanes p;
  Vec3 mean = Vec3::Zero(), view = Vec3::Zero(), xaxis = Vec3::Zero();
  for (const Rigid3& T : poses) {
    mean += T.translation();
    view += T.linear().col(2);
    xaxis += T.linear().col(0);
  }
  mean /= double(poses.size());
  if (view.norm() < 1e-9) view = poses[0].linear().col(2);
  view.normalize();
  Mat3 cov = Mat3::Zero();
  for (const Rigid3& T : poses) {
    const Vec3 d = T.translation() - mean;
    cov += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Mat3> es(cov);  // eigenvalues increasing
  const Eigen::Vector3d ev = es.eigenvalues().cwiseMax(0.0);
  Vec3 normal;
  if (poses.size() >= 3 && ev[1] > 1e-12 * std::max(1.0, ev[2]) && ev[1] > 1e-6 * ev[2]) {
    normal = es.eigenvectors().col(0);  // least-squares plane
  } else if (ev[2] > 1e-18) {
    // Collinear (or two) centres: the plane through the line closest to
    // perpendicular to the viewing direction.
    const Vec3 line = es.eigenvectors().col(2);
    normal = view - view.dot(line) * line;
    if (normal.norm() < 1e-9) normal = line.unitOrthogonal();
  } else {
    normal = view;  // one centre (or all at one place)
  }
  normal.normalize();
  if (normal.dot(view) < 0) normal = -normal;
  Vec3 s = xaxis - xaxis.dot(normal) * normal;
  if (s.norm() < 1e-9) s = normal.unitOrthogonal();
  s.normalize();
  p.origin = mean;
  p.normal = normal;
  p.s_axis = s;
  p.t_axis = normal.cross(s);
  p.focal_depth = 1;
  return p;
}

std::optional<formats::SlabGrid> find_grid(const std::vector<Vec2>& st, double tolerance) {
  const int n = static_cast<int>(st.size());
  if (n < 2) return std::nullopt;
  // Cluster one coordinate: sorted values split where the gap exceeds a
  // fraction of the largest gap.
  auto clusters = [&](int axis, std::vector<double>* centres, std::vector<int>* label) {
    std::vector<int> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return st[a][axis] < st[b][axis]; });
    double span = st[order.back()][axis] - st[order.front()][axis];
    label->assign(n, 0);
    centres->clear();
    std::vector<std::vector<int>> groups{{order[0]}};
    for (int k = 1; k < n; ++k) {
      const double gap = st[order[k]][axis] - st[order[k - 1]][axis];
      if (gap > 0.25 * span / std::max(1.0, std::sqrt(double(n))) && gap > 1e-9) groups.push_back({});
      groups.back().push_back(order[k]);
    }
    for (std::size_t g = 0; g < groups.size(); ++g) {
      double m = 0;
      for (int i : groups[g]) m += st[i][axis], (*label)[i] = int(g);
      centres->push_back(m / groups[g].size());
    }
  };
  formats::SlabGrid g;
  std::vector<int> col, row;
  clusters(0, &g.s, &col);
  clusters(1, &g.t, &row);
  g.columns = static_cast<int>(g.s.size());
  g.rows = static_cast<int>(g.t.size());
  // Every lattice point filled, or (a grid of at least 2x2) at least half of
  // them: an HCI folder with absent views, a grid with views held out.
  const bool full = g.rows * g.columns == n;
  if (!full && !(g.rows >= 2 && g.columns >= 2 && 2 * n >= g.rows * g.columns)) return std::nullopt;
  double spacing = std::numeric_limits<double>::infinity();
  for (std::size_t k = 1; k < g.s.size(); ++k) spacing = std::min(spacing, g.s[k] - g.s[k - 1]);
  for (std::size_t k = 1; k < g.t.size(); ++k) spacing = std::min(spacing, g.t[k] - g.t[k - 1]);
  if (!std::isfinite(spacing) || spacing <= 0) return std::nullopt;
  g.index.assign(std::size_t(g.rows) * g.columns, -1);
  for (int i = 0; i < n; ++i) {
    if ((st[i] - Vec2(g.s[col[i]], g.t[row[i]])).norm() > tolerance * spacing) return std::nullopt;
    int& slot = g.index[row[i] * g.columns + col[i]];
    if (slot >= 0) return std::nullopt;
    slot = i;
  }
  if (!full) {
    // A lattice line that holds a single view is no grid structure (a view
    // off the lattice forms a column or row of its own).
    std::vector<int> per_row(g.rows, 0), per_col(g.columns, 0);
    for (int i = 0; i < n; ++i) ++per_row[row[i]], ++per_col[col[i]];
    for (int k : per_row)
      if (k < 2) return std::nullopt;
    for (int k : per_col)
      if (k < 2) return std::nullopt;
  }
  return g;
}

std::uint64_t physical_memory() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), size = ::sysconf(_SC_PAGE_SIZE);
  return pages > 0 && size > 0 ? std::uint64_t(pages) * std::uint64_t(size) : (std::uint64_t(8) << 30);
}

std::uint64_t build_memory(const Capture& cap, int threads) {
  std::uint64_t file = 1 << 20, largest = 0;
  for (const PosedView& v : cap.views) {
    const std::uint64_t px = std::uint64_t(v.camera.width) * v.camera.height;
    file += px * 4 * (v.depth_aov ? 2 : 1) + formats::kSlabAlignment;
    // A decoded image: up to 16-bit 4-channel in OpenCV plus the 8-bit copy,
    // or a float image (EXR, depth AOVs) as doubles per channel.
    largest = std::max(largest, px * (8 + 4 + (v.depth_aov ? 8 * 13 : 0)));
  }
  const int workers = threads > 0 ? threads : tbb::this_task_arena::max_concurrency();
  return file + std::uint64_t(workers) * largest;
}

namespace {

std::string bytes_text(std::uint64_t b) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f GiB (%llu bytes)", b / double(1ull << 30), static_cast<unsigned long long>(b));
  return buf;
}

// One view's photo as RGBA8 sRGB into `rgba` (the decoding of read_srgb8,
// evaluate.h, which the evaluation's reference images share), flipped and
// masked as the view says.
void load_view(const PosedView& v, const std::string& encoding, std::uint8_t* rgba) {
  const int W = v.camera.width, H = v.camera.height;
  const std::string file = v.image.string();
  std::error_code ec;
  if (!fs::is_regular_file(v.image, ec)) throw InputError(file + ": image not found (view " + v.name + ")");
  const Rgb8Image im = read_srgb8(v.image, encoding);
  if (im.width != W || im.height != H)
    throw InputError(file + ": " + std::to_string(im.width) + "x" + std::to_string(im.height) +
                     " pixels, but the view's camera is " + std::to_string(W) + "x" + std::to_string(H));
  // Alpha from the file is not a coverage mask: every pixel has data.
  for (std::size_t i = 0; i < std::size_t(W) * H; ++i) {
    rgba[i * 4] = im.rgb[i * 3];
    rgba[i * 4 + 1] = im.rgb[i * 3 + 1];
    rgba[i * 4 + 2] = im.rgb[i * 3 + 2];
    rgba[i * 4 + 3] = 255;
  }
  cv::Mat out(H, W, CV_8UC4, rgba);
  if (v.flip) cv::flip(out, out, 1);
  if (!v.mask.empty()) {
    cv::Mat m = cv::Mat::zeros(H, W, CV_8U);
    std::vector<cv::Point> poly;
    // fillPoly takes fixed-point vertices (8 fractional bits).
    for (const Vec2& q : v.mask) poly.emplace_back(int(std::lround(q.x() * 256)), int(std::lround(q.y() * 256)));
    cv::fillPoly(m, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(255), cv::LINE_8, 8);
    for (std::size_t i = 0; i < std::size_t(W) * H; ++i)
      if (!m.data[i]) rgba[i * 4 + 3] = 0;
  }
}

void load_depth(const PosedView& v, float* depth) {
  const render::ImageBuffer im = render::read_image(*v.depth_aov);
  const int c = im.channel("depth");
  if (c < 0) throw InputError(v.depth_aov->string() + ": no \"depth\" channel (an aov/<view>.exr of lfsim simulate)");
  const int W = v.camera.width, H = v.camera.height;
  if (im.width != W || im.height != H)
    throw InputError(v.depth_aov->string() + ": " + std::to_string(im.width) + "x" + std::to_string(im.height) +
                     " pixels, but the view's camera is " + std::to_string(W) + "x" + std::to_string(H));
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const double d = im.at(c, v.flip ? W - 1 - x : x, y);
      depth[std::size_t(y) * W + x] = std::isfinite(d) && d > 0 ? static_cast<float>(d) : 0.f;
    }
}

}  // namespace

BuildReport build_slab(const Capture& cap, const fs::path& output, const BuildOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  if (cap.views.empty()) throw InputError(cap.input + ": no views to build a light field from");
  for (const PosedView& v : cap.views) v.camera.Check();
  BuildReport rep;
  const std::uint64_t limit = o.max_memory > 0 ? o.max_memory : physical_memory() / 2;
  rep.peak_bytes = build_memory(cap, o.threads);
  if (rep.peak_bytes > limit)
    throw InputError(cap.input + ": building this light field needs " + bytes_text(rep.peak_bytes) +
                     ", more than --max-memory " + bytes_text(limit) + " (" + std::to_string(cap.views.size()) +
                     " views); raise --max-memory or build from fewer or smaller views");
  if (o.focal_depth && !(*o.focal_depth > 0 && std::isfinite(*o.focal_depth)))
    throw InputError("--focal-depth: expected a positive depth in metres");
  {
    const fs::path dir = output.parent_path();
    std::error_code ec;
    if (!dir.empty() && !fs::is_directory(dir, ec))
      throw InputError(output.string() + ": the folder " + dir.string() + " does not exist");
  }

  formats::SlabHeader& h = rep.header;
  std::vector<Rigid3> poses;
  for (const PosedView& v : cap.views) poses.push_back(v.T_world_cam);
  h.planes = fit_planes(poses);
  std::vector<Vec2> st;
  std::vector<bool> has_depth;
  for (const PosedView& v : cap.views) {
    formats::SlabView sv;
    sv.name = v.name;
    sv.camera = v.camera;
    sv.T_world_cam = v.T_world_cam;
    const Vec3 d = v.T_world_cam.translation() - h.planes.origin;
    sv.st = Vec2(d.dot(h.planes.s_axis), d.dot(h.planes.t_axis));
    sv.off_plane_m = d.dot(h.planes.normal);
    sv.flipped = v.flip;
    sv.facet = v.facet;
    st.push_back(sv.st);
    has_depth.push_back(v.depth_aov.has_value());
    h.views.push_back(std::move(sv));
  }
  h.grid = find_grid(st);
  h.planes.depth_range = detail::depth_range(cap, h.planes);
  h.provenance.input = cap.input;
  h.provenance.input_type = cap.input_type;
  h.provenance.poses = cap.poses;
  h.provenance.gate = cap.gate;
  h.provenance.forced = cap.forced;
  h.provenance.notes = cap.notes;
#ifdef LFSIM_VERSION
  h.provenance.lfsim_version = LFSIM_VERSION;
#endif
  if (o.focal_depth) {
    h.planes.focal_depth = *o.focal_depth;
    h.planes.focal_depth_source = "option";
  } else {
    h.planes.focal_depth_source = "sweep";
  }

  std::atomic<int> done{0};
  std::mutex progress;
  const bool show = !o.quiet && ::isatty(STDERR_FILENO);
  const int n = static_cast<int>(cap.views.size());
  tbb::task_arena arena(o.threads > 0 ? o.threads : tbb::task_arena::automatic);
  arena.execute([&] {
    formats::write_slab(
        output, h, has_depth,
        [&](std::size_t i, std::uint8_t* rgba, float* depth) {
          load_view(cap.views[i], cap.encoding, rgba);
          if (depth) load_depth(cap.views[i], depth);
          const int k = ++done;
          if (show) {
            std::lock_guard<std::mutex> lock(progress);
            std::fprintf(stderr, "\rlfsim lightfield build: %d/%d views", k, n);
            if (k == n) std::fprintf(stderr, "\n");
          }
        },
        [&](formats::SlabHeader& hh, const std::uint8_t* base) {
          // Depth blocks (a simulated dataset's AOV depth) know the scene's
          // depth range better than the markers do.
          if (!cap.depth_range)
            if (const auto r = detail::depth_range_from_depth(hh, base)) hh.planes.depth_range = r;
          if (!o.focal_depth) hh.planes.focal_depth = detail::sweep_focal_depth(hh, base);
          h.planes = hh.planes;
        });
  });
  rep.bytes = fs::file_size(output);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace lfsim::lightfield
