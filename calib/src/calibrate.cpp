// The `lfsim calibrate` pipeline (calibrate.h): the numbered stages of
// docs/calibration.md, one function (or, for the bundle adjustment, one
// class) each, with its inputs and outputs as types:
//  1, 2. detect: detection and corner refinement -> Detections
//  3. initial_intrinsics: the dataset's camera or the planar-group fit -> Intrinsics
//  4. initial_layout: the map's tag poses or estimated ones -> Layout
//  5. initial_view_poses: per-view PnP, IPPE ambiguities resolved -> ViewPose per view
//  6. initial_facets: facet assignment, virtual cameras, planes -> Facets
//  7, 8. Adjustment: bundle adjustment, corner refit through estimated
//     intrinsics, noise model (noise_model.h) and outliers, solved again
//  9. calibration_state, then calibration.json (atomic) and overlay images.
// truth.json is never read here.
#include "lfsim/calib/calibrate.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <sstream>
#include <sys/resource.h>
#include <tuple>
#include <utility>

#include <Eigen/Eigenvalues>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "lfsim/calib/internal/calibrate_stages.h"
#include "lfsim/calib/internal/consistency.h"
#include "lfsim/calib/internal/encoding_check.h"
#include "lfsim/calib/facets.h"
#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"
#include "lfsim/core/json.h"
#include "lfsim/calib/internal/noise_model.h"
#include "lfsim/calib/internal/output.h"

namespace lfsim::calib {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// CPU time of the process, all threads (user and system).
double process_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// ---------------------------------------------------------------------------
// Stages 1-6: detection and initial estimates.
// ---------------------------------------------------------------------------

// The detector's options completed from the dataset: its family, mirrored
// search for a mirror array, and, with known intrinsics, edge lines fitted
// in undistorted coordinates.
DetectorOptions detector_options(const CalibrateOptions& options, const Dataset& ds) {
  DetectorOptions detector = options.detector;
  detector.mirrored = detector.mirrored || ds.facet_count > 0;
  if (detector.family.empty()) detector.family = ds.default_family;
  detector.Check();
  if (ds.camera && !options.estimate_intrinsics) detector.refine_options.camera = &*ds.camera;
  return detector;
}

// 1, 2. Detection and corner refinement (detect.cpp, refine.cpp). Ids the
// map does not list are kept and reported, not used.
// The per-view times are added to `parts`.
Detections detect(const Dataset& ds, const DetectorOptions& detector, bool quiet, StageTimes::Parts& parts,
                  ViewImages& images) {
  Detections out;
  out.views = detect_views(ds, detector, quiet, &images);
  ++parts.detection_passes;
  for (const ViewDetections& v : out.views) {
    parts.read_cpu += v.read_seconds;
    parts.library_cpu += v.library_seconds;
    parts.refine_cpu += v.refine_seconds;
  }
  for (const ViewDetections& v : out.views)
    for (const TagDetection& d : v.tags) {
      ++out.count;
      out.mirrored += d.mirrored;
    }
  return out;
}

// 2b. The images' encoding against the tags' edges (encoding_check.h). With
// images.encoding "auto" the views were detected with a provisional
// encoding (provisional_encoding), which the check confirms or replaces,
// the views then detected again. A declared encoding that the images
// clearly contradict is a warning naming the likely one; it is still used.
std::string provisional_encoding(const Dataset& ds) { return ds.images.bits == 16 ? "linear" : "srgb"; }

formats::EncodingReport check_images_encoding(Dataset& ds, const std::string& declared, const std::string& source,
                                              const DetectorOptions& detector, bool quiet, Detections& dets,
                                              ViewImages& images, CalibrationReport& report) {
  const Clock::time_point t0 = Clock::now();
  EncodingCheckOptions check_options;
  check_options.threads = detector.threads;
  const EncodingCheck check = check_encoding(ds, dets.views, check_options, &images);
  report.times.parts.encoding_check = seconds_since(t0);
  formats::EncodingReport out;
  out.declared = declared;
  out.likely = check.likely;
  out.tags = check.tags;
  for (const CurveMeasures& c : check.curves) out.edge_bias_px.emplace_back(tone_curve_name(c.curve), c.bias_px);
  if (declared == "auto") {
    if (!check.likely.empty() && check.likely != ds.images.encoding) {
      ds.images.encoding = check.likely;
      dets = detect(ds, detector, quiet, report.times.parts, images);
    }
    out.note = source + " \"auto\": " +
               (check.likely.empty() ? "undetermined, " + ds.images.encoding + " assumed" : "chose " + check.likely) +
               " (" + check.summary + ")";
    report.encoding_note = out.note;
  } else {
    out.contradicted = check.contradicted;
    const std::string warning = encoding_warning(check, source);
    out.note = warning.empty() ? check.summary : warning;
    if (!warning.empty()) report.warnings.push_back(warning);
  }
  out.used = ds.images.encoding;
  return out;
}

// Tag sizes are in metres. A size of kImplausibleSizeM or more is almost
// certainly in another unit; with a known map the consistency check shows
// it, but an estimated layout absorbs any scale, so it is a warning.
std::string implausible_size_warning(const Dataset& ds) {
  constexpr double kImplausibleSizeM = 5.0;
  int count = 0, first = -1;
  for (std::size_t i = 0; i < ds.markers.size(); ++i)
    if (ds.markers[i].size >= kImplausibleSizeM) {
      ++count;
      if (first < 0) first = static_cast<int>(i);
    }
  if (count == 0) return "";
  char buf[300];
  std::snprintf(buf, sizeof buf,
                "dataset.json markers.tags[%d].size = %g: sizes are in metres (%d of %zu tags are %g m or larger: "
                "sizes in millimetres?)",
                first, ds.markers[first].size, count, ds.markers.size(), kImplausibleSizeM);
  return buf;
}

bool any_map_tag(const Detections& dets, const std::vector<MarkerInfo>& markers) {
  for (const ViewDetections& v : dets.views)
    for (const TagDetection& d : v.tags)
      if (marker_index(markers, d) >= 0) return true;
  return false;
}

// Markers of a family the AprilTag library cannot decode (a ChArUco board's
// ArUco markers, named by their dictionary) are left out of the marker map:
// calibrate uses their board instead. The default family falls back to the
// first decodable marker's (or tag36h11). Returns the warning, empty when
// nothing was left out.
std::string skip_undecodable_markers(Dataset& ds) {
  const std::vector<std::string> known = tag_family_names();
  const auto decodable = [&](const std::string& f) { return std::find(known.begin(), known.end(), f) != known.end(); };
  std::vector<MarkerInfo> kept;
  std::map<std::string, int> skipped;
  for (const MarkerInfo& m : ds.markers)
    if (decodable(m.family))
      kept.push_back(m);
    else
      ++skipped[m.family];
  if (!decodable(ds.default_family)) ds.default_family = kept.empty() ? "tag36h11" : kept.front().family;
  if (skipped.empty()) return "";
  ds.markers = std::move(kept);
  std::string families;
  int count = 0;
  for (const auto& [family, n] : skipped) families += (families.empty() ? "" : ", ") + family, count += n;
  return std::to_string(count) + " marker(s) of dataset.json of a family the AprilTag detector cannot decode (" +
         families + ") left out: a ChArUco board's markers are used through its board (\"boards\")";
}

// No tag of the map and no usable board: why.
std::string board_failure(const Dataset& ds, const Detections& dets) {
  std::string text = "no usable board of dataset.json's " + std::to_string(ds.boards.size()) + " and no tag of the "
                     "marker map found in " + std::to_string(ds.views.size()) + " image(s)";
  for (const std::vector<BoardDetection>& v : dets.boards.views)
    for (const BoardDetection& d : v)
      if (!d.note.empty()) return text + " (" + std::to_string(dets.boards.found) + " board(s) found but left out: " +
                                  ds.boards[d.board].name + ": " + d.note + ")";
  return text;
}

// No detection names a tag of the marker map: the usual cause is the tag
// family (dataset.json or --family). The detector's other families are
// tried on the first few images, exact codes only (no false decodes), and
// the one that decodes the most tags of the map's ids is named.
std::string family_diagnosis(const Dataset& ds, const DetectorOptions& detector, const Detections& dets,
                             ViewImages& views) {
  constexpr std::size_t kTrialImages = 3;
  std::string text = "no " + detector.family + " tag of the marker map found in " + std::to_string(ds.views.size()) +
                     (ds.views.size() == 1 ? " image" : " images");
  if (dets.count > 0) text += " (" + std::to_string(dets.count) + " detections of ids the map does not list)";
  std::vector<GreyImage> images;
  for (std::size_t v = 0; v < std::min(kTrialImages, ds.views.size()); ++v)
    images.push_back(grey_image(views.get(v), ds.images, ds.views[v].image));
  struct Best {
    std::string family;
    std::size_t view = 0;
    int in_map = 0, tags = 0;
  } best;
  std::string others;
  for (const std::string& f : tag_family_names()) {
    if (f == detector.family) continue;
    others += (others.empty() ? "" : ", ") + f;
    DetectorOptions o = detector;
    o.family = f;
    o.refine = false;
    o.max_hamming = 0;
    const TagDetector trial(o);
    for (std::size_t v = 0; v < images.size(); ++v) {
      const std::vector<TagDetection> found = trial.detect(images[v]);
      int in_map = 0;
      for (const TagDetection& d : found)
        in_map += std::any_of(ds.markers.begin(), ds.markers.end(), [&](const MarkerInfo& m) { return m.id == d.id; });
      const int n = static_cast<int>(found.size());
      if (std::tie(in_map, n) > std::tie(best.in_map, best.tags)) best = {f, v, in_map, n};
    }
  }
  const std::string first = std::to_string(images.size()) + (images.size() == 1 ? " image" : " images");
  if (best.tags == 0)
    return text + "; no other family (" + others + ") decodes a tag in the first " + first +
           " either: are the tags in view, large and sharp enough (--decimate, --sigma)?";
  text += "; " + best.family + " decodes " + std::to_string(best.tags) + (best.tags == 1 ? " tag" : " tags") +
          " in " + ds.views[best.view].file + ": ";
  const bool map_family = std::any_of(ds.markers.begin(), ds.markers.end(),
                                      [&](const MarkerInfo& m) { return m.family == best.family; });
  const bool given = detector.family != ds.default_family;
  if (map_family)
    text += "use --family " + best.family;
  else
    text += "set markers.family (and any markers.tags[k].family) in dataset.json to \"" + best.family + "\"" +
            (given ? " and drop --family " + detector.family : "");
  return text;
}

void append_note(std::string& notes, const std::string& note) { notes += (notes.empty() ? "" : "; ") + note; }

// 3. Intrinsics: the dataset's, or initialised from planar groups of tags.
// With usable board views, the boards' corners initialise them instead.
Intrinsics initial_intrinsics(const Dataset& ds, const ImageSize& size, const Detections& dets,
                              bool estimate_intrinsics) {
  Intrinsics out;
  out.estimated = estimate_intrinsics || !ds.camera;
  if (ds.camera) {
    out.camera = *ds.camera;
    return out;
  }
  // The headers' common size (check_image_sizes): no need to decode an image for it.
  const IntrinsicsInit init = dets.boards.usable > 0
                                  ? board_intrinsics(ds, size.width, size.height, dets.boards)
                                  : initialise_intrinsics(size.width, size.height, dets.views, ds.markers);
  out.note = init.note;
  if (init.status == Status::kInsufficient)
    throw InputError(ds.root.string() + ": dataset.json has no camera and the intrinsics cannot be initialised: " +
                     init.note);
  out.camera = init.camera;
  return out;
}

// 4. Layout: the map's tag poses, or tag poses chained through views that
// see several tags (layout.cpp).
// A partial map (some tags with T_world_tag) keeps the given poses: they
// fix the world frame and are held in the bundle adjustment, and only the
// other tags are estimated, chained from views that see a given tag. When
// no tag with a given pose is seen, the given poses cannot fix the frame:
// the layout is then estimated from the lowest observed tag, as without a
// map, and the note says so.
bool any_map_tag(const Detections& dets, const std::vector<MarkerInfo>& markers);

Layout initial_layout(const Dataset& ds, const CameraModel& camera, const Detections& dets) {
  Layout out;
  out.markers = ds.markers;
  out.given.assign(ds.markers.size(), false);
  // No tag seen (boards only): the given tag poses are the map, nothing is chained.
  if (ds.has_marker_map() || !any_map_tag(dets, ds.markers)) {
    out.given.assign(ds.markers.size(), true);
    return out;
  }
  std::vector<bool> seen(ds.markers.size(), false);
  for (const ViewDetections& v : dets.views)
    for (const TagDetection& d : v.tags)
      if (const int m = marker_index(ds.markers, d); m >= 0 && !d.mirrored) seen[m] = true;
  int given = 0, given_seen = 0;
  for (std::size_t i = 0; i < ds.markers.size(); ++i)
    if (ds.markers[i].T_world_tag) ++given, given_seen += seen[i];
  std::string dropped;
  if (given > 0 && given_seen == 0) {
    for (MarkerInfo& m : out.markers) m.T_world_tag.reset();
    dropped = std::to_string(given) + " tag(s) with T_world_tag in dataset.json but none of them seen directly: "
              "their poses cannot fix the world frame, which the gauge tag defines instead";
  }
  const LayoutInit layout = initialise_layout(camera, dets.views, out.markers);
  out.note = layout.note;
  out.forced = layout.forced;
  if (!dropped.empty()) append_note(out.note, dropped);
  out.estimated = true;
  if (given_seen > 0) {
    for (std::size_t i = 0; i < out.markers.size(); ++i) out.given[i] = out.markers[i].T_world_tag.has_value();
  } else {
    out.gauge_tag_id = layout.gauge_tag_id;
  }
  for (std::size_t i = 0; i < out.markers.size(); ++i)
    if (!out.markers[i].T_world_tag && layout.T_world_tag[i]) out.markers[i].T_world_tag = layout.T_world_tag[i];
  return out;
}

// 5. View poses: one PnP per view (each on its own, the views on `threads`
// threads), IPPE ambiguities resolved across views.
std::vector<ViewPose> initial_view_poses(const CameraModel& camera, const Detections& dets,
                                         const std::vector<MarkerInfo>& markers, int threads) {
  std::vector<ViewPose> poses(dets.views.size());
  tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, dets.views.size(), [&](std::size_t v) {
      poses[v] = estimate_view_pose(camera, dets.views[v].tags, markers);
    });
  });
  resolve_ambiguities(poses);
  return poses;
}

