// The `lfsim calibrate` pipeline (calibrate.h). Order of work:
//  1. detect every view (direct and, for mirror arrays, mirrored tags);
//  2. intrinsics initialisation when the dataset has none (or is told to);
//  3. marker layout initialisation when the map has no poses;
//  4. per-view multi-tag PnP, IPPE ambiguities resolved across views;
//  5. mirror facets: detections assigned to facets, virtual cameras, planes
//     (or the camera from mirror views alone);
//  6. one bundle adjustment over everything estimated, with covariances;
//  7. calibration.json (atomic), overlay images.
// truth.json is never read here.
#include "lfsim/calib/calibrate.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lfsim/calib/facets.h"
#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"
#include "lfsim/core/json.h"
#include "noise_model.h"
#include "output.h"

namespace lfsim::calib {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Index of (id, family) in the marker list, -1 if absent.
int marker_index(const std::vector<MarkerInfo>& markers, const TagDetection& d) {
  for (std::size_t i = 0; i < markers.size(); ++i)
    if (markers[i].id == d.id && markers[i].family == d.family) return static_cast<int>(i);
  return -1;
}

// Every detection the bundle adjustment can use, in view and detection
// order: its view has a pose, its tag a pose, a mirrored one a facet with a
// plane, and it is not rejected. Views is std::vector<ViewDetections>,
// const or not; f(view, marker, detection) gets the detection as such.
template <class Views, class F>
void for_each_usable(Views& views, const std::vector<MarkerInfo>& markers, const std::vector<int>& view_slot,
                     const std::vector<int>& tag_slot, const std::vector<int>& facet_slot, F&& f) {
  const int facets = static_cast<int>(facet_slot.size());
  for (std::size_t v = 0; v < views.size(); ++v) {
    if (view_slot[v] < 0) continue;
    for (auto& d : views[v].tags) {
      const int m = marker_index(markers, d);
      if (m < 0 || tag_slot[m] < 0) continue;
      if (d.rejected) continue;
      if (d.mirrored && (d.facet < 0 || d.facet >= facets || facet_slot[d.facet] < 0)) continue;
      f(static_cast<int>(v), m, d);
    }
  }
}

}  // namespace

void CalibrateOptions::Check() const {
  if (!detector.family.empty()) {
    detector.Check();
  } else {
    DetectorOptions d = detector;
    d.family = "tag36h11";  // filled in from the dataset before detection
    d.Check();
  }
  if (!(overlay_residual_gain > 0)) throw InputError("--residual-gain: expected a positive number");
}

std::string CalibrationReport::summary() const {
  std::ostringstream os;
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "calibrated %d of %d views (%d detections, %d through mirrors), reprojection RMS %.4f px\n"
                "time: load %.2f s, detection %.2f s, PnP %.3f s, intrinsics %.3f s, bundle adjustment %.3f s, "
                "facets %.3f s, write %.2f s, total %.2f s\nwrote %s",
                views_ok, views, detections, mirrored, rms_px, times.load, times.detection, times.pnp,
                times.intrinsics, times.bundle, times.facets, times.write, times.total(),
                calibration_json.string().c_str());
  os << buf;
  for (const std::string& w : warnings) os << "\nwarning: " << w;
  return os.str();
}

