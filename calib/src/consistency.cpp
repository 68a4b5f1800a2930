// Per-view consistency of the fit with the noise model (consistency.h).
#include "lfsim/calib/internal/consistency.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "lfsim/calib/pnp.h"

namespace lfsim::calib {

ViewConsistency check_view_consistency(const std::vector<DetectionResidual>& residuals, const NoiseModel& noise,
                                       double sigma_px, const ConsistencyOptions& o) {
  ViewConsistency out;
  double sum_sq = 0, sigma_sum = 0;
  for (const DetectionResidual& x : residuals) {
    const TagDetection& d = *x.detection;
    const double estimated = noise.class_sigma(NoiseModel::class_of(d)) * sigma_px;
    const double sigma = d.refined ? std::clamp(estimated, o.refined_sigma_floor_px, o.refined_sigma_cap_px)
                                   : std::clamp(estimated, o.library_sigma_floor_px, o.library_sigma_cap_px);
    out.chi2 += noise.whitened_sq(d, x.r) / (sigma * sigma);
    sum_sq += x.r.squaredNorm();
    sigma_sum += 4 * sigma;
    out.corners += 4;
  }
  out.dof = 2 * out.corners - 6;
  if (out.dof <= 0) return out;
  out.checked = true;
  const double ratio = out.chi2 / out.dof;
  if (!(ratio > o.max_chi2_per_dof) && std::isfinite(ratio)) return out;
  out.consistent = false;
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "residuals contradict the corner noise model: chi2/dof = %.4g over %d corners (limit %g), "
                "reprojection RMS %.3g px against a corner sigma of %.3g px",
                ratio, out.corners, o.max_chi2_per_dof, std::sqrt(sum_sq / out.corners), sigma_sum / out.corners);
  out.note = buf;
  return out;
}

namespace {

// Corner k of each detection renumbered as corner perm(k): s < 4 a cyclic
// shift by s (the tag frame turned by s x 90 deg about its z axis), s >= 4
// the reversed order (the frame flipped, z reversed).
int permuted(int k, int s) { return s < 4 ? (k + s) % 4 : (s - k) % 4; }

std::vector<TagDetection> renumbered(std::vector<TagDetection> tags, int s) {
  for (TagDetection& d : tags) {
    const TagDetection o = d;
    for (int k = 0; k < 4; ++k) {
      d.corners[permuted(k, s)] = o.corners[k];
      d.corners_library[permuted(k, s)] = o.corners_library[k];
    }
  }
  return tags;
}

std::string frame_description(int s) {
  if (s < 4) return "the tag frame turned by " + std::to_string(90 * s) + " deg about its z axis";
  return "the tag frame flipped (z reversed: front and back exchanged)";
}

}  // namespace

std::string diagnose_inconsistent_view(const CameraModel& camera, const std::vector<TagDetection>& detections,
                                       const std::vector<MarkerInfo>& markers) {
  std::vector<TagDetection> direct;
  for (const TagDetection& d : detections)
    if (!d.mirrored && !d.rejected) direct.push_back(d);
  const ViewPose base = estimate_view_pose(camera, direct, markers);
  if (base.status == Status::kInsufficient || base.tags < 2 || !(base.rms_px > 0)) return "";
  constexpr double kGain = 10;  // a hypothesis must lower the RMS this many times
  char buf[500];
  // Scale: sizes entered in another unit than metres, every size or only
  // those of a metre or more (a map that mixes units).
  const struct {
    double factor;
    const char* unit;
    const char* abbreviation;
    double from_m;  // sizes of at least this many metres are scaled
  } units[] = {{1e-3, "millimetres", "mm", 0}, {1e-2, "centimetres", "cm", 0}, {1e-3, "millimetres", "mm", 1}};
  for (const auto& u : units) {
    std::vector<MarkerInfo> scaled = markers;
    int k = -1;  // the first scaled tag this view sees
    for (std::size_t i = 0; i < scaled.size(); ++i) {
      if (scaled[i].size < u.from_m) continue;
      scaled[i].size *= u.factor;
      for (const TagDetection& d : direct)
        if (k < 0 && d.id == markers[i].id && d.family == markers[i].family) k = static_cast<int>(i);
    }
    if (k < 0) continue;
    const ViewPose p = estimate_view_pose(camera, direct, scaled);
    if (p.status == Status::kInsufficient || !(p.rms_px * kGain < base.rms_px)) continue;
    std::snprintf(buf, sizeof buf,
                  "sizes in %s? with %s divided by %g this view's PnP RMS falls from %.3g px to %.3g px "
                  "(dataset.json markers.tags[%d].size = %g looks like %s; sizes are in metres)",
                  u.unit, u.from_m > 0 ? "the sizes of 1 m or more" : "every tag size", 1 / u.factor, base.rms_px,
                  p.rms_px, k, markers[k].size, u.abbreviation);
    return buf;
  }
  // Tag frame axes: every tag's corners renumbered by one symmetry of the square.
  int best = -1;
  double best_rms = base.rms_px / kGain;
  for (int s = 1; s < 8; ++s) {
    const ViewPose p = estimate_view_pose(camera, renumbered(direct, s), markers);
    if (p.status != Status::kInsufficient && p.rms_px < best_rms) best = s, best_rms = p.rms_px;
  }
  if (best < 0) return "";
  std::snprintf(buf, sizeof buf,
                "tag frame axes? with every tag's corner k taken as corner %s (%s) this view's PnP RMS falls "
                "from %.3g px to %.3g px: check the T_world_tag axes against docs/conventions.md",
                best < 4 ? ("(k + " + std::to_string(best) + ") mod 4").c_str()
                         : ("(" + std::to_string(best - 4) + " - k) mod 4").c_str(),
                frame_description(best).c_str(), base.rms_px, best_rms);
  return buf;
}

}  // namespace lfsim::calib