// 6, before the facets are estimated: a mirrored detection whose quad is
// not wholly seen through its facet, by the declared facets (dataset.json
// mirrors.layout corners_world) and the view's pose, is cut by the facet's
// border (facet_border_check with no margin): partly seen through a
// neighbour, the gap or the frame, its corners are no reflection in one
// plane (measured on tagroom-mirrors: refined 1.1 px off). A quad inside
// whose surroundings only are cut (the half cell and pixel corner
// refinement reads beyond it) is not marked: such detections were measured
// no worse than the others of their kind (refined 0.11-0.13 px among
// 0.05-0.13 px on tagroom-mirrors, library ones within their spread on a
// small array), refinement checks what it reads, and leaving two of them
// out cost tagroom-mirrors' camera 0.011 -> 0.029 deg. Marks them in `cut`
// (exclude_border_cut decides). Without a declared layout nothing is
// checked; a detection whose centre is not seen through its facet by the
// layout (its corners disagree with the image) is not marked, and noted.
void mark_border_cut(const Dataset& ds, const CameraModel& camera, const Rigid3& T_world_cam,
                     const std::vector<TagDetection>& tags, std::vector<bool>& cut, std::string& view_note) {
  cut.assign(tags.size(), false);
  if (static_cast<int>(ds.facet_layout.size()) != ds.facet_count) return;
  std::vector<std::array<Vec3, 4>> corners(ds.facet_count);
  for (const FacetNominal& f : ds.facet_layout)
    if (f.id >= 0 && f.id < ds.facet_count) corners[f.id] = f.corners_world;
  int outside = 0;
  for (std::size_t i = 0; i < tags.size(); ++i) {
    const TagDetection& d = tags[i];
    if (!d.mirrored || d.facet < 0 || d.facet >= ds.facet_count) continue;
    const FacetBorder b =
        facet_border_check(camera, T_world_cam, corners, d, tag_family(d.family).width_at_border, 0.0, 0.0);
    outside += b == FacetBorder::kOutside;
    cut[i] = b == FacetBorder::kCut;
  }
  if (outside > 0)
    append_note(view_note, std::to_string(outside) +
                               " mirrored detection(s) not seen through their facet by the declared layout's "
                               "corners (the layout disagrees with the image): kept, not checked for facet borders");
}

