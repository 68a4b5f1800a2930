// Stage 4 of docs/calibration.md: the marker layout when the map has no
// poses (initialise_layout, pnp.h).
//
// Breadth-first over the bipartite graph of views and tags. A view gets its
// pose from the tags already placed (solve_view, only when unambiguous); a tag
// gets its pose from hypotheses, one set per view that sees it:
//   posed view:   T_world_cam * T_cam_tag(d)                    (1 or 2)
//   unposed view: T_world_k * T_cam_k(c)^-1 * T_cam_tag(d)      (up to 4 per placed tag k)
// The correct hypothesis is the same in every view while the wrong IPPE
// branches move with the viewpoint, so a hypothesis is accepted when more
// views agree with it than with any competitor (or when it comes alone from a
// posed view with a decisive IPPE). The pose is the area-weighted mean of the
// agreeing hypotheses. When nothing can be decided, the least ambiguous view is
// posed with its lower-error solution and the result is flagged.
#include <algorithm>
#include <cmath>
#include <set>

#include "lfsim/calib/pnp.h"
#include "pnp_internal.h"

namespace lfsim::calib {

using namespace pnp_internal;

namespace {

// One direct observation of a map tag, with its IPPE solutions T_cam_tag.
struct Observation {
  int view;
  int marker;
  const TagDetection* det;
  std::vector<Solution> sols;  // T_cam_tag, best first
  bool decisive;
  double area;
};

// The bipartite graph of views and tags: each view's first detection of
// each usable marker.
struct Covisibility {
  std::vector<Observation> obs;
  std::vector<std::vector<int>> obs_of_view, obs_of_marker;  // indices into obs
};

Covisibility observe(const CameraModel& camera, const std::vector<ViewDetections>& views,
                     const std::vector<MarkerInfo>& markers, const PnpOptions& options) {
  Covisibility g;
  g.obs_of_view.resize(views.size());
  g.obs_of_marker.resize(markers.size());
  for (size_t v = 0; v < views.size(); ++v) {
    std::set<int> seen;
    for (const TagDetection& det : views[v].tags) {
      const MarkerInfo* m = usable_marker(det, markers);
      if (!m) continue;
      const int mi = int(m - markers.data());
      if (!seen.insert(mi).second) continue;
      Observation o{int(v), mi, &det, ippe_square(camera, det, m->size), false, quad_area_px(det.corners)};
      if (o.sols.empty()) continue;
      o.decisive = decisive(o.sols, options);
      g.obs_of_view[v].push_back(int(g.obs.size()));
      g.obs_of_marker[mi].push_back(int(g.obs.size()));
      g.obs.push_back(std::move(o));
    }
  }
  return g;
}

// The world frame: the lowest known tag keeps its pose, or else the lowest
// observed tag is the identity (ordered by id, then family).
struct Gauge {
  int lowest_known = -1, lowest_observed = -1;  // marker indices
};

// Fills out.T_world_tag with the known poses and the gauge; lowest_observed
// < 0 when no marker is observed.
Gauge choose_gauge(const std::vector<MarkerInfo>& markers, const Covisibility& g, LayoutInit& out) {
  Gauge gauge;
  for (size_t i = 0; i < markers.size(); ++i) {
    const bool observed = !g.obs_of_marker[i].empty();
    auto lower = [&](int cur) {
      return cur < 0 || markers[i].id < markers[cur].id ||
             (markers[i].id == markers[cur].id && markers[i].family < markers[cur].family);
    };
    if (markers[i].T_world_tag && finite_pose(*markers[i].T_world_tag)) {
      out.T_world_tag[i] = markers[i].T_world_tag;
      if (lower(gauge.lowest_known)) gauge.lowest_known = int(i);
    }
    if (observed && lower(gauge.lowest_observed)) gauge.lowest_observed = int(i);
  }
  if (gauge.lowest_observed < 0) return gauge;
  if (gauge.lowest_known >= 0) {
    out.gauge_tag_id = markers[gauge.lowest_known].id;
  } else {
    out.gauge_tag_id = markers[gauge.lowest_observed].id;
    out.T_world_tag[gauge.lowest_observed] = Rigid3::Identity();
  }
  return gauge;
}

// The search: views and tags placed in rounds, then polished.
class LayoutSearch {
 public:
  LayoutSearch(const CameraModel& camera, const std::vector<ViewDetections>& views,
               const std::vector<MarkerInfo>& markers, const PnpOptions& options, const Covisibility& g,
               LayoutInit& out)
      : camera_(camera), views_(views), markers_(markers), options_(options), g_(g), out_(out),
        T_world_cam_(views.size()) {}

