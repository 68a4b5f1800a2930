// The numerical stability sweep (report.h): the hard cases of the
// calibration tests, each built as a small synthetic image (the printed
// pattern of scenes::TagMarker, sampled 4 x 4 per pixel through core's camera
// model, optionally through a mirror plane, under occluders and noise) and
// run through detection and PnP; a row per case with what happened, the
// errors against the exact truth and the time.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <functional>
#include <iterator>
#include <optional>
#include <random>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lfsim/calib/detect.h"
#include "lfsim/calib/facets.h"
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

// A mirror facet: the square |u.(x - centre)|, |v.(x - centre)| <= half on
// the plane n.x = d, n towards the camera; it reflects once.
struct Facet {
  calib::Plane plane;
  Vec3 centre, u, v;
  double half = 0.09;
};

struct Scene {
  CameraModel camera = CameraModel::pinhole(640, 480, 500, 500);
  std::vector<Rigid3> T_world_cam{Rigid3::Identity()};
  std::vector<scenes::TagMarker> tags;
  std::optional<calib::Plane> mirror;  // tags drawn through it only
  // A mirror array (world frame, numbered row-major, top-left first as the
  // camera sees them): tags are seen directly and through the facets.
  std::vector<Facet> facets;
  // The facets' nominal planes (a rig's layout), used when the grouping by
  // virtual camera alone cannot number the facets.
  std::vector<calib::Plane> nominal_layout;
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

constexpr double kBackground = 0.7;

// The ray o + t d (world frame) through a mirror-array scene: the nearest
// printed tag face or facet; a facet reflects the ray once. Reflectance, or
// the background's.
double trace(const Scene& s, const std::vector<Rigid3>& tag_from_world, Vec3 o, Vec3 d) {
  for (int bounce = 0; bounce < 2; ++bounce) {
    double best = INFINITY, v = kBackground;
    for (std::size_t i = 0; i < s.tags.size(); ++i) {
      const Vec3 q = tag_from_world[i] * o;
      if (!(q.z() < 0)) continue;  // the printed face looks along the tag's -z
      const Vec3 dq = tag_from_world[i].linear() * d;
      if (!(std::abs(dq.z()) > 1e-15)) continue;
      const double t = -q.z() / dq.z();
      if (!(t > 1e-9) || t >= best) continue;
      const Vec3 p = q + t * dq;
      if (std::max(std::abs(p.x()), std::abs(p.y())) > s.tags[i].half_extent()) continue;
      best = t;
      v = s.tags[i].reflectance(p.x(), p.y());
    }
    const Facet* hit = nullptr;
    for (std::size_t fi = 0; bounce == 0 && fi < s.facets.size(); ++fi) {
      const Facet& f = s.facets[fi];
      const double nd = f.plane.n.dot(d);
      if (!(nd < 0)) continue;  // only the side facing the camera reflects
      const double t = (f.plane.d - f.plane.n.dot(o)) / nd;
      if (!(t > 1e-9) || t >= best) continue;
      const Vec3 p = o + t * d - f.centre;
      if (std::abs(f.u.dot(p)) > f.half || std::abs(f.v.dot(p)) > f.half) continue;
      best = t;
      hit = &f;
    }
    if (!hit) return v;
    o += best * d;
    d -= 2 * hit->plane.n.dot(d) * hit->plane.n;
  }
  return kBackground;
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
  std::vector<Rigid3> tag_from_world;
  for (const scenes::TagMarker& t : s.tags) {
    tag_from_cam.push_back(layer(s, T_world_cam, t).inverse());
    tag_from_world.push_back(t.T_world_tag.inverse());
  }
  for (std::size_t p = 0; p < img.size(); ++p) {
    double sum = 0;
    for (int k = 0; k < kSub * kSub; ++k) {
      const std::optional<Vec2>& n = rays[p * kSub * kSub + k];
      // No preimage (beyond the valid radius): black, as the renderer leaves
      // such pixels.
      if (!n) continue;
      if (!s.facets.empty()) {
        sum += trace(s, tag_from_world, T_world_cam.translation(), T_world_cam.linear() * Vec3(n->x(), n->y(), 1.0));
        continue;
      }
      double v = kBackground;
      double best_t = INFINITY;
      for (std::size_t ti = 0; ti < s.tags.size(); ++ti) {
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
  // Mirror arrays: the largest facet normal and offset errors of the planes
  // found (the camera from the direct tags).
  double facet_normal_deg = std::nan(""), facet_offset_mm = std::nan("");
  int detected = 0, expected = 0;
  double seconds = 0;  // detection, PnP and the facet solver, synthesis excluded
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

// What the valid-radius mask does to a distorted case: how many pixel
// centres have no preimage (black) and how many tags reach beyond the valid
// radius in some view (no true corner there, so any detection of them is
// wrong and must be refused).
std::string valid_radius_note(const Scene& s) {
  const CameraModel& cam = s.camera;
  long masked = 0;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) masked += !cam.unproject_normalized(Vec2(x, y)).has_value();
  int beyond = 0;
  for (const scenes::TagMarker& t : s.tags)
    beyond += std::any_of(s.T_world_cam.begin(), s.T_world_cam.end(), [&](const Rigid3& T) {
      for (int k = 0; k < 4; ++k)
        if (!cam.project(layer(s, T, t) * (t.T_world_tag.inverse() * t.corner_world(k)))) return true;
      return false;
    });
  const double r = cam.valid_radius();
  std::string out = std::isfinite(r) ? "valid radius " + fmt(r) + " (normalised): " : "monotonic radial map: ";
  out += masked == 0 ? "every pixel has a preimage"
                     : std::to_string(masked) + " pixels (" + fmt(100.0 * masked / (cam.width * cam.height)) +
                           " %) have none and are black";
  if (beyond > 0)
    out += "; " + std::to_string(beyond) + " tag(s) reach beyond it (to be refused: a detection of one has no true "
           "corners and counts as wrong)";
  return out;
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
  if (s.camera.has_distortion()) out.note += "; " + valid_radius_note(s);
  return out;
}

// What the camera sees of each tag: directly (facet -1) or through facet f,
// with the corners' exact projections. A sighting needs the printed face
// towards the (virtual) camera and all four corners in the image, through the
// facet's square for a facet.
struct SeenTag {
  std::size_t tag = 0;
  int facet = -1;
  std::array<Vec2, 4> corners;
};

std::vector<SeenTag> seen_tags(const Scene& s, const Rigid3& T_world_cam) {
  std::vector<SeenTag> out;
  const CameraModel& cam = s.camera;
  const Vec3 c = T_world_cam.translation();
  const Rigid3 T_cam_world = T_world_cam.inverse();
  for (std::size_t i = 0; i < s.tags.size(); ++i) {
    const scenes::TagMarker& t = s.tags[i];
    for (int f = -1; f < static_cast<int>(s.facets.size()); ++f) {
      const Mat4 M = f >= 0 ? calib::reflection(s.facets[f].plane) : Mat4(Mat4::Identity());
      const Vec3 eye = (M * c.homogeneous()).head<3>();
      if ((eye - t.T_world_tag.translation()).dot(-t.T_world_tag.linear().col(2)) <= 0) continue;
      SeenTag st{i, f, {}};
      bool ok = true;
      for (int k = 0; k < 4 && ok; ++k) {
        const Vec3 X = (M * t.corner_world(k).homogeneous()).head<3>();
        if (f >= 0) {
          const Facet& fa = s.facets[f];
          const double along = (fa.plane.d - fa.plane.n.dot(c)) / fa.plane.n.dot(X - c);
          const Vec3 hit = c + along * (X - c) - fa.centre;
          ok = along > 0 && along < 1 && std::abs(fa.u.dot(hit)) <= fa.half && std::abs(fa.v.dot(hit)) <= fa.half;
        }
        const std::optional<Vec2> q = cam.project(T_cam_world * X);
        ok = ok && q && q->x() >= -0.5 && q->x() <= cam.width - 0.5 && q->y() >= -0.5 && q->y() <= cam.height - 0.5;
        if (ok) st.corners[k] = *q;
      }
      if (ok) out.push_back(st);
    }
  }
  return out;
}

// The project's facet solver on one image's detections, as calibrate runs it:
// facets numbered by grouping the mirrored tags by virtual camera (with the
// nominal layout and the camera from the direct tags when that alone cannot
// number them), each facet's virtual camera, its plane from the camera and
// the virtual camera, and the camera from the virtual cameras alone
// (mirror-only).
struct FacetSolve {
  std::string group_note, layout_note;  // assign_facets' notes without and with the layout
  bool numbered = false;
  std::vector<calib::TagDetection> assigned;  // the detections, facets set
  std::vector<calib::VirtualCamera> virtuals;
  std::vector<std::optional<calib::Plane>> planes;
  calib::MirrorOnlyEstimate mirror_only;
  int mirror_only_facets = 0;
};

FacetSolve solve_facets(const Scene& s, const std::vector<calib::TagDetection>& dets,
                        const std::vector<calib::MarkerInfo>& markers, const calib::ViewPose& pose) {
  FacetSolve r;
  const int count = static_cast<int>(s.facets.size());
  r.assigned = dets;
  r.group_note = calib::assign_facets(s.camera, markers, count, {}, std::nullopt, r.assigned);
  r.numbered = r.group_note.empty();
  if (!r.numbered && !s.nominal_layout.empty() && pose.status == calib::Status::kOk) {
    r.assigned = dets;
    r.layout_note = calib::assign_facets(s.camera, markers, count, s.nominal_layout, pose.T_world_cam, r.assigned);
    r.numbered = r.layout_note.empty();
  }
  if (!r.numbered) return r;
  std::vector<Rigid3> found;
  for (int f = 0; f < count; ++f) {
    r.virtuals.push_back(calib::estimate_virtual_camera(s.camera, markers, r.assigned, f));
    const calib::VirtualCamera& v = r.virtuals.back();
    r.planes.emplace_back();
    if (v.status != calib::Status::kOk) continue;
    found.push_back(v.T_world_virtual);
    if (pose.status == calib::Status::kOk) r.planes.back() = calib::plane_from_cameras(pose.T_world_cam, v.T_world_virtual);
  }
  r.mirror_only = calib::camera_from_virtual_cameras(found);
  r.mirror_only_facets = static_cast<int>(found.size());
  return r;
}

double normal_angle_deg(const Vec3& a, const Vec3& b) { return std::acos(std::clamp(a.dot(b), -1.0, 1.0)) / kDeg; }

// The facet verdicts of a solved mirror array against its truth: status,
// note, errors (Outcome's facet and pose fields). `seen`: the truth's
// sightings; `misassigned`: mirrored detections given another facet.
void judge_facets(const Scene& s, const FacetSolve& fs, const std::vector<SeenTag>& seen, int misassigned,
                  Outcome& out) {
  std::vector<std::string> notes;
  if (!fs.numbered) {
    out.status = "undetermined";
    notes.push_back("facets not numbered: " + fs.group_note + (fs.layout_note.empty() ? "" : "; " + fs.layout_note));
  } else {
    if (!fs.layout_note.empty() || !fs.group_note.empty())
      notes.push_back("without the layout: " + fs.group_note + "; numbered with the nominal layout and the camera");
    if (misassigned > 0) {
      out.status = "FAILED";
      notes.push_back(std::to_string(misassigned) + " detection(s) assigned to the wrong facet");
    }
    double worst_n = 0, worst_d = 0;
    bool any = false;
    for (std::size_t f = 0; f < s.facets.size(); ++f) {
      const bool tagged = std::any_of(seen.begin(), seen.end(), [&](const SeenTag& t) { return t.facet == int(f); });
      const calib::VirtualCamera& v = fs.virtuals[f];
      if (!tagged) {
        if (v.status == calib::Status::kOk) {
          out.status = "FAILED";
          notes.push_back("facet " + std::to_string(f) + " shows no tag but was given a plane");
        } else {
          if (out.status.empty()) out.status = "undetermined";
          notes.push_back("facet " + std::to_string(f) + " (no tag): " + calib::status_name(v.status) + ", no plane (" +
                          v.note + ")");
        }
        continue;
      }
      if (v.status != calib::Status::kOk)
        notes.push_back("facet " + std::to_string(f) + ": " + calib::status_name(v.status) + " (" + v.note + ")");
      if (!fs.planes[f]) continue;
      any = true;
      worst_n = std::max(worst_n, normal_angle_deg(fs.planes[f]->n, s.facets[f].plane.n));
      worst_d = std::max(worst_d, std::abs(fs.planes[f]->d - s.facets[f].plane.d) * 1e3);
      for (std::size_t g = 0; g < f; ++g) {
        const double truth = normal_angle_deg(s.facets[f].plane.n, s.facets[g].plane.n);
        if (truth < 1.0 && fs.planes[g])
          notes.push_back("facets " + std::to_string(g) + " and " + std::to_string(f) + " found " +
                          fmt(normal_angle_deg(fs.planes[f]->n, fs.planes[g]->n)) + " deg apart (truth " +
                          fmt(truth) + ")");
      }
    }
    if (any) {
      out.facet_normal_deg = worst_n;
      out.facet_offset_mm = worst_d;
    }
    const calib::MirrorOnlyEstimate& m = fs.mirror_only;
    std::string mo = "mirror-only camera from " + std::to_string(fs.mirror_only_facets) + " facets: " +
                     calib::status_name(m.status);
    if (m.status == calib::Status::kOk) {
      const double r = rotation_angle_between(m.T_world_cam.linear(), s.T_world_cam[0].linear()) / kDeg;
      const double p = (m.T_world_cam.translation() - s.T_world_cam[0].translation()).norm() * 1e3;
      mo += ", off by " + fmt(r) + " deg, " + fmt(p) + " mm";
      if (r > 1.0 || p > 20.0) {
        out.status = "FAILED";
        mo += " (stated ok but wrong)";
      }
    } else if (!m.note.empty()) {
      mo += " (" + m.note + ")";
    }
    notes.push_back(mo);
  }
  if (out.status.empty()) out.status = "ok";
  for (const std::string& n : notes) out.note += "; " + n;
}

// A mirror-array case: one view, detection (direct and mirrored), the camera
// from the direct tags by PnP, and the facet solver; corner errors against
// the sightings, pose and plane errors against the scene.
Outcome run_facet_case(const Scene& s, std::uint64_t seed, const std::filesystem::path& thumbnail) {
  Outcome out;
  const calib::GreyImage img = synthesize(s, s.T_world_cam[0], seed);
  if (!thumbnail.empty()) write_thumbnail(img, thumbnail);
  std::vector<calib::MarkerInfo> markers;
  for (const scenes::TagMarker& t : s.tags) markers.push_back({t.id, t.family, t.size, t.T_world_tag});
  calib::DetectorOptions o;
  o.mirrored = true;
  o.max_hamming = 1;
  o.threads = 1;
  calib::TagDetector detector(o);
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<calib::TagDetection> dets = detector.detect(img);
  std::vector<calib::TagDetection> direct;
  std::copy_if(dets.begin(), dets.end(), std::back_inserter(direct), [](const auto& d) { return !d.mirrored; });
  const calib::ViewPose pose = calib::estimate_view_pose(s.camera, direct, markers);
  const FacetSolve fs = solve_facets(s, dets, markers, pose);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const std::vector<SeenTag> seen = seen_tags(s, s.T_world_cam[0]);
  out.expected = static_cast<int>(seen.size());
  int wrong = 0, misassigned = 0;
  double worst = 0;
  for (std::size_t i = 0; i < dets.size(); ++i) {
    double best = INFINITY;
    int facet = -2;
    for (const SeenTag& st : seen) {
      const scenes::TagMarker& t = s.tags[st.tag];
      if (t.id != dets[i].id || t.family != dets[i].family || (st.facet >= 0) != dets[i].mirrored) continue;
      double e = 0;
      for (int k = 0; k < 4; ++k) e = std::max(e, (dets[i].corners[k] - st.corners[k]).norm());
      if (e < best) best = e, facet = st.facet;
    }
    if (facet == -2) {
      ++wrong;
      continue;
    }
    ++out.detected;
    worst = std::max(worst, best);
    misassigned += fs.numbered && dets[i].mirrored && fs.assigned[i].facet != facet;
  }
  if (out.detected > 0) out.corner_px = worst;
  if (pose.status == calib::Status::kOk) {
    out.rot_deg = rotation_angle_between(pose.T_world_cam.linear(), s.T_world_cam[0].linear()) / kDeg;
    out.pos_mm = (pose.T_world_cam.translation() - s.T_world_cam[0].translation()).norm() * 1e3;
  }
  out.note = std::to_string(out.detected) + "/" + std::to_string(out.expected) + " sightings detected (" +
             std::to_string(direct.size()) + " direct); camera from the direct tags: " +
             calib::status_name(pose.status);
  if (wrong > 0) {
    out.status = "FAILED";
    out.note += "; " + std::to_string(wrong) + " false or wrongly mirrored detection(s)";
  } else if (!(worst < 1.0)) {
    out.status = "FAILED";
    out.note += "; a corner is off by more than 1 px";
  }
  judge_facets(s, fs, seen, misassigned, out);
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

// A facet at `centre` whose normal bisects the directions to the camera (at
// the origin) and to `target`: the camera sees `target` in its middle.
Facet facet_towards(const Vec3& centre, const Vec3& target) {
  Facet f;
  f.centre = centre;
  f.plane.n = ((-centre).normalized() + (target - centre).normalized()).normalized();
  f.plane.d = f.plane.n.dot(centre);
  f.u = Vec3::UnitY().cross(f.plane.n).normalized();
  f.v = f.plane.n.cross(f.u);
  return f;
}

// `f`'s normal turned by `angle` about `axis` (perpendicular to it, so that
// the normals are `angle` apart), the facet moved to `centre`.
Facet turned_facet(const Facet& f, const Vec3& centre, const Vec3& axis, double angle) {
  Facet g = f;
  g.centre = centre;
  g.plane.n = (Eigen::AngleAxisd(angle, axis.normalized()) * f.plane.n).normalized();
  g.plane.d = g.plane.n.dot(centre);
  g.u = Vec3::UnitY().cross(g.plane.n).normalized();
  g.v = g.plane.n.cross(g.u);
  return g;
}

// A mirror array 0.6 m in front of the camera (at the origin, looking +z),
// four direct 0.06 m tags left and right of it for the camera's pose, and a
// wall 0.5 m behind the camera (printed faces towards it) with 2 x 2 tags of
// 0.1 m (about 28 px through a facet) where the centre ray of each facet in
// `tagged` lands.
Scene mirror_array(const std::vector<Facet>& facets, const std::vector<int>& tagged) {
  Scene s;
  s.facets = facets;
  int id = 0;
  for (double x : {-0.3, 0.3})
    for (double y : {-0.1, 0.1}) s.tags.push_back(tag(id++, 0.06, pose(Vec3(x, y, 0.6), 0, 0, 0)));
  id = 10;
  for (int f : tagged) {
    const Facet& fa = facets[f];
    const Vec3 d = fa.centre.normalized();
    const Vec3 r = d - 2 * fa.plane.n.dot(d) * fa.plane.n;
    const Vec3 landing = fa.centre + (-0.5 - fa.centre.z()) / r.z() * r;
    for (double y : {-0.1, 0.1})
      for (double x : {-0.1, 0.1}) {
        Rigid3 T = Rigid3::Identity();
        T.linear() = Vec3(1, -1, -1).asDiagonal();
        T.translation() = Vec3(landing.x() + x, landing.y() + y, -0.5);
        s.tags.push_back(tag(id++, 0.1, T));
      }
  }
  return s;
}

// The array's facets as a rig's nominal layout would give them: each normal
// 0.3 deg off, each offset 5 mm off (fixed, not random: the case is the same
// on every run).
std::vector<calib::Plane> nominal_layout(const std::vector<Facet>& facets) {
  std::vector<calib::Plane> out;
  for (std::size_t f = 0; f < facets.size(); ++f) {
    calib::Plane p = facets[f].plane;
    const Vec3 axis = f % 2 ? Vec3(1, 1, 0) : Vec3(-1, 0.5, 0.2);
    p.n = (Eigen::AngleAxisd(0.3 * kDeg, axis.normalized()) * p.n).normalized();
    p.d += 0.005;
    out.push_back(p);
  }
  return out;
}

// The two mirror-array cases (run_facet_case).
void add_mirror_array_cases(std::vector<Case>& c) {
  c.push_back({"facets 0.5 deg apart", "three facets, the top two 0.5 deg apart; the camera from four direct tags, each "
                                       "facet's plane from its virtual camera; the camera from the mirrors alone must "
                                       "be refused (effectively two mirrors)",
               [] {
                 const Facet a = facet_towards(Vec3(-0.11, -0.1, 0.6), Vec3(-0.45, -0.35, -0.5));
                 const Facet b = turned_facet(a, Vec3(0.11, -0.1, 0.6), a.v, 0.5 * kDeg);
                 const Facet low = facet_towards(Vec3(0, 0.1, 0.6), Vec3(0.3, 0.55, -0.5));
                 return mirror_array({a, b, low}, {0, 1, 2});
               },
               true});
  c.push_back({"facet with no tag", "a 2 x 2 array whose bottom-right facet shows no tag: the grouping alone cannot "
                                    "number the facets, the nominal layout (0.3 deg, 5 mm off) and the camera can; the "
                                    "empty facet must stay without a plane",
               [] {
                 std::vector<Facet> f;
                 for (double y : {-0.1, 0.1})
                   for (double x : {-0.11, 0.11})
                     f.push_back(facet_towards(Vec3(x, y, 0.6), Vec3(x > 0 ? 0.5 : -0.5, y > 0 ? 0.5 : -0.5, -0.5)));
                 Scene s = mirror_array(f, {0, 1, 2});
                 s.nominal_layout = nominal_layout(f);
                 return s;
               },
               true});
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
  c.push_back({"strong distortion without masking", "the board seen off-centre through a strongly barrelled lens "
                                                    "(k1 = -0.35, k2 = 0.12: the radial map is monotonic, every pixel "
                                                    "has a preimage)",
               [] {
                 Scene s;
                 s.camera.dist = {-0.35, 0.12, 0, 0, 0};
                 s.tags = board(pose(Vec3(0.25, 0.15, 1.1), -10 * kDeg, 5 * kDeg, 0));
                 return s;
               }});
  c.push_back({"strong distortion with masking", "k1 = -0.3 alone: beyond the valid radius (351 px from the centre) "
                                                 "the image corners have no preimage and are black; four tags towards "
                                                 "the top-right corner, the outermost across the valid radius (it must "
                                                 "be refused), the next squeezed radially to less than half",
               [] {
                 Scene s;
                 s.camera.dist = {-0.3, 0, 0, 0, 0};
                 // Normalised positions along the corner's diagonal (0.8, -0.6) at r = 0.5, 0.8, 1.02 and one
                 // nearer the top edge; 0.12 wide in normalised units at 0.8 m.
                 const double z = 0.8;
                 int id = 0;
                 for (const Vec2& q : {Vec2(0.4, -0.3), Vec2(0.64, -0.48), Vec2(0.816, -0.612), Vec2(0.05, -0.45)})
                   s.tags.push_back(tag(id++, 0.12 * z, pose(Vec3(q.x() * z, q.y() * z, z), 0, 0, 0)));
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
  add_mirror_array_cases(c);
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
    out.T_world_cam = s.T_world_cam[view];
    for (const Facet& f : s.facets) out.facets.push_back(f.plane);
    for (const scenes::TagMarker& t : s.tags) out.markers.push_back({t.id, t.family, t.size, t.T_world_tag});
    if (!s.facets.empty()) {
      for (const SeenTag& st : seen_tags(s, s.T_world_cam[view])) {
        const scenes::TagMarker& t = s.tags[st.tag];
        out.truth.push_back({t.id, t.family, st.facet >= 0, st.corners, true, st.facet});
      }
      return out;
    }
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

namespace {

const std::vector<Column>& stability_columns() {
  static const std::vector<Column> columns = {
      {"case", "case", ""},
      {"what", "what it tests", ""},
      {"status", "status", ""},
      {"detected", "detected / expected", ""},
      {"corner_max_px", "corner error max", "px"},
      {"rotation_max_deg", "rotation error max", "deg"},
      {"translation_max_mm", "translation error max", "mm"},
      {"facet_normal_max_deg", "facet normal error max", "deg"},
      {"facet_offset_max_mm", "facet offset error max", "mm"},
      {"seconds", "time", "s"},
      {"note", "note", ""}};
  return columns;
}

// One case run: its table row (stability_columns' order).
std::vector<Json> case_row(const Case& c, std::uint64_t seed, const std::filesystem::path& thumbnail) {
  calib::DetectorOptions o;
  o.family = c.family;
  o.mirrored = c.mirrored;
  o.threads = 1;
  o.max_hamming = c.mirrored ? 1 : 2;
  Outcome r;
  try {
    const Scene scene = c.build();
    r = scene.facets.empty() ? run_case(scene, o, c.expect_detection, seed, thumbnail)
                             : run_facet_case(scene, seed, thumbnail);
  } catch (const std::exception& e) {
    r.status = "FAILED";
    r.note = std::string("threw: ") + e.what();
  }
  return {c.name, c.what, r.status, std::to_string(r.detected) + "/" + std::to_string(r.expected),
          num(r.corner_px), num(r.rot_deg), num(r.pos_mm), num(r.facet_normal_deg), num(r.facet_offset_mm),
          num(r.seconds), r.note};
}

}  // namespace

Json stability_case_row(const std::string& name, std::uint64_t seed) {
  for (const Case& c : cases()) {
    if (c.name != name) continue;
    const std::vector<Json> row = case_row(c, seed, {});
    Json out = Json::object();
    for (std::size_t k = 0; k < row.size(); ++k) out[stability_columns()[k].key] = row[k];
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
            "corners) and PnP. Pixels beyond the lens model's valid radius have no preimage and are black, as the "
            "renderer leaves them. The mirror-array cases trace each ray through the facets (one reflection) and run "
            "the facet solver calibrate uses: facets numbered by grouping the mirrored tags by virtual camera (with "
            "the nominal layout where that cannot number them), each facet's virtual camera and plane (the camera "
            "from the direct tags), and the camera from the mirrors alone; their rotation and translation errors are "
            "the camera's, from the direct tags. Errors are the worst over the case's tags, views and facets, against "
            "the exact truth; time is the wall time of the case's detection, PnP and facet solver (synthesis "
            "excluded). Status: ok, ambiguous (the IPPE pair left open), undetermined (refused, with the reason in "
            "the note), FAILED (a wrong answer).";
  s.table.columns = stability_columns();
  int failed = 0;
  for (const Case& c : all) {
    const std::filesystem::path thumbnail = ctx.work / ("case" + std::to_string(&c - all.data()) + ".png");
    std::vector<Json> row = case_row(c, ctx.options.seed, thumbnail);
    const std::string status = row[2].get<std::string>();
    failed += status == "FAILED";
    s.table.rows.push_back(std::move(row));
    if (std::filesystem::exists(thumbnail)) s.pictures.push_back({thumbnail, c.name + ": " + status});
    ctx.progress.step(c.name);
  }
  s.recommendations.push_back(failed == 0 ? "Every case finished without a wrong answer."
                                          : std::to_string(failed) + " case(s) FAILED: see the status column.");
  return s;
}

}  // namespace lfsim::report