// How far a facet's plane may lose determination to border exclusions
// (facets.h choose_border_exclusions): each parameter's sigma at most twice
// that with every detection. Measured on a 3 x 3 array of 0.3 m facets at
// 1 m: a facet's third tag out grows it 1.5-1.7x; its second (one tag left)
// 4.3-4.9x, and the offset's stated sigma went from 3.4 to 14.7 mm, its
// error to 19 mm. A detection kept is still judged by the outlier rule.
constexpr double kBorderCutMaxSigmaGrowth = 2.0;

// Per view of stage 6, before the exclusions are decided.
struct FacetViewPass {
  std::optional<Rigid3> pose;
  std::vector<VirtualCamera> virt;                  // from every assigned detection
  std::vector<std::pair<int, Plane>> mirror_planes;  // a view posed from the mirrors alone: its facets' planes
  std::vector<bool> cut;                             // per detection: cut by its facet's border
};

// Which border-cut detections are excluded (Detections::excluded), facet by
// facet over all views (choose_border_exclusions with the information of
// each detection about the facet's centre, the initial poses held, corners
// weighted as the first solve weighs them), in view and detection order; the
// facets' notes say how many were excluded and kept. Returns how many were
// excluded; `kept_cut` how many were kept.
int exclude_border_cut(const Dataset& ds, const CameraModel& camera, const std::vector<MarkerInfo>& markers,
                             const std::vector<FacetViewPass>& pass, Detections& dets, std::vector<std::string>& notes,
                             int& kept_cut) {
  kept_cut = 0;
  if (static_cast<int>(ds.facet_layout.size()) != ds.facet_count) return 0;
  std::vector<const FacetNominal*> layout(ds.facet_count, nullptr);
  for (const FacetNominal& f : ds.facet_layout)
    if (f.id >= 0 && f.id < ds.facet_count) layout[f.id] = &f;
  NoiseModel weights;
  weights.assume_kind_ratio();
  std::vector<Mat3> all(ds.facet_count, Mat3::Zero());
  std::vector<std::vector<Mat3>> cut_info(ds.facet_count);
  std::vector<std::vector<std::pair<std::size_t, std::size_t>>> cut_at(ds.facet_count);
  for (std::size_t v = 0; v < pass.size(); ++v) {
    if (!pass[v].pose) continue;
    const std::vector<TagDetection>& tags = dets.views[v].tags;
    for (std::size_t i = 0; i < tags.size(); ++i) {
      const TagDetection& d = tags[i];
      if (!d.mirrored || d.facet < 0 || d.facet >= ds.facet_count || !layout[d.facet]) continue;
      const FacetNominal& f = *layout[d.facet];
      const Vec3 centre = 0.25 * (f.corners_world[0] + f.corners_world[1] + f.corners_world[2] + f.corners_world[3]);
      const Mat3 info = facet_plane_information(camera, *pass[v].pose, markers, f.plane, centre, d,
                                                weights.class_sigma(NoiseModel::class_of(d)));
      all[d.facet] += info;
      if (pass[v].cut[i]) cut_info[d.facet].push_back(info), cut_at[d.facet].emplace_back(v, i);
    }
  }
  int excluded = 0;
  for (int f = 0; f < ds.facet_count; ++f) {
    if (cut_info[f].empty()) continue;
    const BorderExclusions b = choose_border_exclusions(all[f], cut_info[f], kBorderCutMaxSigmaGrowth);
    const int out = static_cast<int>(std::count(b.excluded.begin(), b.excluded.end(), true));
    const int in = static_cast<int>(b.excluded.size()) - out;
    for (std::size_t k = 0; k < b.excluded.size(); ++k)
      if (b.excluded[k])
        dets.excluded[cut_at[f][k].first][cut_at[f][k].second] =
            "cut by the border of facet " + std::to_string(f) + " (the quad is not wholly seen through this facet)";
    excluded += out;
    kept_cut += in;
    char buf[160];
    if (out > 0) {
      std::snprintf(buf, sizeof buf, " (the sigma of a parameter of its plane grows %.2fx without them)", b.growth);
      append_note(notes[f],
                  std::to_string(out) + " detection(s) cut by this facet's border excluded from the estimation" + buf);
    }
    if (in > 0) {
      if (std::isfinite(b.refused_growth))
        std::snprintf(buf, sizeof buf, "would grow %.1fx, more than %.0fx", b.refused_growth, kBorderCutMaxSigmaGrowth);
      else
        std::snprintf(buf, sizeof buf, "would not be determined");
      append_note(notes[f], std::to_string(in) + " detection(s) cut by this facet's border kept: without them the "
                            "sigma of a parameter of its plane " + buf);
    }
  }
  return excluded;
}

// 6. Mirror facets: mirrored detections assigned to facets (TagDetection::
// facet), a view without a direct pose posed from the virtual cameras alone
// (`poses` updated), the detections cut by a facet border marked
// (mark_border_cut) and some excluded (exclude_border_cut), then each
// facet's virtual camera from the detections kept and the planes from the
// real and virtual cameras.
Facets initial_facets(const Dataset& ds, const CameraModel& camera, const std::vector<MarkerInfo>& markers,
                      Detections& dets, std::vector<ViewPose>& poses) {
  Facets out;
  out.view_notes.assign(ds.views.size(), "");
  std::vector<Plane> nominal;
  for (const FacetNominal& f : ds.facet_layout) nominal.push_back(f.plane);
  out.planes.assign(ds.facet_count, std::nullopt);
  out.notes.assign(ds.facet_count, "");
  if (ds.facet_count == 0) return out;
  const auto virtual_cameras = [&](const std::vector<TagDetection>& tags) {
    std::vector<VirtualCamera> vc;
    for (int f = 0; f < ds.facet_count; ++f) vc.push_back(estimate_virtual_camera(camera, markers, tags, f));
    return vc;
  };
  std::vector<FacetViewPass> pass(ds.views.size());
  for (std::size_t v = 0; v < ds.views.size(); ++v) {
    std::vector<TagDetection>& tags = dets.views[v].tags;
    FacetViewPass& p = pass[v];
    if (poses[v].status != Status::kInsufficient) p.pose = poses[v].T_world_cam;
    const std::string note = assign_facets(camera, markers, ds.facet_count, nominal, p.pose, tags);
    if (!note.empty()) append_note(out.view_notes[v], note);
    p.virt = virtual_cameras(tags);
    if (!p.pose) {
      // No direct view: the camera from the mirror views alone.
      std::vector<Rigid3> T_world_virtual;
      std::vector<int> used;
      for (const VirtualCamera& vc : p.virt)
        if (vc.status == Status::kOk) T_world_virtual.push_back(vc.T_world_virtual), used.push_back(vc.facet);
      MirrorOnlyEstimate mo = camera_from_virtual_cameras(T_world_virtual);
      append_note(out.view_notes[v],
                  "pose from mirror views alone (" + std::to_string(used.size()) + " facets): " + mo.note);
      if (mo.status != Status::kInsufficient) {
        poses[v].status = mo.status;
        poses[v].T_world_cam = mo.T_world_cam;
        p.pose = mo.T_world_cam;
        for (std::size_t i = 0; i < used.size(); ++i) p.mirror_planes.emplace_back(used[i], mo.planes[i]);
      }
    }
    if (p.pose) mark_border_cut(ds, camera, *p.pose, tags, p.cut, out.view_notes[v]);
  }
  dets.excluded.assign(ds.views.size(), {});
  for (std::size_t v = 0; v < ds.views.size(); ++v) dets.excluded[v].assign(dets.views[v].tags.size(), "");
  out.border_cut = exclude_border_cut(ds, camera, markers, pass, dets, out.notes, out.border_cut_kept);
  for (std::size_t v = 0; v < ds.views.size(); ++v) {
    FacetViewPass& p = pass[v];
    if (!p.pose) continue;
    // With detections excluded, the virtual cameras (and a mirror-only
    // view's planes) again from those kept.
    const std::vector<std::string>& why = dets.excluded[v];
    if (std::any_of(why.begin(), why.end(), [](const std::string& w) { return !w.empty(); })) {
      std::vector<TagDetection> kept = dets.views[v].tags;
      for (std::size_t i = 0; i < kept.size(); ++i)
        if (!why[i].empty()) kept[i].facet = -1;
      p.virt = virtual_cameras(kept);
      p.mirror_planes.clear();
    }
    for (const auto& [f, plane] : p.mirror_planes)
      if (!out.planes[f]) out.planes[f] = plane;
    for (const VirtualCamera& vc : p.virt)
      if (vc.status != Status::kInsufficient && !out.planes[vc.facet])
        out.planes[vc.facet] = plane_from_cameras(*p.pose, vc.T_world_virtual);
  }
  for (int f = 0; f < ds.facet_count; ++f) {
    if (!out.planes[f] && static_cast<std::size_t>(f) < nominal.size()) {
      out.planes[f] = nominal[f];
      append_note(out.notes[f], "no tag seen through this facet: nominal layout kept, not estimated");
    } else if (!out.planes[f]) {
      append_note(out.notes[f], "no tag seen through this facet");
    }
  }
  return out;
}

