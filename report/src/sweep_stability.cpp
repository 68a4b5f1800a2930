// The numerical stability sweep (report.h): the hard cases of the
// calibration tests, each built as a small synthetic image (the printed
// pattern of scenes::TagMarker, sampled 4 x 4 per pixel through core's camera
// model, optionally through a mirror plane, under occluders and noise) and
// run through detection and PnP; a row per case with what happened, the
// errors against the exact truth and the time.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <random>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lfsim/calib/detect.h"
#include "lfsim/calib/pnp.h"
#include "lfsim/core/camera.h"
#include "lfsim/report/report.h"
#include "lfsim/report/stability.h"
#include "lfsim/scenes/apriltag_marker.h"
#include "sweep_util.h"

namespace lfsim::report {

namespace {

constexpr double kDeg = M_PI / 180.0;

struct Rect {
  double x0, y0, x1, y1;
};

struct Scene {
  CameraModel camera = CameraModel::pinhole(640, 480, 500, 500);
  std::vector<Rigid3> T_world_cam{Rigid3::Identity()};
  std::vector<scenes::TagMarker> tags;
  std::optional<calib::Plane> mirror;  // tags drawn through it only
  std::vector<Rect> occluders;
  double noise = 0.004;
};

Rigid3 pose(const Vec3& p, double yaw, double pitch, double roll) {
  Rigid3 T = Rigid3::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Vec3::UnitY()) * Eigen::AngleAxisd(pitch, Vec3::UnitX()) *
                Eigen::AngleAxisd(roll, Vec3::UnitZ()))
                   .toRotationMatrix();
  T.translation() = p;
  return T;
}

std::uint8_t srgb(double v) {
  v = std::clamp(v, 0.0, 1.0);
  const double e = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1 / 2.4) - 0.055;
  return static_cast<std::uint8_t>(std::lround(e * 255));
}
double unsrgb(std::uint8_t c) {
  const double e = c / 255.0;
  return e <= 0.04045 ? e / 12.92 : std::pow((e + 0.055) / 1.055, 2.4);
}

// cam <- tag of one drawn layer (improper through the mirror).
Affine3 layer(const Scene& s, const Rigid3& T_world_cam, const scenes::TagMarker& t) {
  Affine3 M = Affine3::Identity();
  if (s.mirror) M.matrix() = calib::reflection(*s.mirror);
  return Affine3(T_world_cam.inverse().matrix() * M.matrix() * t.T_world_tag.matrix());
}

calib::GreyImage synthesize(const Scene& s, const Rigid3& T_world_cam, std::uint64_t seed) {
  const CameraModel& cam = s.camera;
  std::vector<double> img(static_cast<std::size_t>(cam.width) * cam.height, 0.0);
  constexpr int kSub = 4;
  std::vector<std::optional<Vec2>> rays;  // normalised ray per sub-sample, row-major
  rays.reserve(img.size() * kSub * kSub);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x)
      for (int j = 0; j < kSub; ++j)
        for (int i = 0; i < kSub; ++i)
          rays.push_back(cam.unproject_normalized(Vec2(x - 0.5 + (i + 0.5) / kSub, y - 0.5 + (j + 0.5) / kSub)));
  std::vector<Affine3> tag_from_cam;
  for (const scenes::TagMarker& t : s.tags) tag_from_cam.push_back(layer(s, T_world_cam, t).inverse());
  for (std::size_t p = 0; p < img.size(); ++p) {
    double sum = 0;
    for (int k = 0; k < kSub * kSub; ++k) {
      const std::optional<Vec2>& n = rays[p * kSub * kSub + k];
      double v = 0.7;  // background
      double best_t = INFINITY;
      for (std::size_t ti = 0; ti < s.tags.size() && n; ++ti) {
        const scenes::TagMarker& t = s.tags[ti];
        const Vec3 o = tag_from_cam[ti].translation();
        if (!(o.z() < 0)) continue;  // the printed face looks along -z: seen from behind
        const Vec3 d = tag_from_cam[ti].linear() * Vec3(n->x(), n->y(), 1.0);
        if (!(std::abs(d.z()) > 1e-15)) continue;
        const double tt = -o.z() / d.z();
        if (!(tt > 0) || tt >= best_t) continue;
        const Vec3 q = o + tt * d;
        if (std::max(std::abs(q.x()), std::abs(q.y())) > t.half_extent()) continue;
        best_t = tt;
        v = t.reflectance(q.x(), q.y());
      }
      sum += v;
    }
    img[p] = sum / (kSub * kSub);
  }
  for (const Rect& r : s.occluders)
    for (int y = std::max(0, static_cast<int>(r.y0)); y < std::min(cam.height, static_cast<int>(r.y1)); ++y)
      for (int x = std::max(0, static_cast<int>(r.x0)); x < std::min(cam.width, static_cast<int>(r.x1)); ++x)
        img[static_cast<std::size_t>(y) * cam.width + x] = 0.3;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, s.noise);
  calib::GreyImage g;
  g.width = cam.width;
  g.height = cam.height;
  g.encoded.resize(img.size());
  g.linear.resize(img.size());
  for (std::size_t p = 0; p < img.size(); ++p) {
    g.encoded[p] = srgb(img[p] + (s.noise > 0 ? noise(rng) : 0.0));
    g.linear[p] = static_cast<float>(unsrgb(g.encoded[p]));
  }
  return g;
}