CalibrationReport calibrate(const fs::path& folder, const CalibrateOptions& options_in) {
  CalibrateOptions options = options_in;
  options.Check();
  CalibrationReport report;
  Clock::time_point t0 = Clock::now();

  // 1. Dataset and detections.
  Dataset ds = load_dataset(folder);
  std::vector<MarkerInfo> markers = ds.markers;
  options.detector.mirrored = options.detector.mirrored || ds.facet_count > 0;
  if (options.detector.family.empty()) options.detector.family = ds.default_family;
  options.detector.Check();
  report.times.load = seconds_since(t0);
  report.views = static_cast<int>(ds.views.size());

  t0 = Clock::now();
  // With known intrinsics the edge lines are fitted in undistorted coordinates.
  if (ds.camera && !options.estimate_intrinsics) options.detector.refine_options.camera = &*ds.camera;
  std::vector<ViewDetections> dets = detect_views(ds, options.detector, options.quiet);
  // Keep only markers of the map: a detected id the map does not list is reported, not used.
  for (ViewDetections& v : dets)
    for (const TagDetection& d : v.tags) {
      ++report.detections;
      report.mirrored += d.mirrored;
    }
  report.times.detection = seconds_since(t0);

  CalibrationState st;
  st.dataset = &ds;
  st.detections = &dets;
  st.detector = options.detector;
  st.view_notes.assign(ds.views.size(), "");

  // 2. Intrinsics.
  t0 = Clock::now();
  const bool estimate_intrinsics = options.estimate_intrinsics || !ds.camera;
  CameraModel camera;
  if (ds.camera) {
    camera = *ds.camera;
  } else {
    const cv::Mat first = cv::imread(ds.views.front().image.string(), cv::IMREAD_UNCHANGED);
    IntrinsicsInit init = initialise_intrinsics(first.cols, first.rows, dets, markers);
    st.intrinsics_note = init.note;
    if (init.status == Status::kInsufficient)
      throw InputError(ds.root.string() + ": dataset.json has no camera and the intrinsics cannot be initialised: " +
                       init.note);
    camera = init.camera;
  }
  report.times.intrinsics = seconds_since(t0);

  // 3. Marker layout.
  t0 = Clock::now();
  if (!ds.has_marker_map()) {
    LayoutInit layout = initialise_layout(camera, dets, markers);
    st.layout_note = layout.note;
    st.gauge_tag_id = layout.gauge_tag_id;
    st.layout_estimated = true;
    for (std::size_t i = 0; i < markers.size(); ++i)
      if (!markers[i].T_world_tag && layout.T_world_tag[i]) markers[i].T_world_tag = layout.T_world_tag[i];
  }

  // 4. View poses.
  std::vector<ViewPose> poses(ds.views.size());
  for (std::size_t v = 0; v < ds.views.size(); ++v) poses[v] = estimate_view_pose(camera, dets[v].tags, markers);
  resolve_ambiguities(poses);
  report.times.pnp = seconds_since(t0);

  // 5. Facets: assignment, virtual cameras, planes.
  t0 = Clock::now();
  std::vector<Plane> nominal;
  for (const FacetNominal& f : ds.facet_layout) nominal.push_back(f.plane);
  std::vector<std::optional<Plane>> facet_init(ds.facet_count);
  st.facet_notes.assign(ds.facet_count, "");
  if (ds.facet_count > 0) {
    for (std::size_t v = 0; v < ds.views.size(); ++v) {
      std::optional<Rigid3> pose;
      if (poses[v].status != Status::kInsufficient) pose = poses[v].T_world_cam;
      const std::string note = assign_facets(camera, markers, ds.facet_count, nominal, pose, dets[v].tags);
      if (!note.empty()) st.view_notes[v] += (st.view_notes[v].empty() ? "" : "; ") + note;
      std::vector<VirtualCamera> virt;
      for (int f = 0; f < ds.facet_count; ++f) virt.push_back(estimate_virtual_camera(camera, markers, dets[v].tags, f));
      if (!pose) {
        // No direct view: the camera from the mirror views alone.
        std::vector<Rigid3> T_world_virtual;
        std::vector<int> used;
        for (const VirtualCamera& vc : virt)
          if (vc.status == Status::kOk) T_world_virtual.push_back(vc.T_world_virtual), used.push_back(vc.facet);
        MirrorOnlyEstimate mo = camera_from_virtual_cameras(T_world_virtual);
        st.view_notes[v] += (st.view_notes[v].empty() ? "" : "; ") + std::string("pose from mirror views alone (") +
                            std::to_string(used.size()) + " facets): " + mo.note;
        if (mo.status != Status::kInsufficient) {
          poses[v].status = mo.status;
          poses[v].T_world_cam = mo.T_world_cam;
          pose = mo.T_world_cam;
          for (std::size_t i = 0; i < used.size(); ++i)
            if (!facet_init[used[i]]) facet_init[used[i]] = mo.planes[i];
        }
      }
      if (pose)
        for (const VirtualCamera& vc : virt)
          if (vc.status != Status::kInsufficient && !facet_init[vc.facet])
            facet_init[vc.facet] = plane_from_cameras(*pose, vc.T_world_virtual);
    }
    for (int f = 0; f < ds.facet_count; ++f) {
      if (!facet_init[f] && static_cast<std::size_t>(f) < nominal.size()) {
        facet_init[f] = nominal[f];
        st.facet_notes[f] = "no tag seen through this facet: nominal layout kept, not estimated";
      } else if (!facet_init[f]) {
        st.facet_notes[f] = "no tag seen through this facet";
      }
    }
  }
  report.times.facets = seconds_since(t0);

  // 6. Bundle adjustment over the views with a pose, the tags with a pose and the facets with a plane.
  t0 = Clock::now();
  BundleProblem bp;
  bp.camera = camera;
  std::vector<int> view_slot(ds.views.size(), -1), tag_slot(markers.size(), -1), facet_slot(ds.facet_count, -1);
  for (std::size_t v = 0; v < ds.views.size(); ++v)
    if (poses[v].status != Status::kInsufficient) {
      view_slot[v] = static_cast<int>(bp.T_world_cam.size());
      bp.T_world_cam.push_back(poses[v].T_world_cam);
    }
  for (std::size_t i = 0; i < markers.size(); ++i)
    if (markers[i].T_world_tag) {
      tag_slot[i] = static_cast<int>(bp.T_world_tag.size());
      bp.T_world_tag.push_back(*markers[i].T_world_tag);
      bp.tag_size.push_back(markers[i].size);
    }
  for (int f = 0; f < ds.facet_count; ++f)
    if (facet_init[f]) {
      facet_slot[f] = static_cast<int>(bp.facets.size());
      bp.facets.push_back(*facet_init[f]);
    }
  auto for_each_used = [&](auto&& f) { for_each_usable(dets, markers, view_slot, tag_slot, facet_slot, f); };
  NoiseModel noise(options.correlated_corners);
  auto fill_observations = [&] {
    std::vector<const TagDetection*> used;
    for_each_used([&](int, int, const TagDetection& d) { used.push_back(&d); });
    noise.update_shape_scale(used);
    bp.observations.clear();
    bp.group_sqrt_info.clear();
    for_each_used([&](int v, int m, const TagDetection& d) {
      const double w = noise.weight(d);
      int group = -1;
      if (const std::optional<Mat8> S = noise.shape_whitening(d)) {
        group = static_cast<int>(bp.group_sqrt_info.size());
        bp.group_sqrt_info.push_back(w * *S);
      }
      for (int k = 0; k < 4; ++k)
        bp.observations.push_back(
            {view_slot[v], tag_slot[m], d.mirrored ? facet_slot[d.facet] : -1, k, d.corners[k], w, group});
    });
  };
  // Residuals of a detection's corners under solution r (predicted - observed).
  auto raw_residuals = [&](const BundleResult& r, int v, int m, const TagDetection& d) {
    Vec8 res;
    for (int k = 0; k < 4; ++k) {
      Vec3 X = r.T_world_tag[tag_slot[m]] * tag_corners(markers[m].size)[k];
      if (d.mirrored) {
        const Plane& p = r.facets[facet_slot[d.facet]];
        X -= 2.0 * (p.n.dot(X) - p.d) * p.n;
      }
      res.segment<2>(2 * k) = r.camera.project_unchecked(r.T_world_cam[view_slot[v]].inverse() * X) - d.corners[k];
    }
    return res;
  };
  auto estimate_noise_model = [&](const BundleResult& r) {
    std::vector<DetectionResidual> res;
    for_each_used([&](int v, int m, const TagDetection& d) { res.push_back({&d, v, raw_residuals(r, v, m, d)}); });
    noise.estimate(res);
  };
  fill_observations();
  // Outliers: detections with a corner residual beyond 5 robust sigmas of all
  // residuals (a corner refined onto the wrong edge, a partly occluded tag)
  // are left out and the problem solved again from the first solution. At
  // most a tenth of the detections, and never a view's last one.
  auto reject_outliers = [&](const BundleResult& r) {
    std::vector<DetectionResidual> res;
    std::vector<TagDetection*> det;
    for_each_usable(dets, markers, view_slot, tag_slot, facet_slot, [&](int v, int m, TagDetection& d) {
      res.push_back({&d, v, raw_residuals(r, v, m, d)});
      det.push_back(&d);
    });
    const std::vector<int> out = noise.select_outliers(res);
    for (int i : out) det[i]->rejected = true;
    return static_cast<int>(out.size());
  };
  BundleOptions bo = options.bundle;
  bo.estimate_intrinsics = estimate_intrinsics;
  if (estimate_intrinsics && options.estimate_distortion) bo.estimate_distortion = {true, true, true, true, options.estimate_k3};
  bo.estimate_tags = st.layout_estimated;
  if (bo.estimate_tags) {
    for (std::size_t i = 0; i < markers.size(); ++i)
      if (markers[i].id == st.gauge_tag_id && tag_slot[i] >= 0) bo.gauge_tag = tag_slot[i];
  }
  bo.estimate_facets = !bp.facets.empty();
  BundleResult ba;
  // Solve again from the previous solution with the current observations
  // and noise model.
  auto resolve = [&] {
    fill_observations();
    bp.camera = ba.camera;
    bp.T_world_cam = ba.T_world_cam;
    if (bo.estimate_tags) bp.T_world_tag = ba.T_world_tag;
    if (bo.estimate_facets) bp.facets = ba.facets;
    ba = bundle_adjust(bp, bo);
  };
  if (!bp.T_world_cam.empty() && !bp.observations.empty()) {
    ba = bundle_adjust(bp, bo);
    // Estimated intrinsics: the first refinement fitted straight lines to
    // distorted edges. Refit them in undistorted coordinates through the
    // estimated camera and solve again from the first solution.
    if (estimate_intrinsics && options.detector.refine && ba.status != Status::kInsufficient) {
      RefineOptions ro = options.detector.refine_options;
      ro.camera = &ba.camera;
      for (std::size_t v = 0; v < ds.views.size(); ++v) {
        if (view_slot[v] < 0) continue;
        const GreyImage image = load_grey(ds.views[v].image, ds.images);
        for (TagDetection& d : dets[v].tags)
          if (d.refined)
            if (std::optional<RefinedQuad> q = refine_quad(image, d.corners_library, ro)) {
              d.corners = q->corners;
              d.corner_cov_unit = q->corner_cov_unit;
              d.edge_rms_px = q->edge_rms_px;
            }
      }
      resolve();
    }
    // Noise model from the residuals, outliers out, solve again (twice: the
    // model and the rejection each use the previous solution).
    for (int pass = 0; pass < 2 && ba.status != Status::kInsufficient; ++pass) {
      estimate_noise_model(ba);
      reject_outliers(ba);
      resolve();
    }
  } else {
    ba.status = Status::kInsufficient;
    ba.message = "no view has a pose: nothing to adjust";
  }
  report.times.bundle = seconds_since(t0);

  // 7. Outputs.
  t0 = Clock::now();
  st.camera = ba.status != Status::kInsufficient ? ba.camera : camera;
  st.intrinsics_estimated = estimate_intrinsics;
  // Intrinsics from views that all share one orientation (a parallel grid,
  // a camera slid along a rail) are weakly determined: focal length,
  // principal point and distortion trade against depth and the layout, and
  // the covariance, a local linearisation, understates that (measured on a
  // parallel 2 x 3 grid in the tag room: 1.9 % focal error at 2.6 stated
  // sigma, poses 1.2 deg with mean d2 26). Flagged, not hidden.
  if (estimate_intrinsics) st.intrinsics_status = ba.status;  // ill_conditioned when the covariance failed
  if (estimate_intrinsics && ba.status != Status::kInsufficient) {
    double spread = 0;
    int used = 0;
    for (std::size_t a = 0; a < ds.views.size(); ++a) {
      if (view_slot[a] < 0) continue;
      ++used;
      for (std::size_t b = a + 1; b < ds.views.size(); ++b)
        if (view_slot[b] >= 0)
          spread = std::max(spread, rotation_angle_between(ba.T_world_cam[view_slot[a]].linear(),
                                                           ba.T_world_cam[view_slot[b]].linear()));
    }
    constexpr double kMinSpreadDeg = 10.0;
    if (used > 0 && spread * 180.0 / M_PI < kMinSpreadDeg) {
      st.intrinsics_status = Status::kIllConditioned;
      char buf[400];
      std::snprintf(buf, sizeof buf,
                    "intrinsics estimated from %d views that all share one orientation (within %.1f deg, under %.0f): "
                    "focal length, principal point and distortion trade against depth, so the stated sigma can "
                    "understate the error; add views turned by %.0f deg or more",
                    used, spread * 180.0 / M_PI, kMinSpreadDeg, kMinSpreadDeg);
      st.intrinsics_note = st.intrinsics_note.empty() ? buf : st.intrinsics_note + "; " + buf;
      report.warnings.push_back(buf);
    }
  }
  st.poses = poses;
  st.view_slot = view_slot;
  st.tag_slot = tag_slot;
  st.facet_slot = facet_slot;
  st.markers = markers;
  st.bundle = &ba;
  st.noise_model = noise.to_json(ba.sigma_px);
  st.bundle_options = bo;
  report.calibration_json = options.output.empty() ? ds.root / "calibration.json" : options.output;
  if (options.overlays) write_overlays(st, report.calibration_json.parent_path() / "overlay", options.overlay_residual_gain);
  report.times.write = seconds_since(t0);  // calibration.json itself takes milliseconds
  write_calibration_json(st, report.calibration_json, report.times);
  for (std::size_t v = 0; v < ds.views.size(); ++v)
    report.views_ok += view_slot[v] >= 0 && ba.status != Status::kInsufficient &&
                       ba.view_status[view_slot[v]] != Status::kInsufficient;
  report.rms_px = ba.rms_px;
  return report;
}

}  // namespace lfsim::calib