// ---------------------------------------------------------------------------
// Stages 7-8: bundle adjustment, noise model and outliers.
// ---------------------------------------------------------------------------

// The bundle adjustment over the views with a pose, the tags with a pose
// and the facets with a plane, and the corner noise model its observations
// are weighted with. Run() solves, refits the corners through estimated
// intrinsics, then estimates the noise model, rejects outliers and solves
// again, twice.
class Adjustment {
 public:
  Adjustment(const Dataset& ds, const CalibrateOptions& options, const DetectorOptions& detector,
             const Intrinsics& intrinsics, const Layout& layout, const std::vector<ViewPose>& poses,
             const Facets& facets, const BoardPoses& board_poses, Detections& dets);
  void Run();

  const BundleSlots& slots() const { return slots_; }
  const BundleOptions& options() const { return bo_; }
  const BundleResult& result() const { return ba_; }
  const NoiseModel& noise() const { return noise_; }
  // Set when the gauge tag's print scale was added to the covariances.
  const std::string& gauge_scale_note() const { return gauge_scale_note_; }
  // Every view's fit against the noise model, dataset order (unchecked:
  // views outside the problem, or an unsolved problem).
  std::vector<ViewConsistency> Consistency() const;
  // The bundle stage's parts (solves, solve, covariance, refit).
  void AddTimes(StageTimes::Parts& parts) const;

 private:
  void Solve();  // bundle_adjust(bp_, bo_) into ba_, timed
  void Setup(const CameraModel& camera, const std::vector<ViewPose>& poses, const Facets& facets);
  BundleOptions Options(const CalibrateOptions& options, bool estimate_intrinsics, const Layout& layout) const;
  void FillObservations();
  Vec8 Residuals(int v, int m, const TagDetection& d) const;
  void RefitCorners();
  void EstimateNoiseModel();
  NoiseModel::Redundancy ClassRedundancy() const;
  void AddGaugeScale();
  int RejectOutliers();
  void Resolve();
  void SetupBoards();
  void AddBoardOptions(BundleOptions& bo) const;
  void FillBoardObservations();
  bool HasTagObservations() const;
  void UpdateBoards();

  const Dataset& ds_;
  const DetectorOptions& detector_;
  const std::vector<MarkerInfo>& markers_;
  const std::vector<bool>& given_;  // Layout::given
  std::vector<ViewDetections>& dets_;
  BoardDetections& boards_;
  const BoardPoses& board_poses_;
  std::vector<double> board_weight_;  // per dataset board: its corners' weight (1 / sigma in common units)
  bool estimate_intrinsics_;
  BundleProblem bp_;
  BundleSlots slots_;
  NoiseModel noise_;
  BundleOptions bo_;
  BundleResult ba_;
  std::string gauge_scale_note_;
  int solves_ = 0;
  double solve_s_ = 0, covariance_s_ = 0, refit_s_ = 0;
};

Adjustment::Adjustment(const Dataset& ds, const CalibrateOptions& options, const DetectorOptions& detector,
                       const Intrinsics& intrinsics, const Layout& layout, const std::vector<ViewPose>& poses,
                       const Facets& facets, const BoardPoses& board_poses, Detections& dets)
    : ds_(ds),
      detector_(detector),
      markers_(layout.markers),
      given_(layout.given),
      dets_(dets.views),
      boards_(dets.boards),
      board_poses_(board_poses),
      board_weight_(ds.boards.size(), 1.0),
      estimate_intrinsics_(intrinsics.estimated),
      noise_(options.correlated_corners) {
  slots_.excluded = &dets.excluded;
  noise_.assume_kind_ratio();  // the first solve's weights
  Setup(intrinsics.camera, poses, facets);
  FillObservations();
  bo_ = Options(options, intrinsics.estimated, layout);
}

// Slots and initial values, in dataset order.
void Adjustment::Setup(const CameraModel& camera, const std::vector<ViewPose>& poses, const Facets& facets) {
  bp_.camera = camera;
  slots_.view.assign(ds_.views.size(), -1);
  slots_.tag.assign(markers_.size(), -1);
  slots_.facet.assign(ds_.facet_count, -1);
  for (std::size_t v = 0; v < ds_.views.size(); ++v)
    if (poses[v].status != Status::kInsufficient) {
      slots_.view[v] = static_cast<int>(bp_.T_world_cam.size());
      bp_.T_world_cam.push_back(poses[v].T_world_cam);
    }
  for (std::size_t i = 0; i < markers_.size(); ++i)
    if (markers_[i].T_world_tag) {
      slots_.tag[i] = static_cast<int>(bp_.T_world_tag.size());
      bp_.T_world_tag.push_back(*markers_[i].T_world_tag);
      bp_.tag_size.push_back(markers_[i].size);
    }
  for (int f = 0; f < ds_.facet_count; ++f)
    if (facets.planes[f]) {
      slots_.facet[f] = static_cast<int>(bp_.facets.size());
      bp_.facets.push_back(*facets.planes[f]);
    }
  SetupBoards();
}

// Each placed board is one rigid object of the bundle problem, after the
// markers: its inner corners are its points (BundleProblem::tag_points).
void Adjustment::SetupBoards() {
  slots_.board.assign(ds_.boards.size(), -1);
  if (ds_.boards.empty()) return;
  bp_.tag_points.assign(bp_.T_world_tag.size(), {});
  for (std::size_t b = 0; b < ds_.boards.size(); ++b) {
    if (!board_poses_.T_world_board[b]) continue;
    const BoardLayout& layout = ds_.boards[b].layout;
    slots_.board[b] = static_cast<int>(bp_.T_world_tag.size());
    bp_.T_world_tag.push_back(*board_poses_.T_world_board[b]);
    bp_.tag_size.push_back(layout.square);
    std::vector<Vec3> pts;
    for (int k = 0; k < layout.inner_corner_count(); ++k) pts.push_back(layout.inner_corner(k));
    bp_.tag_points.push_back(std::move(pts));
  }
}

// Boards: a given pose held, the gauge board fixing the frame when nothing
// else does, the others estimated (the marker map's tags then held).
void Adjustment::AddBoardOptions(BundleOptions& bo) const {
  bool estimated = false;
  for (std::size_t b = 0; b < slots_.board.size(); ++b)
    estimated = estimated || (slots_.board[b] >= 0 && !board_poses_.held[b] && static_cast<int>(b) != board_poses_.gauge);
  if (estimated && !bo.estimate_tags) {
    bo.estimate_tags = true;
    for (int slot : slots_.tag)
      if (slot >= 0) bo.held_tags.push_back(slot);
  }
  for (std::size_t b = 0; b < slots_.board.size(); ++b) {
    if (slots_.board[b] < 0) continue;
    if (board_poses_.held[b]) bo.held_tags.push_back(slots_.board[b]);
    if (static_cast<int>(b) == board_poses_.gauge) bo.gauge_tag = slots_.board[b];
  }
}

// What is estimated follows the dataset: intrinsics when unknown (or asked
// for), tag poses without a map (the gauge tag fixed) or missing from a
// partial one (the given tags held), planes with facets.
BundleOptions Adjustment::Options(const CalibrateOptions& options, bool estimate_intrinsics,
                                  const Layout& layout) const {
  BundleOptions bo = options.bundle;
  bo.estimate_intrinsics = estimate_intrinsics;
  if (estimate_intrinsics && options.estimate_distortion)
    bo.estimate_distortion = {true, true, true, true, options.estimate_k3};
  bo.estimate_tags = layout.estimated;
  if (bo.estimate_tags) {
    for (std::size_t i = 0; i < markers_.size(); ++i) {
      if (slots_.tag[i] < 0) continue;
      if (layout.gauge_tag_id >= 0 && markers_[i].id == layout.gauge_tag_id) bo.gauge_tag = slots_.tag[i];
      if (layout.given[i]) bo.held_tags.push_back(slots_.tag[i]);
    }
  }
  bo.estimate_facets = !bp_.facets.empty();
  AddBoardOptions(bo);
  return bo;
}