struct Outcome {
  std::string status;
  double corner_px = std::nan(""), rot_deg = std::nan(""), pos_mm = std::nan("");
  int detected = 0, expected = 0;
  double seconds = 0;  // detection and PnP, synthesis excluded
  std::string note;
};

// A half-size thumbnail of a case's first image, for the report's strip.
void write_thumbnail(const calib::GreyImage& g, const std::filesystem::path& path) {
  cv::Mat full(g.height, g.width, CV_8UC1, const_cast<std::uint8_t*>(g.encoded.data()));
  cv::Mat half;
  cv::resize(full, half, cv::Size(g.width / 2, g.height / 2), 0, 0, cv::INTER_AREA);
  std::vector<unsigned char> png;
  cv::imencode(".png", half, png);
  write_file_atomic(path, std::string(png.begin(), png.end()));
}

// Detection and (direct tags) PnP of every view of `s`; `expect_detection`:
// whether the tags are meant to be found (a cut or hidden tag need not be).
Outcome run_case(const Scene& s, const calib::DetectorOptions& dopt, bool expect_detection, std::uint64_t seed,
                 const std::filesystem::path& thumbnail) {
  calib::TagDetector detector(dopt);
  Outcome out;
  std::vector<double> corner, rot, pos;
  int wrong = 0, ambiguous = 0;
  std::string pose_notes;
  for (std::size_t v = 0; v < s.T_world_cam.size(); ++v) {
    const calib::GreyImage img = synthesize(s, s.T_world_cam[v], seed + v);
    if (v == 0 && !thumbnail.empty()) write_thumbnail(img, thumbnail);
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<calib::TagDetection> dets = detector.detect(img);
    std::vector<calib::MarkerInfo> markers;
    for (const scenes::TagMarker& t : s.tags) {
      ++out.expected;
      markers.push_back({t.id, t.family, t.size, t.T_world_tag});
      const Affine3 L = layer(s, s.T_world_cam[v], t);
      for (const calib::TagDetection& d : dets) {
        if (d.id != t.id || d.family != t.family) continue;
        if (d.mirrored != s.mirror.has_value()) {
          ++wrong;
          continue;
        }
        ++out.detected;
        double worst = 0;
        for (int k = 0; k < 4; ++k) {
          const Vec3 c = L * (t.T_world_tag.inverse() * t.corner_world(k));
          const std::optional<Vec2> truth = s.camera.project(c);
          worst = std::max(worst, truth ? (d.corners[k] - *truth).norm() : INFINITY);
        }
        corner.push_back(worst);
      }
    }
    wrong += static_cast<int>(std::count_if(dets.begin(), dets.end(), [&](const calib::TagDetection& d) {
      return std::none_of(s.tags.begin(), s.tags.end(), [&](const scenes::TagMarker& t) { return t.id == d.id; });
    }));
    if (s.mirror || dets.empty()) {
      out.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      continue;
    }
    const calib::ViewPose p = calib::estimate_view_pose(s.camera, dets, markers);
    out.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (p.status != calib::Status::kOk) {
      pose_notes = "pose " + std::string(calib::status_name(p.status)) + (p.note.empty() ? "" : ": " + p.note);
      if (p.candidates.empty()) continue;
      // Left undecided: the errors of the candidate nearer the truth (the
      // truth must be one of the two).
      ++ambiguous;
      std::size_t best = 0;
      double best_rot = INFINITY;
      for (std::size_t k = 0; k < p.candidates.size(); ++k) {
        const double r = rotation_angle_between(p.candidates[k].T_world_cam.linear(), s.T_world_cam[v].linear());
        if (r < best_rot) {
          best_rot = r;
          best = k;
        }
      }
      rot.push_back(best_rot / kDeg);
      pos.push_back((p.candidates[best].T_world_cam.translation() - s.T_world_cam[v].translation()).norm() * 1e3);
      pose_notes += "; errors of the candidate nearer the truth";
      continue;
    }
    if (p.ambiguous) ++ambiguous;
    const Rigid3 T = p.ambiguous ? p.candidates.front().T_world_cam : p.T_world_cam;
    rot.push_back(rotation_angle_between(T.linear(), s.T_world_cam[v].linear()) / kDeg);
    pos.push_back((T.translation() - s.T_world_cam[v].translation()).norm() * 1e3);
  }
  out.corner_px = corner.empty() ? std::nan("") : *std::max_element(corner.begin(), corner.end());
  out.rot_deg = rot.empty() ? std::nan("") : *std::max_element(rot.begin(), rot.end());
  out.pos_mm = pos.empty() ? std::nan("") : *std::max_element(pos.begin(), pos.end());
  if (wrong > 0) {
    out.status = "FAILED";
    out.note = std::to_string(wrong) + " false or wrongly mirrored detection(s)";
  } else if (out.detected == 0) {
    out.status = expect_detection ? "FAILED" : "ok";
    out.note = expect_detection ? "not detected" : "not detected (refused, as it should be)";
  } else if (!(out.corner_px < 1.0)) {
    out.status = "FAILED";
    out.note = "a corner is off by more than 1 px";
  } else {
    out.status = ambiguous ? "ambiguous" : "ok";
    out.note = std::to_string(out.detected) + "/" + std::to_string(out.expected) + " detected";
    if (ambiguous) out.note += "; the single-tag IPPE ambiguity is left open";
  }
  if (!pose_notes.empty()) out.note += "; " + pose_notes;
  return out;
}

