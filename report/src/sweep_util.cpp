#include "sweep_util.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lfsim/core/error.h"
#include "lfsim/render/scene.h"

namespace fs = std::filesystem;

namespace lfsim::report::detail {

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string num(double v, const char* fmt) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

std::string short_num(double v) { return num(v, std::abs(v) >= 100 ? "%.0f" : "%.2g"); }

Json cell(std::optional<double> v) {
  if (!v || !std::isfinite(*v)) return nullptr;
  return *v;
}

Table rows_where(const Table& table, const std::string& key, const std::string& value,
                 std::vector<std::size_t>* indices) {
  Table out;
  out.columns = table.columns;
  int k = -1;
  for (std::size_t c = 0; c < table.columns.size(); ++c)
    if (table.columns[c].key == key) k = static_cast<int>(c);
  LFSIM_CHECK(k >= 0);
  for (std::size_t r = 0; r < table.rows.size(); ++r) {
    const Json& v = table.rows[r].at(static_cast<std::size_t>(k));
    if (v.is_string() && v.get<std::string>() == value) {
      out.rows.push_back(table.rows[r]);
      if (indices) indices->push_back(r);
    }
  }
  return out;
}

SceneCamera scene_camera(const std::string& scene_argument) {
  const std::unique_ptr<render::Scene> scene = render::load_scene(scene_argument);
  const CameraModel* model = scene->sensor().camera_model();
  if (!model) throw InputError("scene " + scene_argument + ": its sensor has no pinhole camera model");
  return {*model, scene->sensor().T_world_cam()};
}

CameraModel scaled_camera(const CameraModel& c, int w) {
  const double s = double(w) / c.width;
  CameraModel o = c;
  o.width = w;
  o.height = std::max(1, int(std::lround(c.height * s)));
  o.fx *= s;
  o.fy *= s;
  o.cx = (c.cx + 0.5) * s - 0.5;
  o.cy = (c.cy + 0.5) * s - 0.5;
  return o;
}

bool write_thumbnail(const fs::path& src, const fs::path& dst, int width) {
  cv::Mat img;
  try {
    img = cv::imread(src.string(), cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
    return false;
  }
  if (img.empty()) return false;
  if (img.depth() != CV_8U) img.convertTo(img, CV_8U, img.depth() == CV_16U ? 1.0 / 257 : 1.0);
  if (img.cols > width) {
    const int h = std::max(1, int(std::lround(double(img.rows) * width / img.cols)));
    cv::resize(img, img, cv::Size(width, h), 0, 0, cv::INTER_AREA);
  }
  fs::create_directories(dst.parent_path());
  std::vector<uchar> bytes;
  cv::imencode(".png", img, bytes);
  write_file_atomic(dst, std::string(bytes.begin(), bytes.end()));
  return true;
}

}  // namespace lfsim::report::detail