  void Place();
  void Polish(const Gauge& gauge);
  void Finish();

 private:
  // A tag's hypotheses from one view that sees it.
  struct Evidence {
    std::vector<Rigid3> hyp;
    double weight;
    bool from_posed_view;
  };

  std::vector<KnownTag> known_tags_of(int v) const;
  bool agree(const Rigid3& a, const Rigid3& b, double size) const;
  bool PoseViews();
  std::vector<Evidence> evidence_for(size_t mi) const;
  std::optional<Rigid3> consensus(const std::vector<Evidence>& ev, double size) const;
  bool ForceView();
  bool ForceTag();

  const CameraModel& camera_;
  const std::vector<ViewDetections>& views_;
  const std::vector<MarkerInfo>& markers_;
  const PnpOptions& options_;
  const Covisibility& g_;
  LayoutInit& out_;
  std::vector<std::optional<Rigid3>> T_world_cam_;
  int forced_ = 0;
  std::string forced_note_;
};

std::vector<KnownTag> LayoutSearch::known_tags_of(int v) const {
  std::vector<KnownTag> tags;
  for (int oi : g_.obs_of_view[v])
    if (out_.T_world_tag[g_.obs[oi].marker])
      tags.push_back({g_.obs[oi].det, markers_[g_.obs[oi].marker].size, *out_.T_world_tag[g_.obs[oi].marker]});
  return tags;
}

bool LayoutSearch::agree(const Rigid3& a, const Rigid3& b, double size) const {
  return rotation_angle_between(a.linear(), b.linear()) < options_.layout_agree_rad &&
         (a.translation() - b.translation()).norm() < options_.layout_agree_sizes * size;
}

// Views from placed tags (unambiguous poses only).
bool LayoutSearch::PoseViews() {
  bool changed = false;
  for (size_t v = 0; v < views_.size(); ++v) {
    if (T_world_cam_[v]) continue;
    const std::vector<KnownTag> tags = known_tags_of(int(v));
    if (tags.empty()) continue;
    const ViewPose vp = solve_view(camera_, tags, options_);
    if (vp.status == Status::kOk && !vp.ambiguous) {
      T_world_cam_[v] = vp.T_world_cam;
      changed = true;
    }
  }
  return changed;
}

std::vector<LayoutSearch::Evidence> LayoutSearch::evidence_for(size_t mi) const {
  std::vector<Evidence> ev;
  for (int oi : g_.obs_of_marker[mi]) {
    const Observation& o = g_.obs[oi];
    const size_t nd = o.decisive ? 1 : o.sols.size();
    Evidence e{{}, o.area, bool(T_world_cam_[o.view])};
    if (T_world_cam_[o.view]) {
      for (size_t d = 0; d < nd; ++d) e.hyp.push_back(*T_world_cam_[o.view] * o.sols[d].T_cam_obj);
    } else {
      for (int ki : g_.obs_of_view[o.view]) {
        const Observation& k = g_.obs[ki];
        if (ki == oi || !out_.T_world_tag[k.marker]) continue;
        const size_t nc = k.decisive ? 1 : k.sols.size();
        for (size_t c = 0; c < nc; ++c)
          for (size_t d = 0; d < nd; ++d)
            e.hyp.push_back(*out_.T_world_tag[k.marker] * k.sols[c].T_cam_obj.inverse() * o.sols[d].T_cam_obj);
      }
    }
    if (!e.hyp.empty()) ev.push_back(std::move(e));
  }
  return ev;
}

// The hypothesis more views agree with than with any competitor, as the
// weighted mean of the agreeing ones; nullopt when none is accepted.
std::optional<Rigid3> LayoutSearch::consensus(const std::vector<Evidence>& ev, double size) const {
  // Support of a hypothesis: the other views with an agreeing hypothesis.
  // A lone hypothesis from a posed view (decisive IPPE) counts half a view.
  std::vector<std::pair<int, int>> all;  // (evidence, hypothesis)
  for (size_t e = 0; e < ev.size(); ++e)
    for (size_t h = 0; h < ev[e].hyp.size(); ++h) all.push_back({int(e), int(h)});
  std::vector<int> score(all.size(), 0), support(all.size(), 0);
  int best = -1;
  double best_spread = kInf;
  for (size_t a = 0; a < all.size(); ++a) {
    const Evidence& own = ev[all[a].first];
    const Rigid3& H = own.hyp[all[a].second];
    double spread_sum = 0;
    for (size_t e = 0; e < ev.size(); ++e) {
      if (int(e) == all[a].first) continue;
      double nearest = kInf;
      for (const Rigid3& G : ev[e].hyp)
        if (agree(H, G, size)) nearest = std::min(nearest, rotation_angle_between(H.linear(), G.linear()));
      if (std::isfinite(nearest)) {
        ++support[a];
        spread_sum += nearest;
      }
    }
    score[a] = 2 * support[a] + (own.hyp.size() == 1 && own.from_posed_view ? 1 : 0);
    if (best < 0 || score[a] > score[best] || (score[a] == score[best] && spread_sum < best_spread)) {
      best = int(a);
      best_spread = spread_sum;
    }
  }
  const Rigid3 H = ev[all[best].first].hyp[all[best].second];
  int rival = -1;
  for (size_t a = 0; a < all.size(); ++a)
    if (!agree(ev[all[a].first].hyp[all[a].second], H, size)) rival = std::max(rival, score[a]);
  const bool accepted = score[best] > rival && score[best] >= 1;
  if (!accepted) return std::nullopt;
  std::vector<Rigid3> members;
  std::vector<double> weights;
  for (const Evidence& e : ev) {
    const Rigid3* nearest = nullptr;
    double nd = kInf;
    for (const Rigid3& G : e.hyp)
      if (agree(H, G, size)) {
        const double d = rotation_angle_between(H.linear(), G.linear());
        if (d < nd) nd = d, nearest = &G;
      }
    if (nearest) {
      members.push_back(*nearest);
      weights.push_back(e.weight * (e.from_posed_view ? 4.0 : 1.0));
    }
  }
  return mean_pose(members, weights);
}

// Nothing decided: pose the least ambiguous view that sees a placed tag.
bool LayoutSearch::ForceView() {
  int pick = -1;
  double pick_ratio = 0;
  ViewPose pick_pose;
  for (size_t v = 0; v < views_.size(); ++v) {
    if (T_world_cam_[v]) continue;
    const std::vector<KnownTag> tags = known_tags_of(int(v));
    if (tags.empty()) continue;
    const ViewPose vp = solve_view(camera_, tags, options_);
    if (vp.candidates.size() < 2) continue;
    const double ratio = vp.candidates[1].rms_px / std::max(vp.candidates[0].rms_px, 1e-12);
    if (pick < 0 || ratio > pick_ratio) pick = int(v), pick_ratio = ratio, pick_pose = vp;
  }
  if (pick < 0) return false;
  T_world_cam_[pick] = pick_pose.T_world_cam;
  ++forced_;
  const std::vector<KnownTag> tags = known_tags_of(pick);
  int marker = -1;
  for (int oi : g_.obs_of_view[pick])
    if (g_.obs[oi].det == tags.front().det) marker = g_.obs[oi].marker;
  out_.forced.push_back({pick, marker, true, pick_pose.candidates[0].rms_px, pick_pose.candidates[1].rms_px});
  if (forced_note_.empty()) forced_note_ = "view '" + views_[pick].view + "': " + pick_pose.note;
  return true;
}

// Or the tag seen with the largest area in a posed view, lower-error IPPE solution.
bool LayoutSearch::ForceTag() {
  int pick_obs = -1;
  for (size_t oi = 0; oi < g_.obs.size(); ++oi)
    if (!out_.T_world_tag[g_.obs[oi].marker] && T_world_cam_[g_.obs[oi].view] &&
        (pick_obs < 0 || g_.obs[oi].area > g_.obs[pick_obs].area))
      pick_obs = int(oi);
  if (pick_obs < 0) return false;
  const Observation& o = g_.obs[pick_obs];
  out_.T_world_tag[o.marker] = *T_world_cam_[o.view] * o.sols[0].T_cam_obj;
  ++forced_;
  out_.forced.push_back({o.view, o.marker, false, o.sols[0].rms, o.sols.size() > 1 ? o.sols[1].rms : kInf});
  if (forced_note_.empty())
    forced_note_ = "tag " + std::to_string(markers_[o.marker].id) + " seen in one view only (" +
                   views_[o.view].view + "), IPPE ambiguous";
  return true;
}

void LayoutSearch::Place() {
  for (int round = 0; round < int(2 * (views_.size() + markers_.size()) + 4); ++round) {
    bool changed = PoseViews();
    // Tags from hypotheses; each placed tag is evidence for the next.
    for (size_t mi = 0; mi < markers_.size(); ++mi) {
      if (out_.T_world_tag[mi] || g_.obs_of_marker[mi].empty()) continue;
      const std::vector<Evidence> ev = evidence_for(mi);
      if (ev.empty()) continue;
      const std::optional<Rigid3> T_world_tag = consensus(ev, markers_[mi].size);
      if (!T_world_tag) continue;
      out_.T_world_tag[mi] = *T_world_tag;
      changed = true;
    }
    if (changed) continue;
    if (ForceView()) continue;
    if (!ForceTag()) break;
  }
}

// Views from all placed tags, then each estimated tag from all its posed
// views (multi-view LM), twice. The bundle adjustment follows.
void LayoutSearch::Polish(const Gauge& gauge) {
  for (int pass = 0; pass < 2; ++pass) {
    for (size_t v = 0; v < views_.size(); ++v) {
      const std::vector<KnownTag> tags = known_tags_of(int(v));
      if (tags.empty()) continue;
      const ViewPose vp = solve_view(camera_, tags, options_);
      if (vp.status == Status::kOk && !vp.ambiguous) {
        T_world_cam_[v] = vp.T_world_cam;
      } else if (T_world_cam_[v] && vp.candidates.size() == 2) {
        // Stay on the branch chosen before.
        const int c = rotation_angle_between(vp.candidates[0].T_world_cam.linear(), T_world_cam_[v]->linear()) <=
                              rotation_angle_between(vp.candidates[1].T_world_cam.linear(), T_world_cam_[v]->linear())
                          ? 0
                          : 1;
        T_world_cam_[v] = vp.candidates[c].T_world_cam;
      }
    }
    for (size_t mi = 0; mi < markers_.size(); ++mi) {
      if (!out_.T_world_tag[mi] || (markers_[mi].T_world_tag && finite_pose(*markers_[mi].T_world_tag))) continue;
      if (int(mi) == gauge.lowest_observed && gauge.lowest_known < 0) continue;  // the gauge
      std::vector<PosedCorners> seen;
      for (int oi : g_.obs_of_marker[mi])
        if (T_world_cam_[g_.obs[oi].view]) seen.push_back({T_world_cam_[g_.obs[oi].view]->inverse(), g_.obs[oi].det});
      if (!seen.empty()) out_.T_world_tag[mi] = refine_tag(camera_, seen, markers_[mi].size, *out_.T_world_tag[mi]);
    }
  }
}

// Status and note: forced placements and tags not connected to the gauge.
void LayoutSearch::Finish() {
  int unplaced = 0;
  for (size_t i = 0; i < markers_.size(); ++i)
    if (!out_.T_world_tag[i] && !g_.obs_of_marker[i].empty()) ++unplaced;
  out_.status = Status::kOk;
  if (forced_ > 0) {
    out_.status = Status::kIllConditioned;
    out_.note = std::to_string(forced_) +
                " view(s) or tag(s) placed from one ambiguous IPPE pair, lower-error solution (first: " +
                forced_note_ + ")";
  }
  if (unplaced > 0) {
    out_.status = Status::kIllConditioned;
    out_.note += (out_.note.empty() ? "" : "; ") + std::to_string(unplaced) +
                 " observed tag(s) not connected to the gauge through co-visibility";
  }
}

}  // namespace

LayoutInit initialise_layout(const CameraModel& camera, const std::vector<ViewDetections>& views,
                             const std::vector<MarkerInfo>& markers) {
  return initialise_layout(camera, views, markers, PnpOptions{});
}

LayoutInit initialise_layout(const CameraModel& camera, const std::vector<ViewDetections>& views,
                             const std::vector<MarkerInfo>& markers, const PnpOptions& options) {
  options.Check();
  LayoutInit out;
  out.T_world_tag.assign(markers.size(), std::nullopt);
  const Covisibility g = observe(camera, views, markers, options);
  const Gauge gauge = choose_gauge(markers, g, out);
  if (gauge.lowest_observed < 0) {
    out.note = "no direct detection of a marker of the map";
    return out;
  }
  LayoutSearch search(camera, views, markers, options, g, out);
  search.Place();
  search.Polish(gauge);
  search.Finish();
  return out;
}

}  // namespace lfsim::calib