struct Case {
  std::string name, what;
  std::function<Scene()> build;
  bool mirrored = false;
  std::string family = "tag36h11";
  bool expect_detection = true;
};

scenes::TagMarker tag(int id, double size, const Rigid3& T, const std::string& family = "tag36h11") {
  scenes::TagMarker t;
  t.family = family;
  t.id = id;
  t.size = size;
  t.border = size * 0.15;
  t.T_world_tag = T;
  return t;
}

// Four tags on a plane 1.2 m in front of the camera (multi-tag PnP).
std::vector<scenes::TagMarker> board(const Rigid3& T_world_board) {
  std::vector<scenes::TagMarker> out;
  int id = 0;
  for (double y : {-0.16, 0.16})
    for (double x : {-0.2, 0.2}) out.push_back(tag(id++, 0.12, T_world_board * pose(Vec3(x, y, 0), 0, 0, 0)));
  return out;
}

std::vector<Case> cases() {
  std::vector<Case> c;
  c.push_back({"frontal (baseline)", "one 0.1 m tag at 1 m, facing the camera", [] {
                 Scene s;
                 s.tags = {tag(3, 0.1, pose(Vec3(0, 0, 1), 0, 0, 0))};
                 return s;
               }});
  c.push_back({"steep tag (75 deg)", "one tag turned 75 deg about its vertical axis", [] {
                 Scene s;
                 s.tags = {tag(4, 0.12, pose(Vec3(0, 0, 0.8), 75 * kDeg, 0, 0))};
                 return s;
               }});
  c.push_back({"tiny tag (14 px)", "a 0.1 m tag at 3.5 m: 14 px side", [] {
                 Scene s;
                 s.tags = {tag(5, 0.1, pose(Vec3(0.05, 0.02, 3.5), 0, 0, 0.2))};
                 return s;
               }});
  c.push_back({"mirrored tagStandard41h12", "a tagStandard41h12 seen only through a mirror (its mirrored code must not "
                                            "decode as another id)",
               [] {
                 Scene s;
                 s.mirror = calib::Plane{Vec3(0, 0, -1), -1.5};
                 Rigid3 flip = Rigid3::Identity();
                 flip.linear() = Vec3(-1, 1, 1).asDiagonal();
                 Affine3 M = Affine3::Identity();
                 M.matrix() = calib::reflection(*s.mirror);
                 const Rigid3 virt = pose(Vec3(0, 0, 2.0), 0.2, 0.1, 0);
                 Rigid3 actual;
                 actual.matrix() = M.matrix() * virt.matrix() * flip.matrix();
                 s.tags = {tag(7, 0.15, actual, "tagStandard41h12")};
                 return s;
               },
               true, "tagStandard41h12"});
  c.push_back({"IPPE flip", "one small tag (15 px) nearly facing the camera: the two IPPE solutions nearly tie", [] {
                 Scene s;
                 s.tags = {tag(8, 0.06, pose(Vec3(0, 0, 2.0), 4 * kDeg, 3 * kDeg, 0))};
                 s.noise = 0.01;
                 return s;
               }});
  c.push_back({"three views", "a board of four tags from three cameras 0.3 m apart", [] {
                 Scene s;
                 s.tags = board(pose(Vec3(0, 0, 1.2), 0, 0, 0));
                 s.T_world_cam = {pose(Vec3(-0.3, 0, 0), 15 * kDeg, 0, 0), pose(Vec3(0, 0, 0), 0, 0, 0),
                                  pose(Vec3(0.3, 0, 0), -15 * kDeg, 0, 0)};
                 return s;
               }});
  c.push_back({"origin 1 km away", "the board and camera 1 km from the world origin", [] {
                 Scene s;
                 const Vec3 far(1000, 20, 1000);
                 s.tags = board(pose(far + Vec3(0, 0, 1.2), 0, 0, 0));
                 s.T_world_cam = {pose(far, 0.05, -0.03, 0)};
                 return s;
               }});
  c.push_back({"strong distortion (k1 = -0.35)", "the board seen off-centre through a strongly barrelled lens", [] {
                 Scene s;
                 s.camera.dist = {-0.35, 0.12, 0, 0, 0};
                 s.tags = board(pose(Vec3(0.25, 0.15, 1.1), -10 * kDeg, 5 * kDeg, 0));
                 return s;
               }});
  c.push_back({"heavy noise", "the frontal tag under noise of sigma 0.05 (linear)", [] {
                 Scene s;
                 s.tags = {tag(3, 0.1, pose(Vec3(0, 0, 1), 0.2, 0, 0))};
                 s.noise = 0.05;
                 return s;
               }});
  c.push_back({"cut tag", "a tag half outside the image (must be refused or exact, never wrong)", [] {
                 Scene s;
                 s.tags = {tag(9, 0.1, pose(Vec3(0.64, 0, 1), 0, 0, 0))};
                 return s;
               },
               false, "tag36h11", false});
  c.push_back({"occluded tag", "a tag with one corner hidden behind an occluder", [] {
                 Scene s;
                 s.tags = {tag(10, 0.1, pose(Vec3(0, 0, 1), 0, 0, 0))};
                 s.occluders = {{282, 252, 307, 277}};  // over corner 0 at about (294.5, 264.5)
                 return s;
               },
               false, "tag36h11", false});
  return c;
}

}  // namespace