// The observations of the used detections, weighted by the noise model: a
// refined detection's four corners as one whitened group.
void Adjustment::FillObservations() {
  std::vector<const TagDetection*> used;
  slots_.for_each_usable(std::as_const(dets_), markers_, [&](int, int, const TagDetection& d) { used.push_back(&d); });
  noise_.update_shape_scale(used);
  bp_.observations.clear();
  bp_.group_sqrt_info.clear();
  slots_.for_each_usable(std::as_const(dets_), markers_, [&](int v, int m, const TagDetection& d) {
    const double w = noise_.weight(d);
    int group = -1;
    if (const std::optional<Mat8> S = noise_.shape_whitening(d)) {
      group = static_cast<int>(bp_.group_sqrt_info.size());
      bp_.group_sqrt_info.push_back(w * *S);
    }
    for (int k = 0; k < 4; ++k)
      bp_.observations.push_back(
          {slots_.view[v], slots_.tag[m], d.mirrored ? slots_.facet[d.facet] : -1, k, d.corners[k], w, group});
  });
  FillBoardObservations();
}

// The usable board detections' corners (not rejected), each with its board's weight.
void Adjustment::FillBoardObservations() {
  for (std::size_t v = 0; v < boards_.views.size(); ++v) {
    if (slots_.view[v] < 0) continue;
    for (const BoardDetection& d : boards_.views[v]) {
      if (!d.usable() || slots_.board[d.board] < 0) continue;
      for (std::size_t i = 0; i < d.ids.size(); ++i)
        if (!d.rejected[i])
          bp_.observations.push_back(
              {slots_.view[v], slots_.board[d.board], -1, d.ids[i], d.corners[i], board_weight_[d.board], -1});
    }
  }
}

bool Adjustment::HasTagObservations() const {
  bool any = false;
  slots_.for_each_usable(std::as_const(dets_), markers_, [&](int, int, const TagDetection&) { any = true; });
  return any;
}

// 8, boards: each board's corner sigma from its residuals (degrees of
// freedom as ClassRedundancy shares them: each residual less its share of
// the view, board and intrinsics it depends on), corners beyond 5 sigma
// rejected, and the weight common sigma / board sigma for the next solve.
void Adjustment::UpdateBoards() {
  const int nb = static_cast<int>(ds_.boards.size());
  if (nb == 0 || ba_.status == Status::kInsufficient) return;
  std::vector<double> view_res(bp_.T_world_cam.size(), 0), tag_res(bp_.T_world_tag.size(), 0);
  for (const BundleObservation& o : bp_.observations) view_res[o.view] += 2, tag_res[o.tag] += 2;
  const double all_res = 2.0 * bp_.observations.size();
  const double intrinsics = bo_.estimate_intrinsics ? 8.0 : 0.0;
  std::vector<double> sq(nb, 0), dof(nb, 0);
  struct Corner {
    BoardDetection* d;
    std::size_t i;
    double r;
  };
  std::vector<std::vector<Corner>> corners(nb);
  for (std::size_t v = 0; v < boards_.views.size(); ++v) {
    const int vs = slots_.view[v];
    if (vs < 0) continue;
    for (BoardDetection& d : boards_.views[v]) {
      const int bs = d.usable() ? slots_.board[d.board] : -1;
      if (bs < 0) continue;
      const bool free = bo_.estimate_tags && !board_poses_.held[d.board] && d.board != board_poses_.gauge;
      const double share = 6.0 / view_res[vs] + (free ? 6.0 / tag_res[bs] : 0.0) + intrinsics / all_res;
      for (std::size_t i = 0; i < d.ids.size(); ++i) {
        if (d.rejected[i]) continue;
        const Vec3 X = ba_.T_world_tag[bs] * ds_.boards[d.board].layout.inner_corner(d.ids[i]);
        const double r = (ba_.camera.project_unchecked(ba_.T_world_cam[vs].inverse() * X) - d.corners[i]).norm();
        sq[d.board] += r * r;
        dof[d.board] += 2.0 * (1.0 - share);
        corners[d.board].push_back({&d, i, r});
      }
    }
  }
  const bool tags = HasTagObservations();
  const double common = tags ? noise_.common_sigma_px(ba_.sigma_px) : 1.0;
  constexpr double kOutlierSigmas = 5;  // on the 2-D residual norm
  for (int b = 0; b < nb; ++b) {
    if (!(dof[b] > 0)) continue;
    const double sigma = std::sqrt(sq[b] / dof[b]);
    for (const Corner& c : corners[b])
      if (c.r > kOutlierSigmas * sigma) c.d->rejected[c.i] = true;
    // Without tags the boards' weight-1 sigma is the posterior one.
    if (sigma > 0 && tags) board_weight_[b] = common / sigma;
  }
}

// Residuals of a detection's corners under the current solution (predicted - observed).
Vec8 Adjustment::Residuals(int v, int m, const TagDetection& d) const {
  Vec8 res;
  for (int k = 0; k < 4; ++k) {
    Vec3 X = ba_.T_world_tag[slots_.tag[m]] * tag_corners(markers_[m].size)[k];
    if (d.mirrored) {
      const Plane& p = ba_.facets[slots_.facet[d.facet]];
      X -= 2.0 * (p.n.dot(X) - p.d) * p.n;
    }
    res.segment<2>(2 * k) =
        ba_.camera.project_unchecked(ba_.T_world_cam[slots_.view[v]].inverse() * X) - d.corners[k];
  }
  return res;
}

// Stage 2 again with estimated intrinsics: the first refinement fitted
// straight lines to distorted edges; refit them in undistorted coordinates
// through the estimated camera.
void Adjustment::RefitCorners() {
  RefineOptions ro = detector_.refine_options;
  ro.camera = &ba_.camera;
  for (std::size_t v = 0; v < ds_.views.size(); ++v) {
    if (slots_.view[v] < 0) continue;
    const GreyImage image = load_grey(ds_.views[v].image, ds_.images);
    for (TagDetection& d : dets_[v].tags)
      if (d.refined)
        if (std::optional<RefinedQuad> q = refine_quad(image, d.corners_library, ro)) {
          d.corners = q->corners;
          d.corner_cov_unit = q->corner_cov_unit;
          d.edge_rms_px = q->edge_rms_px;
        }
  }
}

// 8. The noise model from the residuals of the current solution, or its
// priors where they leave too few degrees of freedom (noise_model.h).
void Adjustment::EstimateNoiseModel() {
  std::vector<DetectionResidual> res;
  slots_.for_each_usable(std::as_const(dets_), markers_, [&](int v, int m, const TagDetection& d) {
    res.push_back({&d, v, Residuals(v, m, d)});
  });
  noise_.estimate(res);
  noise_.apply_priors(res, ClassRedundancy());
  bo_.fixed_sigma_px = noise_.prior_mode() ? noise_.common_sigma_px(0) : 0.0;
}

// Each class's residual degrees of freedom: a detection's 8 residuals less
// its share of every free block it depends on (the block's parameters in
// proportion to the residuals on it: an equal-leverage approximation whose
// sum over all detections is the problem's residuals minus parameters).
NoiseModel::Redundancy Adjustment::ClassRedundancy() const {
  struct Use {
    int view, tag, facet, cls;
  };
  std::vector<Use> uses;
  std::vector<double> view_res(slots_.view.size(), 0), tag_res(markers_.size(), 0), facet_res(slots_.facet.size(), 0);
  double all_res = 0;
  slots_.for_each_usable(std::as_const(dets_), markers_, [&](int v, int m, const TagDetection& d) {
    uses.push_back({v, m, d.mirrored ? d.facet : -1, NoiseModel::class_of(d)});
    view_res[v] += 8, tag_res[m] += 8, all_res += 8;
    if (d.mirrored) facet_res[d.facet] += 8;
  });
  double intrinsics = 0;
  if (bo_.estimate_intrinsics) {
    intrinsics = 4;
    for (bool e : bo_.estimate_distortion) intrinsics += e;
  }
  const auto tag_free = [&](int m) {
    if (!bo_.estimate_tags || given_[m]) return false;
    return slots_.tag[m] != bo_.gauge_tag;
  };
  NoiseModel::Redundancy r;
  for (const Use& u : uses) {
    double share = (bo_.estimate_views ? 6.0 / view_res[u.view] : 0.0) + (tag_free(u.tag) ? 6.0 / tag_res[u.tag] : 0.0) +
                   (u.facet >= 0 && bo_.estimate_facets ? 3.0 / facet_res[u.facet] : 0.0) + intrinsics / all_res;
    r.dof[u.cls] += 8.0 * (1.0 - share);
    r.residuals[u.cls] += 8.0;
  }
  return r;
}

