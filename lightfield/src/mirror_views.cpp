// Mirror-array datasets as virtual views (docs/lightfield.md "Mirror arrays").
//
// A world point X seen through the facet plane n.x = d lies at
// project(K, T_cam_world M X) in the photo (docs/conventions.md), M the
// reflection. M T_world_cam is improper; with F = diag(-1, 1, 1, 1),
// T_world_virt = M T_world_cam F is a proper pose, and since M and F are
// involutions T_virt_world X = F T_cam_world M X: the camera-frame point with
// x negated. Negating the normalised x maps the distorted x to its negative
// when p2 changes sign (x_d = x R + 2 p1 x y + p2 (r^2 + 2 x^2), y_d = y R +
// p1 (r^2 + 2 y^2) + 2 p2 x y), and the pixel u = fx x_d + cx of the photo
// lands at W - 1 - u in the left-right flipped photo when cx' = W - 1 - cx.
// So the flipped photo is an ordinary image of the virtual camera with
// (fx, fy, W - 1 - cx, cy, k1, k2, p1, -p2, k3).
#include <limits>
#include <map>

#include <Eigen/SVD>

#include "capture_internal.h"
#include "lfsim/core/error.h"

namespace lfsim::lightfield::detail {

namespace fs = std::filesystem;

Mat4 reflection(const formats::Plane& p) {
  Mat4 M = Mat4::Identity();
  M.topLeftCorner<3, 3>() -= 2 * p.n * p.n.transpose();
  M.topRightCorner<3, 1>() = 2 * p.d * p.n;
  return M;
}

CameraModel flipped_camera(const CameraModel& c) {
  CameraModel f = c;
  f.cx = c.width - 1 - c.cx;
  f.dist[3] = -c.dist[3];
  return f;
}

Rigid3 virtual_pose(const formats::Plane& plane, const Rigid3& T_world_cam) {
  const Mat4 F = Vec4(-1, 1, 1, 1).asDiagonal();
  const Mat4 T = reflection(plane) * T_world_cam.matrix() * F;
  Rigid3 out;
  // Orthonormal to rounding whenever n is unit (the readers normalise it).
  const bool rigid = to_rigid(T, &out, 1e-6);
  LFSIM_CHECK(rigid);
  // Re-orthonormalise the rounding away.
  const Eigen::JacobiSVD<Mat3> svd(out.linear(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  out.linear() = svd.matrixU() * svd.matrixV().transpose();
  return out;
}

namespace {

struct Facet {
  int id = -1;
  formats::Plane plane;
  std::optional<std::array<Vec3, 4>> corners;  // on the plane
  std::string corners_from;
};

Vec3 onto_plane(const formats::Plane& p, const Vec3& x) { return x - (p.n.dot(x) - p.d) * p.n; }

// The facets of the pose source, with their corners (truth's, or the
// nominal layout's on the calibrated plane).
std::vector<Facet> facets_of(const formats::Dataset& ds, const formats::Truth* truth,
                             const formats::Calibration* calibration, PoseSource source, Capture& cap) {
  std::map<int, std::array<Vec3, 4>> layout, truth_corners;
  for (const formats::FacetNominal& f : ds.facet_layout) layout[f.id] = f.corners_world;
  if (truth)
    for (const formats::TruthFacet& f : truth->facets) truth_corners[f.id] = f.corners_world;
  std::vector<Facet> out;
  if (source == PoseSource::kTruth) {
    LFSIM_CHECK(truth != nullptr);
    for (const formats::TruthFacet& f : truth->facets) out.push_back({f.id, f.plane, f.corners_world, "truth.json"});
    if (out.empty()) throw InputError((ds.root / "truth.json").string() + ": facets: none, but dataset.json has a mirror array");
    return out;
  }
  LFSIM_CHECK(calibration != nullptr);
  for (const formats::FacetEstimate& f : calibration->facets) {
    if (f.status != formats::Status::kOk || !f.plane) {
      cap.notes.push_back("facet " + std::to_string(f.id) + " left out: its calibration status is " +
                          formats::status_name(f.status) + (f.note.empty() ? "" : " (" + f.note + ")"));
      continue;
    }
    Facet x{f.id, *f.plane, std::nullopt, ""};
    const std::array<Vec3, 4>* c = nullptr;
    if (const auto it = layout.find(f.id); it != layout.end()) {
      c = &it->second;
      x.corners_from = "the nominal layout of dataset.json";
    } else if (const auto jt = truth_corners.find(f.id); jt != truth_corners.end()) {
      c = &jt->second;
      x.corners_from = "truth.json";
      cap.notes.push_back("facet " + std::to_string(f.id) +
                          ": dataset.json has no nominal corners, its mask uses truth.json's corners on the calibrated plane");
    }
    if (c) {
      std::array<Vec3, 4> on;
      for (int k = 0; k < 4; ++k) on[k] = onto_plane(x.plane, (*c)[k]);
      x.corners = on;
    }
    out.push_back(x);
  }
  if (calibration->facets.empty())
    throw InputError(ds.root.string() + ": calibration.json has no facets, but dataset.json has a mirror array "
                     "(calibrate it with lfsim calibrate, which estimates the facet planes)");
  return out;
}

}  // namespace

void add_mirror_views(const formats::Dataset& ds, const formats::Truth* truth, const formats::Calibration* calibration,
                      PoseSource source, Capture& cap) {
  // The photos' camera and poses.
  CameraModel camera;
  std::map<std::string, Rigid3> poses;
  if (source == PoseSource::kTruth) {
    LFSIM_CHECK(truth != nullptr);
    camera = truth->camera;
    for (const formats::TruthView& v : truth->views) poses[v.name] = v.T_world_cam;
  } else {
    LFSIM_CHECK(calibration != nullptr);
    camera = calibration->camera.model;
    for (const formats::ViewEstimate& v : calibration->views)
      if (v.status == formats::Status::kOk && v.T_world_cam) poses[v.name] = *v.T_world_cam;
  }
  const std::vector<Facet> facets = facets_of(ds, truth, calibration, source, cap);
  for (const Facet& f : facets)
    if (!f.corners)
      throw InputError(ds.root.string() + ": facet " + std::to_string(f.id) +
                       " has no corners (neither dataset.json mirrors.layout nor truth.json facets give them), so "
                       "its region of the photo is unknown; simulate with dataset: {facet_layout: true} or add the "
                       "nominal layout to dataset.json");
  const CameraModel virt_camera = flipped_camera(camera);
  for (const formats::ViewInfo& photo : ds.views) {
    const auto it = poses.find(photo.name);
    if (it == poses.end()) {
      if (source == PoseSource::kTruth) cap.notes.push_back("view " + photo.name + " left out: truth.json has no pose for it");
      continue;
    }
    for (const Facet& f : facets) {
      PosedView v;
      v.name = photo.name + "_facet" + std::to_string(f.id);
      v.photo = photo.name;
      v.camera = virt_camera;
      v.T_world_cam = virtual_pose(f.plane, it->second);
      v.image = photo.image;
      v.flip = true;
      v.facet = f.id;
      const Rigid3 T_virt_world = v.T_world_cam.inverse();
      bool projects = true;
      Vec2 lo = Vec2::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
      for (const Vec3& c : *f.corners) {
        const std::optional<Vec2> q = virt_camera.project(T_virt_world * c);
        if (!q) {
          projects = false;
          break;
        }
        v.mask.push_back(*q);
        lo = lo.cwiseMin(*q);
        hi = hi.cwiseMax(*q);
      }
      // The outline's bounding box must meet the photo ([-0.5, W - 0.5] x [-0.5, H - 0.5]).
      const bool inside = projects && hi.x() >= -0.5 && hi.y() >= -0.5 && lo.x() <= camera.width - 0.5 &&
                          lo.y() <= camera.height - 0.5;
      if (!projects || !inside) {
        cap.notes.push_back("view " + v.name + " left out: " +
                            (projects ? std::string("the facet lies outside the photo")
                                      : std::string("a facet corner does not project into the photo")));
        continue;
      }
      cap.views.push_back(std::move(v));
    }
  }
}

}  // namespace lfsim::lightfield::detail