std::vector<std::string> stability_case_names() {
  std::vector<std::string> names;
  for (const Case& c : cases()) names.push_back(c.name);
  return names;
}

StabilityCaseImage stability_case_image(const std::string& name, int view, std::uint64_t seed) {
  for (const Case& c : cases()) {
    if (c.name != name) continue;
    const Scene s = c.build();
    if (view < 0 || view >= static_cast<int>(s.T_world_cam.size()))
      throw std::invalid_argument("stability case " + name + ": no view " + std::to_string(view));
    StabilityCaseImage out;
    out.image = synthesize(s, s.T_world_cam[view], seed + view);
    out.camera = s.camera;
    out.views = static_cast<int>(s.T_world_cam.size());
    for (const scenes::TagMarker& t : s.tags) {
      StabilityTruth tr;
      tr.id = t.id;
      tr.family = t.family;
      tr.mirrored = s.mirror.has_value();
      tr.projected = true;
      const Affine3 L = layer(s, s.T_world_cam[view], t);
      for (int k = 0; k < 4; ++k) {
        const std::optional<Vec2> q = s.camera.project(L * (t.T_world_tag.inverse() * t.corner_world(k)));
        tr.projected = tr.projected && q.has_value();
        tr.corners_px[k] = q ? *q : Vec2(std::nan(""), std::nan(""));
      }
      out.truth.push_back(tr);
    }
    return out;
  }
  throw std::invalid_argument("no stability case named '" + name + "'");
}

