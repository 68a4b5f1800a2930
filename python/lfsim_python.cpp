// The Python module `lfsim` (docs/python.md): the renderer, the camera model,
// simulate, calibrate, verify and the light field, with numpy arrays in and
// out. Every long call releases the GIL; InputError becomes ValueError with
// the same message, every other failure RuntimeError.
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <charconv>
#include <cmath>
#include <exception>
#include <utility>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "lfsim/calib/calibrate.h"
#include "lfsim/calib/verify.h"
#include "lfsim/core/camera.h"
#include "lfsim/core/error.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/calibration.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/external.h"
#include "lfsim/calib/trajectory.h"
#include "lfsim/formats/truth.h"
#include "lfsim/lightfield/build.h"
#include "lfsim/lightfield/capture.h"
#include "lfsim/lightfield/lightfield.h"
#include "lfsim/lightfield/render.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"
#include "lfsim/scenes/loader.h"
#include "lfsim/sim/rig.h"
#include "lfsim/sim/simulate.h"
#include "lightfield_gate.h"
#include "verify_inputs.h"

namespace py = pybind11;
namespace fs = std::filesystem;
using namespace lfsim;

namespace {

using Defines = std::optional<std::map<std::string, py::object>>;

// -D values as the command line takes them: strings, numbers and booleans.
std::map<std::string, std::string> define_strings(const Defines& defines) {
  std::map<std::string, std::string> out;
  if (!defines) return out;
  for (const auto& [name, value] : *defines) {
    if (py::isinstance<py::bool_>(value)) out[name] = value.cast<bool>() ? "true" : "false";
    else out[name] = py::str(value).cast<std::string>();
  }
  return out;
}

// json.loads of our own JSON: Python dicts, lists, numbers and strings.
py::object to_python(const Json& j) { return py::module_::import("json").attr("loads")(j.dump()); }

py::array_t<double> matrix4(const Rigid3& T) {
  py::array_t<double> a({4, 4});
  auto m = a.mutable_unchecked<2>();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = T.matrix()(r, c);
  return a;
}

Rigid3 rigid_from_array(const py::array_t<double, py::array::c_style | py::array::forcecast>& a, const char* what) {
  if (a.ndim() != 2 || a.shape(0) != 4 || a.shape(1) != 4)
    throw InputError(std::string(what) + ": expected a 4x4 rigid transform (camera to world)");
  auto m = a.unchecked<2>();
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = m(r, c);
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  if (!M.allFinite() || (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0 ||
      (M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-12)
    throw InputError(std::string(what) + ": expected a rigid transform (orthonormal rotation, last row 0 0 0 1)");
  Rigid3 T = Rigid3::Identity();
  T.linear() = R;
  T.translation() = M.topRightCorner<3, 1>();
  return T;
}

// A render's channels: H x W x C float32 for colour (R, G, B[, A]), else a
// dict of H x W arrays by channel name.
py::object image_to_python(const render::ImageBuffer& img) {
  const std::size_t C = img.channels.size(), H = img.height, W = img.width;
  const bool colour = C >= 3 && img.channels[0] == "R" && img.channels[1] == "G" && img.channels[2] == "B" &&
                      (C == 3 || (C == 4 && img.channels[3] == "A"));
  if (colour) {
    py::array_t<float> a({H, W, C});
    float* p = a.mutable_data();
    for (std::size_t i = 0; i < H * W * C; ++i) p[i] = static_cast<float>(img.data[i]);
    return a;
  }
  py::dict d;
  for (std::size_t c = 0; c < C; ++c) {
    py::array_t<float> a({H, W});
    float* p = a.mutable_data();
    for (std::size_t i = 0; i < H * W; ++i) p[i] = static_cast<float>(img.data[i * C + c]);
    d[py::str(img.channels[c])] = a;
  }
  return d;
}

// Runs a Python progress callback from a C++ thread: the first Python error
// it raises is kept and raised again once the call returns.
class Progress {
 public:
  explicit Progress(std::optional<py::function> f) : f_(std::move(f)) {}
  bool active() const { return f_.has_value(); }
  // Runs on the renderer's progress thread, which must not see an exception.
  void operator()(std::size_t done, std::size_t total) {
    py::gil_scoped_acquire gil;
    if (error_) return;
    try {
      (*f_)(done, total);
    } catch (...) {
      error_ = std::current_exception();
    }
  }
  void rethrow() {
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
  }

 private:
  std::optional<py::function> f_;
  std::exception_ptr error_;
};

py::object render_scene(const std::string& scene, const Defines& defines, std::optional<int> spp,
                        std::optional<std::string> integrator, std::optional<long long> seed, std::optional<int> threads,
                        std::optional<py::function> progress) {
  render::SceneOptions so;
  so.load.defines = define_strings(defines);
  if (spp) {
    if (*spp <= 0) throw InputError("spp=" + std::to_string(*spp) + ": expected a positive number of samples per pixel");
    so.spp_override = *spp;
  }
  if (integrator) so.integrator_override = *integrator;
  if (seed) {
    if (*seed < 0) throw InputError("seed=" + std::to_string(*seed) + ": expected a seed >= 0");
    so.seed_override = *seed;
  }
  render::RenderOptions ro;
  ro.threads = threads.value_or(0);
  if (ro.threads < 0) throw InputError("threads=" + std::to_string(ro.threads) + ": expected 0 (all cores) or more");
  ro.progress = false;
  ro.quiet = true;
  Progress cb(std::move(progress));
  if (cb.active()) ro.on_progress = [&cb](std::size_t d, std::size_t t) { cb(d, t); };
  render::RenderResult r;
  {
    py::gil_scoped_release nogil;
    const scenes::NodePtr root = scenes::load_scene_file(scenes::resolve_scene_argument(scene), so.load);
    const auto built = render::build_scene(*root, so);
    r = render::render(*built, ro);
  }
  cb.rethrow();
  return image_to_python(r.image);
}

CameraModel make_camera(int width, int height, double fx, double fy, std::optional<double> cx, std::optional<double> cy,
                        const std::vector<double>& dist) {
  CameraModel c = CameraModel::pinhole(width, height, fx, fy);
  if (cx) c.cx = *cx;
  if (cy) c.cy = *cy;
  if (dist.size() > 5) throw InputError("dist: expected at most 5 coefficients (k1, k2, p1, p2, k3)");
  for (std::size_t i = 0; i < dist.size(); ++i) c.dist[i] = dist[i];
  c.Check();
  return c;
}

using Points = py::array_t<double, py::array::c_style | py::array::forcecast>;

void check_points(const Points& p, py::ssize_t dim, const char* what) {
  if (!(p.ndim() == 2 && p.shape(1) == dim) && !(p.ndim() == 1 && p.shape(0) == dim))
    throw InputError(std::string(what) + ": expected an N x " + std::to_string(dim) + " array");
}

// Maps each row of an N x IN array through `f` (-> optional OUT-vector)
// without the GIL: (N x OUT values, N valid). Rows without a result (behind
// the camera, beyond the valid radius, no preimage) are NaN in the values and
// false in the mask.
template <int IN, int OUT, class F>
py::tuple map_rows(const Points& p, const char* what, F&& f) {
  check_points(p, IN, what);
  const py::ssize_t n = p.ndim() == 1 ? 1 : p.shape(0);
  py::array_t<double> out({n, py::ssize_t(OUT)});
  py::array_t<bool> ok(n);
  const double* in = p.data();
  double* o = out.mutable_data();
  bool* m = ok.mutable_data();
  {
    py::gil_scoped_release nogil;
    for (py::ssize_t i = 0; i < n; ++i) {
      const auto r = f(Eigen::Map<const Eigen::Matrix<double, IN, 1>>(in + IN * i));
      m[i] = r.has_value();
      for (int k = 0; k < OUT; ++k) o[OUT * i + k] = r ? (*r)[k] : std::numeric_limits<double>::quiet_NaN();
    }
  }
  return py::make_tuple(out, ok);
}

py::tuple project(const CameraModel& c, const Points& p) {
  return map_rows<3, 2>(p, "project(points)", [&](const Vec3& x) { return c.project(x); });
}

py::tuple unproject(const CameraModel& c, const Points& p) {
  return map_rows<2, 3>(p, "unproject(pixels)", [&](const Vec2& x) { return c.unproject(x); });
}

py::array_t<double> camera_matrix(const CameraModel& c) {
  py::array_t<double> K({3, 3});
  auto k = K.mutable_unchecked<2>();
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 3; ++col) k(r, col) = 0;
  k(0, 0) = c.fx;
  k(1, 1) = c.fy;
  k(0, 2) = c.cx;
  k(1, 2) = c.cy;
  k(2, 2) = 1;
  return K;
}

py::dict simulate(const std::string& rig_name, const fs::path& out, const Defines& parameters, std::optional<int> spp,
                  std::optional<std::string> integrator, std::optional<int> threads, const std::string& shard,
                  std::optional<py::function> progress) {
  sim::SimulateOptions o;
  o.output = out;
  o.threads = threads.value_or(0);
  o.quiet = true;
  o.progress = false;
  const auto slash = shard.find('/');
  const auto whole_int = [](const std::string& text, int& value) {
    const char* end = text.data() + text.size();
    const auto r = std::from_chars(text.data(), end, value);
    return !text.empty() && r.ec == std::errc() && r.ptr == end;
  };
  if (slash == std::string::npos || !whole_int(shard.substr(0, slash), o.shard) ||
      !whole_int(shard.substr(slash + 1), o.shard_count))
    throw InputError("shard=" + shard + ": expected K/N, e.g. 3/8");
  o.Check();
  // simulate calls back on this thread, between views.
  std::optional<py::function> f = std::move(progress);
  if (f) {
    o.on_progress = [&f](int done, int total) {
      py::gil_scoped_acquire gil;
      (*f)(done, total);
    };
  }
  const std::map<std::string, std::string> params = define_strings(parameters);
  sim::SimulateReport r;
  {
    py::gil_scoped_release nogil;
    sim::Rig rig = sim::load_rig(rig_name, params);
    sim::apply_overrides(rig, spp.value_or(0), integrator.value_or(""));
    r = sim::simulate(rig, o);
  }
  py::dict d;
  d["dataset"] = fs::absolute(out);
  d["views"] = r.views_total;
  d["views_rendered"] = r.views_rendered;
  d["setup_s"] = r.setup_s;
  d["render_s"] = r.render_s;
  d["integrator"] = r.integrator;
  d["reason"] = r.reason;
  d["complete"] = r.complete;
  return d;
}

py::dict calibrate(const fs::path& dataset, std::optional<fs::path> output, bool intrinsics, bool overlays,
                   std::optional<int> threads) {
  calib::CalibrateOptions o;
  o.quiet = true;
  o.overlays = overlays;
  o.estimate_intrinsics = intrinsics;
  if (output) o.output = *output;
  if (threads) {
    if (*threads < 0) throw InputError("threads=" + std::to_string(*threads) + ": expected 0 (all cores) or more");
    o.detector.threads = *threads;
    o.bundle.threads = *threads;
  }
  o.Check();
  calib::CalibrationReport r;
  {
    py::gil_scoped_release nogil;
    r = calib::calibrate(dataset, o);
  }
  py::dict d;
  d["failure"] = r.failure;
  d["views"] = r.views;
  d["views_ok"] = r.views_ok;
  d["detections"] = r.detections;
  d["rms_px"] = r.rms_px;
  d["warnings"] = r.warnings;
  d["summary"] = r.summary(false);
  d["calibration_json"] = r.calibration_json;
  d["calibration"] = r.calibration_json.empty() ? py::object(py::none()) : to_python(read_json_file(r.calibration_json));
  return d;
}

py::dict verify(const fs::path& dataset, const std::vector<fs::path>& calibrations, std::optional<fs::path> output_dir,
                const std::map<std::string, double>& thresholds, const cli::ExternalArgs& external) {
  calib::VerifyOptions o;
  o.quiet = true;
  o.calibrations = calibrations;
  if (output_dir) o.output_dir = *output_dir;
  for (const auto& [k, v] : thresholds) o.thresholds.set(k, v, "thresholds");
  o.external = cli::external_inputs(external, cli::OptionSpelling::kPython);
  cli::refuse_verify_overwriting_inputs(dataset, calibrations, external, output_dir ? *output_dir : fs::path(), "output_dir");
  calib::VerifyResult r;
  {
    py::gil_scoped_release nogil;
    r = calib::verify(dataset, o);
  }
  py::dict d;
  d["passed"] = r.passed;
  d["failures"] = r.failures;
  d["table"] = r.table;
  d["verification"] = to_python(r.verification);
  return d;
}

py::dict truth(const fs::path& dataset) {
  std::optional<formats::Truth> t;
  {
    py::gil_scoped_release nogil;
    t = formats::read_truth(dataset);
  }
  if (!t) throw InputError((dataset / "truth.json").string() + ": not found (a simulated dataset has one)");
  py::dict d;
  d["camera"] = t->camera;
  py::list views;
  for (const auto& v : t->views) {
    py::dict e;
    e["name"] = v.name;
    e["T_world_cam"] = matrix4(v.T_world_cam);
    e["time_s"] = v.time_s ? py::object(py::float_(*v.time_s)) : py::object(py::none());
    views.append(e);
  }
  d["views"] = views;
  py::dict tags;
  for (const auto& tag : t->tags) {
    py::dict e;
    e["family"] = tag.family;
    e["size"] = tag.size;
    e["T_world_tag"] = matrix4(tag.T_world_tag);
    if (tag.corners_world) {
      py::array_t<double> c({4, 3});
      auto m = c.mutable_unchecked<2>();
      for (int i = 0; i < 4; ++i)
        for (int k = 0; k < 3; ++k) m(i, k) = (*tag.corners_world)[i][k];
      e["corners_world"] = c;
    }
    tags[py::int_(tag.id)] = e;
  }
  d["tags"] = tags;
  d["json"] = to_python(formats::to_json(*t));
  return d;
}

py::dict lightfield_build(const fs::path& input, const fs::path& output, const std::string& poses,
                          std::optional<fs::path> calibration, bool force, std::optional<double> focal_depth,
                          std::optional<int> threads) {
  cli::GateSettings gs;
  if (calibration) gs.calibration = *calibration;
  if (focal_depth) gs.focal_depth = *focal_depth;
  lightfield::BuildOptions bo;
  if (focal_depth) bo.focal_depth = *focal_depth;
  bo.threads = threads.value_or(0);
  bo.quiet = true;
  lightfield::BuildReport r;
  cli::GatedCapture gc;
  {
    py::gil_scoped_release nogil;
    gc = cli::read_and_gate(input, poses, gs);
    if (!gc.gate.passed && force) gc.capture.forced = true;
    if (gc.gate.passed || force) r = lightfield::build_slab(gc.capture, output, bo);
  }
  if (!gc.gate.passed && !force)
    throw py::value_error("the gate refused " + input.string() + ":\n" + gc.gate.report +
                          "nothing was built (force=True builds anyway and records it in the slab)");
  py::dict d;
  d["slab"] = fs::absolute(output);
  d["views"] = r.header.views.size();
  d["focal_depth"] = r.header.planes.focal_depth;
  d["bytes"] = r.bytes;
  d["seconds"] = r.seconds;
  d["gate"] = gc.gate.report;
  d["forced"] = gc.capture.forced;
  d["notes"] = gc.capture.notes;
  return d;
}

py::dict lightfield_render(const lightfield::LightField& lf, const CameraModel& camera,
                           const py::array_t<double, py::array::c_style | py::array::forcecast>& T_world_cam,
                           const std::string& method, std::optional<double> focal_depth, double aperture, int k,
                           std::optional<int> threads) {
  lightfield::RenderOptions o;
  o.method = lightfield::parse_method(method, "method");
  if (focal_depth) o.focal_depth = *focal_depth;
  o.aperture = aperture;
  o.k = k;
  o.threads = threads.value_or(0);
  const Rigid3 T = rigid_from_array(T_world_cam, "T_world_cam");
  lightfield::NovelView v;
  {
    py::gil_scoped_release nogil;
    v = lightfield::render_view(lf, camera, T, o);
  }
  py::dict d;
  py::array_t<float> rgb({py::ssize_t(v.height), py::ssize_t(v.width), py::ssize_t(3)});
  std::memcpy(rgb.mutable_data(), v.rgb.data(), v.rgb.size() * sizeof(float));
  py::array_t<std::uint8_t> cov({py::ssize_t(v.height), py::ssize_t(v.width)});
  std::memcpy(cov.mutable_data(), v.coverage.data(), v.coverage.size());
  d["rgb"] = rgb;
  d["covered"] = py::module_::import("numpy").attr("asarray")(cov).attr("__eq__")(255);
  d["uncovered"] = v.uncovered;
  if (!v.depth.empty()) {
    py::array_t<float> depth({py::ssize_t(v.height), py::ssize_t(v.width)});
    std::memcpy(depth.mutable_data(), v.depth.data(), v.depth.size() * sizeof(float));
    d["depth"] = depth;
  }
  return d;
}

}  // namespace

PYBIND11_MODULE(lfsim, m) {
  m.doc() = "lfsim: light-field acquisition simulator with calibration verification (docs/python.md)";
  m.attr("__version__") = LFSIM_VERSION;
  // InputError (bad user data: file, line or key, what was expected) -> ValueError.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });

  py::class_<CameraModel>(m, "Camera", "The camera model of lfsim (OpenCV's pinhole with k1, k2, p1, p2, k3; "
                                       "pixel (i, j) has its centre at x = j, y = i)")
      .def(py::init(&make_camera), py::arg("width"), py::arg("height"), py::arg("fx"), py::arg("fy"),
           py::arg("cx") = py::none(), py::arg("cy") = py::none(), py::arg("dist") = std::vector<double>{},
           "cx, cy default to the image centre (W/2 - 0.5, H/2 - 0.5); dist: k1, k2, p1, p2, k3")
      .def_readonly("width", &CameraModel::width)
      .def_readonly("height", &CameraModel::height)
      .def_readonly("fx", &CameraModel::fx)
      .def_readonly("fy", &CameraModel::fy)
      .def_readonly("cx", &CameraModel::cx)
      .def_readonly("cy", &CameraModel::cy)
      .def_property_readonly("dist", [](const CameraModel& c) { return std::vector<double>(c.dist.begin(), c.dist.end()); })
      .def_property_readonly("K", &camera_matrix, "3x3 camera matrix, as OpenCV takes it")
      .def_property_readonly("valid_radius", &CameraModel::valid_radius)
      .def("project", &project, py::arg("points"),
           "N x 3 camera-frame points -> (N x 2 pixels, N valid); invalid rows are NaN")
      .def("unproject", &unproject, py::arg("pixels"),
           "N x 2 pixels -> (N x 3 unit rays in the camera frame, N valid); invalid rows are NaN")
      .def("__repr__", [](const CameraModel& c) {
        return "lfsim.Camera(" + std::to_string(c.width) + "x" + std::to_string(c.height) + ", fx=" +
               std::to_string(c.fx) + ", fy=" + std::to_string(c.fy) + ")";
      });

  m.def("render", &render_scene, py::arg("scene"), py::arg("defines") = py::none(), py::arg("spp") = py::none(),
        py::arg("integrator") = py::none(), py::arg("seed") = py::none(), py::arg("threads") = py::none(),
        py::arg("progress") = py::none(),
        "Renders a scene file or built-in scene name: float32 H x W x C (R, G, B[, A]), or a dict of H x W arrays "
        "by channel for AOVs. progress(done, total) is called with tiles done.");
  m.def("simulate", &simulate, py::arg("rig"), py::arg("out"), py::arg("parameters") = py::none(),
        py::arg("spp") = py::none(), py::arg("integrator") = py::none(), py::arg("threads") = py::none(),
        py::arg("shard") = "1/1", py::arg("progress") = py::none(),
        "Simulates a rig (file or built-in name) into the dataset folder `out`; progress(done, total) per view.");
  m.def("calibrate", &calibrate, py::arg("dataset"), py::arg("output") = py::none(), py::arg("intrinsics") = false,
        py::arg("overlays") = true, py::arg("threads") = py::none(),
        "Calibrates a dataset; returns the report and the parsed calibration.json (None when it failed).");
  m.def(
      "verify",
      [](const fs::path& dataset, const std::vector<fs::path>& calibrations, std::optional<fs::path> output_dir,
         const std::map<std::string, double>& thresholds, std::optional<fs::path> poses, std::optional<std::string> format,
         const std::string& align, double time_tolerance, double time_offset, double rpe_delta,
         const std::string& rpe_unit, std::optional<fs::path> detections, std::optional<std::string> pixel_convention,
         std::optional<std::string> corner_order) {
        cli::ExternalArgs e{poses, detections, format, pixel_convention, corner_order, align, rpe_unit,
                   time_tolerance, time_offset, rpe_delta};
        return verify(dataset, calibrations, output_dir, thresholds, e);
      },
      py::arg("dataset"), py::arg("calibrations") = std::vector<fs::path>{}, py::arg("output_dir") = py::none(),
      py::arg("thresholds") = std::map<std::string, double>{}, py::arg("poses") = py::none(),
      py::arg("format") = py::none(), py::arg("align") = "se3", py::arg("time_tolerance") = 0.01,
      py::arg("time_offset") = 0.0, py::arg("rpe_delta") = 1.0, py::arg("rpe_unit") = "frames",
      py::arg("detections") = py::none(), py::arg("pixel_convention") = py::none(), py::arg("corner_order") = py::none(),
      "Verifies calibrations (or another program's poses / detections, as `lfsim verify --poses/--detections`) "
      "against the dataset's truth; returns passed, failures, the table and the parsed verification.json.");
  m.def("truth", &truth, py::arg("dataset"),
        "The dataset's truth.json: camera, views (T_world_cam 4x4), tags (corners_world 4x3) and the raw JSON.");

  py::class_<lightfield::LightField>(m, "LightField", "A light slab opened from disk (memory-mapped)")
      .def(py::init([](const fs::path& p) {
             py::gil_scoped_release nogil;
             return lightfield::LightField::open(p);
           }),
           py::arg("slab"))
      .def("render", &lightfield_render, py::arg("camera"), py::arg("T_world_cam"), py::arg("method") = "quadrilinear",
           py::arg("focal_depth") = py::none(), py::arg("aperture") = 0.0, py::arg("k") = 4,
           py::arg("threads") = py::none(),
           "A novel view: dict with rgb (float32 H x W x 3, linear), covered (bool H x W), depth (depth method)");
  m.def("lightfield_build", &lightfield_build, py::arg("input"), py::arg("out"), py::arg("poses") = "calibration",
        py::arg("calibration") = py::none(), py::arg("force") = false, py::arg("focal_depth") = py::none(),
        py::arg("threads") = py::none(),
        "Builds a light slab from a dataset (gated as `lfsim lightfield build` gates it), a COLMAP model or an HCI "
        "scene.");
}