// 8. Outliers (TagDetection::rejected) under the current solution and noise
// model. In a partial map the detections of the tags with given poses are
// never candidates: a given pose that the images contradict would otherwise
// be dropped view by view (the estimated tags absorbing the rest) and the
// answer look consistent; kept, it shows in the consistency check.
int Adjustment::RejectOutliers() {
  std::vector<DetectionResidual> res;
  std::vector<TagDetection*> det;
  slots_.for_each_usable(dets_, markers_, [&](int v, int m, TagDetection& d) {
    if (bo_.estimate_tags && given_[m]) return;
    res.push_back({&d, v, Residuals(v, m, d)});
    det.push_back(&d);
  });
  const std::vector<int> out = noise_.select_outliers(res);
  for (int i : out) det[i]->rejected = true;
  return static_cast<int>(out.size());
}

// Solve again from the current solution with the current observations and
// noise model.
void Adjustment::Resolve() {
  FillObservations();
  bp_.camera = ba_.camera;
  bp_.T_world_cam = ba_.T_world_cam;
  if (bo_.estimate_tags) bp_.T_world_tag = ba_.T_world_tag;
  if (bo_.estimate_facets) bp_.facets = ba_.facets;
  Solve();
}

void Adjustment::Solve() {
  ba_ = bundle_adjust(bp_, bo_);
  ++solves_;
  solve_s_ += ba_.solve_seconds;
  covariance_s_ += ba_.covariance_seconds;
}

void Adjustment::AddTimes(StageTimes::Parts& parts) const {
  parts.solves += solves_;
  parts.solve += solve_s_;
  parts.covariance += covariance_s_;
  parts.refit += refit_s_;
}

std::vector<ViewConsistency> Adjustment::Consistency() const {
  std::vector<ViewConsistency> out(ds_.views.size());
  if (ba_.status == Status::kInsufficient) return out;
  std::vector<std::vector<DetectionResidual>> per_view(ds_.views.size());
  slots_.for_each_usable(std::as_const(dets_), markers_, [&](int v, int m, const TagDetection& d) {
    per_view[v].push_back({&d, v, Residuals(v, m, d)});
  });
  for (std::size_t v = 0; v < per_view.size(); ++v)
    if (!per_view[v].empty()) out[v] = check_view_consistency(per_view[v], noise_, noise_.common_sigma_px(ba_.sigma_px));
  return out;
}

void Adjustment::Run() {
  if (bp_.T_world_cam.empty() || bp_.observations.empty()) {
    ba_.status = Status::kInsufficient;
    ba_.rms_px = std::nan("");  // no residual: undetermined, never a perfect 0
    ba_.message = "no view has a pose: nothing to adjust";
    return;
  }
  // Only the last solve's covariances are read: the solves before it feed
  // the next one their values, residuals and whether anything was solved
  // (kInsufficient), none of which the covariance step changes, so they skip it.
  const bool covariance = bo_.covariance;
  bo_.covariance = false;
  Solve();
  const bool tags = HasTagObservations();
  if (tags && estimate_intrinsics_ && detector_.refine && ba_.status != Status::kInsufficient) {
    const Clock::time_point t0 = Clock::now();
    RefitCorners();
    refit_s_ += seconds_since(t0);
    Resolve();
  }
  // Twice: the model and the rejection each use the previous solution.
  // Boards only: no tag noise model; the posterior sigma is the boards'.
  constexpr int kPasses = 2;
  for (int pass = 0; pass < kPasses && ba_.status != Status::kInsufficient; ++pass) {
    if (tags) {
      EstimateNoiseModel();
      RejectOutliers();
    }
    UpdateBoards();
    bo_.covariance = covariance && pass == kPasses - 1;
    Resolve();
  }
  bo_.covariance = covariance;
  AddGaugeScale();
}

// The gauge tag's printed size is part of its single-tag uncertainty: a
// gauge printed (1 + e) times its stated size scales every position in its
// frame by (1 + e) about its origin (rotations unchanged), which no residual
// shows when the data have too little redundancy to check the tag against
// others (the noise model on its priors). Then every view and estimated tag
// gets the print-scale term kPrintScaleSigma^2 p p^T on its position block
// (p its position in the gauge frame, the Jacobian of that frame change).
// 0.5 %: a tag printed 1 % too large, as office printers scale, is 2 sigma.
void Adjustment::AddGaugeScale() {
  constexpr double kPrintScaleSigma = 0.005;
  if (!noise_.prior_mode() || bo_.gauge_tag < 0 || ba_.status == Status::kInsufficient || !ba_.covariance_known)
    return;
  const double var = kPrintScaleSigma * kPrintScaleSigma;
  for (std::size_t i = 0; i < ba_.view_covariance.size(); ++i) {
    if (ba_.view_status[i] != Status::kOk) continue;
    const Vec3 p = ba_.T_world_cam[i].translation();
    ba_.view_covariance[i].bottomRightCorner<3, 3>() += var * p * p.transpose();
  }
  for (std::size_t t = 0; t < ba_.tag_covariance.size(); ++t) {
    if (static_cast<int>(t) == bo_.gauge_tag || ba_.tag_status[t] != Status::kOk) continue;
    const Vec3 p = ba_.T_world_tag[t].translation();
    ba_.tag_covariance[t].bottomRightCorner<3, 3>() += var * p * p.transpose();
  }
  gauge_scale_note_ = "the gauge tag's print scale (sigma 0.5 % of its size) added to every position in its frame";
}

// ---------------------------------------------------------------------------
// Stage 9: outputs.
// ---------------------------------------------------------------------------

// Intrinsics from views that all share one orientation (a parallel grid,
// a camera slid along a rail) are weakly determined: focal length,
// principal point and distortion trade against depth and the layout, and
// the covariance, a local linearisation, understates that (measured on a
// parallel 2 x 3 grid in the tag room: 1.9 % focal error at 2.6 stated
// sigma, poses 1.2 deg with mean d2 26). Flagged, not hidden: the warning,
// empty when the views' orientations spread enough.
std::string one_orientation_warning(const BundleSlots& slots, const BundleResult& ba) {
  double spread = 0;
  int used = 0;
  for (std::size_t a = 0; a < slots.view.size(); ++a) {
    if (slots.view[a] < 0) continue;
    ++used;
    for (std::size_t b = a + 1; b < slots.view.size(); ++b)
      if (slots.view[b] >= 0)
        spread = std::max(spread, rotation_angle_between(ba.T_world_cam[slots.view[a]].linear(),
                                                         ba.T_world_cam[slots.view[b]].linear()));
  }
  constexpr double kMinSpreadDeg = 10.0;
  if (used == 0 || spread * 180.0 / M_PI >= kMinSpreadDeg) return "";
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "intrinsics estimated from %d views that all share one orientation (within %.1f deg, under %.0f): "
                "focal length, principal point and distortion trade against depth, so the stated sigma can "
                "understate the error; add views turned by %.0f deg or more",
                used, spread * 180.0 / M_PI, kMinSpreadDeg, kMinSpreadDeg);
  return buf;
}

// The note of every view whose fit contradicts the noise model (empty:
// consistent), with the evident cause where the marker map is known and a
// second method can name it.
std::vector<std::string> inconsistent_views(const Layout& layout, const Adjustment& adjustment,
                                            const Detections& dets) {
  const std::vector<ViewConsistency> c = adjustment.Consistency();
  std::vector<std::string> out(c.size());
  for (std::size_t v = 0; v < c.size(); ++v) {
    if (c[v].consistent) continue;
    out[v] = c[v].note;
    if (layout.estimated) continue;
    const std::string cause =
        diagnose_inconsistent_view(adjustment.result().camera, dets.views[v].tags, layout.markers);
    if (!cause.empty()) out[v] += "; " + cause;
  }
  return out;
}