Sweep run_stability_sweep(const SweepContext& ctx) {
  const std::vector<Case> all = cases();
  ctx.progress.add_work(static_cast<int>(all.size()), "stability");
  Sweep s;
  s.id = "stability";
  s.title = "Numerical stability: the hard cases";
  s.intro = "The hard cases of the calibration tests, each as a small synthetic image (640\u00d7480, f = 500 px; the "
            "printed pattern sampled 4\u00d74 per pixel, 8-bit sRGB with noise) run through detection (refined "
            "corners) and PnP. Errors are the worst over the case's tags and views, against the exact truth; time is "
            "the wall time of the case's detection and PnP (synthesis excluded).";
  s.table.columns = {{"case", "case", ""},         {"what", "what it tests", ""},
                     {"status", "status", ""},     {"detected", "detected / expected", ""},
                     {"corner_max_px", "corner error max", "px"}, {"rotation_max_deg", "rotation error max", "deg"},
                     {"translation_max_mm", "translation error max", "mm"}, {"seconds", "time", "s"},
                     {"note", "note", ""}};
  int failed = 0;
  for (const Case& c : all) {
    calib::DetectorOptions o;
    o.family = c.family;
    o.mirrored = c.mirrored;
    o.threads = 1;
    o.max_hamming = c.mirrored ? 1 : 2;
    const Scene scene = c.build();
    const std::filesystem::path thumbnail = ctx.work / ("case" + std::to_string(&c - all.data()) + ".png");
    Outcome r;
    try {
      r = run_case(scene, o, c.expect_detection, ctx.options.seed, thumbnail);
    } catch (const std::exception& e) {
      r.status = "FAILED";
      r.note = std::string("threw: ") + e.what();
    }
    const double secs = r.seconds;
    failed += r.status == "FAILED";
    s.table.rows.push_back({c.name, c.what, r.status,
                            std::to_string(r.detected) + "/" + std::to_string(r.expected), num(r.corner_px),
                            num(r.rot_deg), num(r.pos_mm), num(secs), r.note});
    if (std::filesystem::exists(thumbnail)) s.pictures.push_back({thumbnail, c.name + ": " + r.status});
    ctx.progress.step(c.name);
  }
  for (const char* name : {"facets 0.5 deg apart", "facet with no tag", "strong distortion with masking"})
    s.table.rows.push_back({name, "needs the facet solver or the valid-radius mask on a whole dataset", "not run",
                            Json(), Json(), Json(), Json(), Json(),
                            "not built into this sweep: covered by the calibration tests (tests/calib)"});
  s.recommendations.push_back(failed == 0 ? "Every case that ran finished without a wrong answer."
                                          : std::to_string(failed) + " case(s) FAILED: see the status column.");
  return s;
}

}  // namespace lfsim::report