// A layout that rests on an IPPE choice made by reprojection error alone is
// not trustworthy unless the other solution's error is clearly out of reach
// of the corner noise: at least kClearRatio times the chosen one's and
// kClearSigmas times the detection's corner sigma as the noise model uses it
// (its class's prior when on the prior, else the estimate; with 4 corners
// P(correct rms > F) = exp(-2 F^2 / sigma^2), 1.5e-8 at 3 sigma; a
// conservative prior makes it stricter). Otherwise the view posed from that tag, and
// every estimated tag it sees (placed through it), or the tag placed from
// it, is ill_conditioned with a note. Per view and per marker: the note,
// empty when not affected.
struct AmbiguousLayout {
  std::vector<std::string> view, tag;
};
AmbiguousLayout ambiguous_layout(const Layout& layout, const Detections& dets, const Adjustment& adjustment) {
  constexpr double kClearRatio = 4, kClearSigmas = 3;
  AmbiguousLayout out;
  out.view.assign(dets.views.size(), "");
  out.tag.assign(layout.markers.size(), "");
  const NoiseModel& noise = adjustment.noise();
  const double common = noise.common_sigma_px(adjustment.result().sigma_px);
  for (const ForcedIppeChoice& f : layout.forced) {
    const TagDetection* det = nullptr;
    for (const TagDetection& d : dets.views[f.view].tags)
      if (!d.mirrored && marker_index(layout.markers, d) == f.marker) det = &d;
    if (!det) continue;
    const int c = NoiseModel::class_of(*det);
    const double sigma = noise.class_sigma(c) * common;
    const double needed = std::max(kClearRatio * f.chosen_rms_px, kClearSigmas * sigma);
    if (f.other_rms_px >= needed) continue;
    char buf[300];
    std::snprintf(buf, sizeof buf,
                  "layout rests on an IPPE choice made by residual alone (tag %d in view %s: rms %.3g px against "
                  "%.3g px for the other solution, under the %.3g px that would decide it)",
                  layout.markers[f.marker].id, dets.views[f.view].view.c_str(), f.chosen_rms_px, f.other_rms_px,
                  needed);
    if (f.posed_view) {
      append_note(out.view[f.view], buf);
      for (const TagDetection& d : dets.views[f.view].tags)
        if (const int m = marker_index(layout.markers, d); m >= 0 && !layout.given[m] && m != f.marker)
          if (out.tag[m].empty()) out.tag[m] = buf;
    } else if (out.tag[f.marker].empty()) {
      out.tag[f.marker] = buf;
    }
  }
  return out;
}

// Why nothing was calibrated (empty when some view was): the command line
// exits 1 with it.
std::string failure_of(const Dataset& ds, const CalibrationReport& r, const BundleResult& ba,
                       const std::vector<std::string>& inconsistency) {
  if (r.views_ok > 0) return "";
  for (std::size_t v = 0; v < inconsistency.size(); ++v)
    if (!inconsistency[v].empty())
      return "no view is consistent with the corner noise model (" + std::to_string(r.views_inconsistent) + " of " +
             std::to_string(r.views) + " inconsistent); view " + ds.views[v].name + ": " + inconsistency[v];
  return "no view calibrated (" + std::to_string(r.detections) + " detections): " +
         (ba.message.empty() ? std::string("no view has a pose") : ba.message);
}

// Everything the writers need (output.h).
CalibrationState calibration_state(const Dataset& ds, const DetectorOptions& detector, const Detections& dets,
                                   const Intrinsics& intrinsics, const Layout& layout, std::vector<ViewPose> poses,
                                   const Facets& facets, const Adjustment& adjustment,
                                   std::vector<std::string>& warnings) {
  const BundleResult& ba = adjustment.result();
  CalibrationState st;
  st.dataset = &ds;
  st.detections = &dets.views;
  st.excluded = &dets.excluded;
  st.detector = detector;
  st.view_notes = facets.view_notes;
  st.facet_notes = facets.notes;
  st.intrinsics_note = intrinsics.note;
  st.layout_note = layout.note;
  st.gauge_tag_id = layout.gauge_tag_id;
  st.layout_estimated = layout.estimated;
  st.tag_given = layout.given;
  st.camera = ba.status != Status::kInsufficient ? ba.camera : intrinsics.camera;
  st.intrinsics_estimated = intrinsics.estimated;
  if (intrinsics.estimated) st.intrinsics_status = ba.status;  // ill_conditioned when the covariance failed
  if (intrinsics.estimated && ba.status != Status::kInsufficient) {
    const std::string warning = one_orientation_warning(adjustment.slots(), ba);
    if (!warning.empty()) {
      st.intrinsics_status = Status::kIllConditioned;
      st.intrinsics_note = st.intrinsics_note.empty() ? warning : st.intrinsics_note + "; " + warning;
      warnings.push_back(warning);
    }
  }
  const AmbiguousLayout ambiguous = ambiguous_layout(layout, dets, adjustment);
  for (std::size_t v = 0; v < poses.size(); ++v)
    if (!ambiguous.view[v].empty()) {
      if (poses[v].status == Status::kOk) poses[v].status = Status::kIllConditioned;
      append_note(poses[v].note, ambiguous.view[v]);
    }
  st.tag_notes = ambiguous.tag;
  st.poses = std::move(poses);
  st.view_slot = adjustment.slots().view;
  st.tag_slot = adjustment.slots().tag;
  st.facet_slot = adjustment.slots().facet;
  st.markers = layout.markers;
  st.bundle = &ba;
  st.noise_model = adjustment.noise().to_json(adjustment.noise().common_sigma_px(ba.sigma_px));
  if (const std::string& prior = adjustment.noise().prior_note(); !prior.empty()) {
    warnings.push_back(prior);
    for (std::size_t v = 0; v < st.view_notes.size(); ++v)
      if (adjustment.slots().view[v] >= 0) append_note(st.view_notes[v], prior);
  }
  if (!adjustment.gauge_scale_note().empty()) append_note(st.layout_note, adjustment.gauge_scale_note());
  st.bundle_options = adjustment.options();
  return st;
}

// calibrate_outputs (calibrate.h).
CalibrateOutputs check_outputs(const CalibrateOptions& options, const Dataset& ds) {
  CalibrateOutputs out;
  out.json = options.output.empty() ? ds.root / "calibration.json" : options.output;
  out.overlays = options.overlay_dir.empty() ? ds.root / "overlay" : options.overlay_dir;
  auto folder_of = [](const fs::path& p) { return p.parent_path().empty() ? fs::path(".") : p.parent_path(); };
  std::error_code ec;
  if (fs::is_directory(out.json, ec))
    throw InputError(out.json.string() + " (-o): is a folder; expected the name of the calibration file to write, e.g. " +
                     (out.json / "calibration.json").string());
  if (!fs::is_directory(folder_of(out.json), ec))
    throw InputError(out.json.string() + " (-o): its folder " + folder_of(out.json).string() +
                     " does not exist; calibrate creates no folders, expected a file in an existing folder");
  if (!options.overlays) return out;
  const std::string which = options.overlay_dir.empty() ? " (the overlay folder)" : " (--overlay)";
  if (fs::exists(out.overlays, ec) && !fs::is_directory(out.overlays, ec))
    throw InputError(out.overlays.string() + which + ": is not a folder; expected the folder of the overlay images");
  if (!fs::exists(out.overlays, ec) && !fs::is_directory(folder_of(out.overlays), ec))
    throw InputError(out.overlays.string() + which + ": its parent folder " + folder_of(out.overlays).string() +
                     " does not exist; expected a folder to create in an existing one");
  return out;
}

// 9. The overlays, then calibration.json. On a failure, an overlay folder
// made here is removed again (calibration.json is written atomically, last).
// times.write (from t0) covers the overlays; calibration.json itself takes milliseconds.
void write_outputs(const CalibrationState& st, const CalibrateOptions& options, const CalibrateOutputs& out,
                   ViewImages& images, Clock::time_point t0, StageTimes& times) {
  std::error_code ec;
  const bool made_overlays = options.overlays && !fs::exists(out.overlays, ec);
  try {
    if (options.overlays) {
      const Clock::time_point t_overlays = Clock::now();
      const double c_overlays = process_cpu_seconds();
      write_overlays(st, out.overlays, options.overlay_residual_gain, options.detector.threads, images);
      times.parts.overlays = seconds_since(t_overlays);
      times.parts.overlays_cpu = process_cpu_seconds() - c_overlays;
    }
    times.write = seconds_since(t0);
    const Clock::time_point t_json = Clock::now();
    write_calibration_json(st, out.json, times);
    times.parts.json = seconds_since(t_json);
  } catch (...) {
    if (made_overlays) fs::remove_all(out.overlays, ec);
    throw;
  }
}

}  // namespace

CalibrateOutputs calibrate_outputs(const CalibrateOptions& options, const Dataset& ds) {
  return check_outputs(options, ds);
}

void CalibrateOptions::Check() const {
  if (!detector.family.empty()) {
    detector.Check();
  } else {
    DetectorOptions d = detector;
    d.family = "tag36h11";  // filled in from the dataset before detection
    d.Check();
  }
  if (!(overlay_residual_gain > 0)) throw InputError("--residual-gain: expected a positive number");
  if (!encoding.empty() && encoding != "srgb" && encoding != "linear" && encoding != "auto")
    throw InputError("--encoding: expected srgb, linear or auto, got \"" + encoding + "\"");
}

std::string CalibrationReport::summary(bool with_warnings) const {
  std::ostringstream os;
  char buf[1024];
  char rms[64] = "undetermined";
  if (std::isfinite(rms_px)) std::snprintf(rms, sizeof rms, "%.4f px", rms_px);
  const std::string inconsistent =
      views_inconsistent > 0 ? ", " + std::to_string(views_inconsistent) + " inconsistent" : std::string();
  std::snprintf(buf, sizeof buf,
                "calibrated %d of %d views (%d detections, %d through mirrors%s), reprojection RMS %s\n"
                "time: load %.2f s, detection %.2f s, PnP %.3f s, intrinsics %.3f s, bundle adjustment %.3f s, "
                "facets %.3f s, write %.2f s, total %.2f s\n",
                views_ok, views, detections, mirrored, inconsistent.c_str(), rms, times.load, times.detection,
                times.pnp, times.intrinsics, times.bundle, times.facets, times.write, times.total());
  os << buf;
  const StageTimes::Parts& p = times.parts;
  std::snprintf(buf, sizeof buf,
                "stages: detection CPU over %d pass(es) of %d decoded images: read %.2f s, AprilTag %.2f s, "
                "refinement %.2f s; "
                "encoding check %.2f s; bundle: %d solves %.3f s, covariance %.3f s, corner refit %.2f s; "
                "write: overlays %.2f s (CPU %.2f s), calibration.json %.3f s; CPU in all %.2f s\n%s%s",
                p.detection_passes, p.images_decoded, p.read_cpu, p.library_cpu, p.refine_cpu, p.encoding_check,
                p.solves, p.solve,
                p.covariance, p.refit, p.overlays, p.overlays_cpu, p.json, p.cpu,
                calibration_json.empty() ? "nothing written" : "wrote ", calibration_json.string().c_str());
  os << buf;
  if (!encoding_note.empty()) os << "\n" << encoding_note;
  if (with_warnings)
    for (const std::string& w : warnings) os << "\nwarning: " << w;
  return os.str();
}

// The stages of docs/calibration.md, in order; truth.json is never read.
CalibrationReport calibrate(const fs::path& folder, const CalibrateOptions& options_in) {
  CalibrateOptions options = options_in;
  options.Check();
  CalibrationReport report;
  const double cpu0 = process_cpu_seconds();
  Clock::time_point t0 = Clock::now();
  Dataset ds = load_dataset(folder);
  if (const std::string w = skip_undecodable_markers(ds); !w.empty()) report.warnings.push_back(w);
  const CalibrateOutputs outputs = check_outputs(options, ds);
  const ImageSize image_size = check_image_sizes(ds);  // every header, once
  if (!options.encoding.empty()) ds.images.encoding = options.encoding;
  const std::string declared_encoding = ds.images.encoding;
  const std::string encoding_source = options.encoding.empty() ? "dataset.json images.encoding" : "--encoding";
  if (declared_encoding == "auto") ds.images.encoding = provisional_encoding(ds);
  if (const std::string w = implausible_size_warning(ds); !w.empty()) report.warnings.push_back(w);
  const DetectorOptions detector = detector_options(options, ds);
  report.times.load = seconds_since(t0);
  report.views = static_cast<int>(ds.views.size());

  t0 = Clock::now();
  // Each image is decoded once: held from detection to its overlay.
  ViewImages images(ds);
  Detections dets = detect(ds, detector, options.quiet, report.times.parts, images);  // 1, 2
  const formats::EncodingReport encoding =
      check_images_encoding(ds, declared_encoding, encoding_source, detector, options.quiet, dets, images,
                            report);  // 2b
  const CameraModel* known_camera = ds.camera && !options.estimate_intrinsics ? &*ds.camera : nullptr;
  dets.boards = detect_view_boards(ds, images, known_camera, options.detector.threads);  // 2c
  if (!options.overlays) images.release_all();
  report.detections = dets.count;
  report.mirrored = dets.mirrored;
  report.times.detection = seconds_since(t0);
  if (dets.boards.found > dets.boards.usable)
    report.warnings.push_back(std::to_string(dets.boards.found - dets.boards.usable) +
                              " board detection(s) left out (calibration.json board_detections: their notes)");
  if (!any_map_tag(dets, ds.markers) && dets.boards.usable == 0) {
    report.failure = ds.boards.empty() ? family_diagnosis(ds, detector, dets, images) : board_failure(ds, dets);
    report.rms_px = std::nan("");
    report.times.parts.images_decoded = images.decodes();
    report.times.parts.cpu = process_cpu_seconds() - cpu0;
    return report;
  }

  t0 = Clock::now();
  const Intrinsics intrinsics = initial_intrinsics(ds, image_size, dets, options.estimate_intrinsics);  // 3
  report.times.intrinsics = seconds_since(t0);

  t0 = Clock::now();
  const Layout layout = initial_layout(ds, intrinsics.camera, dets);                         // 4
  std::vector<ViewPose> poses =
      initial_view_poses(intrinsics.camera, dets, layout.markers, options.detector.threads);  // 5
  const BoardPoses board_poses = initial_board_poses(ds, intrinsics.camera, dets.boards,
                                                     layout.estimated && layout.gauge_tag_id >= 0, poses);  // 5b
  report.times.pnp = seconds_since(t0);

  t0 = Clock::now();
  const Facets facets = initial_facets(ds, intrinsics.camera, layout.markers, dets, poses);  // 6
  report.times.facets = seconds_since(t0);
  if (facets.border_cut > 0)
    report.warnings.push_back(std::to_string(facets.border_cut) +
                              " mirrored detection(s) cut by a facet border (the quad not wholly seen through its "
                              "facet, by the declared layout) excluded from the facet estimation and the bundle "
                              "adjustment");
  if (facets.border_cut_kept > 0)
    report.warnings.push_back(std::to_string(facets.border_cut_kept) +
                              " mirrored detection(s) cut by a facet border kept: without them their facet's plane "
                              "would be poorly determined (the facets' notes)");

  t0 = Clock::now();
  Adjustment adjustment(ds, options, detector, intrinsics, layout, poses, facets, board_poses, dets);  // 7, 8
  adjustment.Run();
  report.times.bundle = seconds_since(t0);
  adjustment.AddTimes(report.times.parts);

  t0 = Clock::now();  // 9
  CalibrationState st =
      calibration_state(ds, detector, dets, intrinsics, layout, poses, facets, adjustment, report.warnings);
  st.inconsistency = inconsistent_views(layout, adjustment, dets);
  st.boards = &dets.boards;
  st.board_poses = &board_poses;
  st.board_slot = adjustment.slots().board;
  st.encoding = encoding;
  st.warnings = report.warnings;
  report.calibration_json = outputs.json;
  write_outputs(st, options, outputs, images, t0, report.times);
  const BundleResult& ba = adjustment.result();
  for (std::size_t v = 0; v < ds.views.size(); ++v) {
    const int slot = adjustment.slots().view[v];
    if (slot < 0 || ba.status == Status::kInsufficient || ba.view_status[slot] == Status::kInsufficient) continue;
    if (st.inconsistency[v].empty())
      ++report.views_ok;
    else
      ++report.views_inconsistent;
  }
  // Zero residual degrees of freedom fit exactly: an RMS of 0 would say nothing.
  report.rms_px = ba.status != Status::kInsufficient && ba.residuals > ba.parameters ? ba.rms_px : std::nan("");
  report.failure = failure_of(ds, report, ba, st.inconsistency);
  report.times.parts.images_decoded = images.decodes();
  report.times.parts.cpu = process_cpu_seconds() - cpu0;
  return report;
}

}  // namespace lfsim::calib
