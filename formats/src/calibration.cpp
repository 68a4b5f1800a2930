// calibration.json reader and writer (calibration.h).
#include "lfsim/formats/calibration.h"

#include <cmath>
#include <limits>

#include "json_reader.h"
#include "lfsim/core/error.h"

namespace lfsim::formats {

namespace fs = std::filesystem;
using detail::JsonReader;
using detail::matrix_json;
using detail::number_or_null;

namespace {

constexpr const char* kCameraOrder[9] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"};
constexpr const char* kPoseConvention =
    "delta = (omega rad, v m), world frame: R_true = Exp(omega) R_est, c_true = c_est + v";

}  // namespace

const char* status_name(Status s) {
  switch (s) {
    case Status::kOk: return "ok";
    case Status::kIllConditioned: return "ill_conditioned";
    case Status::kInsufficient: return "insufficient";
    case Status::kInconsistent: return "inconsistent";
  }
  return "insufficient";
}

std::optional<Status> status_from_name(const std::string& name) {
  for (Status s : {Status::kOk, Status::kIllConditioned, Status::kInsufficient, Status::kInconsistent})
    if (name == status_name(s)) return s;
  return std::nullopt;
}

// ---------------------------------------------------------------------------
// Writer

namespace {

// The null rule for one entity: every value goes through here; what is not
// finite is written as null and named, and finish() turns the names into the
// status and the note.
class NullRule {
 public:
  template <typename Derived>
  Json matrix(const Eigen::MatrixBase<Derived>& m, const char* key) {
    if (m.allFinite()) return matrix_json(m);
    bad_.push_back(key);
    return nullptr;
  }
  Json number(double x, const char* key) {
    if (std::isfinite(x)) return x;
    bad_.push_back(key);
    return nullptr;
  }
  Json vec3(const Vec3& v, const char* key) {
    if (v.allFinite()) return detail::to_json(v);
    bad_.push_back(key);
    return nullptr;
  }
  Json pose(const Rigid3& T, const char* key) {
    if (T.matrix().allFinite()) return lfsim::to_json(Mat4(T.matrix()));
    bad_.push_back(key);
    return nullptr;
  }
  // An ok status becomes ill_conditioned; the note says what was not finite.
  void finish(Json& j, Status status, const std::string& note, const char* status_text = nullptr) {
    std::string n = note;
    if (!bad_.empty()) {
      if (status == Status::kOk) status = Status::kIllConditioned, status_text = nullptr;
      std::string list;
      for (const std::string& b : bad_) list += (list.empty() ? "" : ", ") + b;
      n += (n.empty() ? "" : "; ") + ("not finite, written as null: " + list);
    }
    j["status"] = status_text ? status_text : status_name(status);
    if (!n.empty()) j["note"] = n;
  }
  bool clean() const { return bad_.empty(); }

 private:
  std::vector<std::string> bad_;
};

Json camera_json(const CameraEstimate& c) {
  NullRule rule;
  Json cam = lfsim::to_json(c.model);
  for (const char* k : {"fx", "fy", "cx", "cy"}) cam[k] = rule.number(cam[k].get<double>(), k);
  for (int i = 0; i < 5; ++i) cam["dist"][i] = rule.number(c.model.dist[i], "dist");
  cam["estimated"] = c.estimated;
  if (c.covariance) {
    cam["covariance"] = rule.matrix(*c.covariance, "covariance");
    cam["covariance_order"] = Json::array();
    for (const char* k : kCameraOrder) cam["covariance_order"].push_back(k);
  }
  if (c.sigma) {
    Json sig;
    for (int i = 0; i < 9; ++i) sig[kCameraOrder[i]] = rule.number((*c.sigma)[i], "sigma");
    cam["sigma"] = sig;
  }
  if (c.status) {
    rule.finish(cam, *c.status, c.note);
  } else {
    // Given intrinsics carry no status.
    if (!c.note.empty()) cam["note"] = c.note;
  }
  return cam;
}

Json view_json(const ViewEstimate& v) {
  NullRule rule;
  Json jv{{"name", v.name}};
  if (v.T_world_cam) {
    jv["T_world_cam"] = rule.pose(*v.T_world_cam, "T_world_cam");
    jv["covariance"] = v.covariance ? rule.matrix(*v.covariance, "covariance") : Json(nullptr);
    jv["covariance_convention"] = kPoseConvention;
    jv["sigma_rotation_deg"] = v.sigma_rotation_deg ? rule.number(*v.sigma_rotation_deg, "sigma_rotation_deg") : Json();
    jv["sigma_position_mm"] = v.sigma_position_mm ? rule.number(*v.sigma_position_mm, "sigma_position_mm") : Json();
    jv["rms_px"] = v.rms_px ? rule.number(*v.rms_px, "rms_px") : Json();
  } else {
    jv["T_world_cam"] = nullptr;
    jv["covariance"] = nullptr;
  }
  jv["tags_used"] = v.tags_used;
  if (v.ippe_ambiguous) jv["ippe_ambiguous"] = true;
  rule.finish(jv, v.status, v.note);
  return jv;
}

Json tag_json(const TagEstimate& t) {
  NullRule rule;
  Json jt{{"id", t.id}, {"family", t.family}, {"size", t.size}};
  jt["T_world_tag"] = t.T_world_tag ? rule.pose(*t.T_world_tag, "T_world_tag") : Json(nullptr);
  if (t.covariance) jt["covariance"] = rule.matrix(*t.covariance, "covariance");
  rule.finish(jt, t.status, t.note, t.gauge ? "gauge" : nullptr);
  return jt;
}

Json board_json(const BoardEstimate& b) {
  NullRule rule;
  Json jb{{"name", b.name}, {"type", b.type}};
  jb["T_world_board"] = b.T_world_board ? rule.pose(*b.T_world_board, "T_world_board") : Json(nullptr);
  jb["covariance"] = b.covariance ? rule.matrix(*b.covariance, "covariance") : Json(nullptr);
  rule.finish(jb, b.status, b.note, b.gauge ? "gauge" : nullptr);
  if (!jb.contains("note")) jb["note"] = "";
  return jb;
}

Json board_detection_json(const BoardDetection& d) {
  Json c = Json::array(), rp = Json::array();
  for (const Vec2& q : d.corners_px) c.push_back(detail::to_json(q));
  for (const std::optional<Vec2>& q : d.reprojected_px) rp.push_back(q ? detail::to_json(*q) : Json(nullptr));
  return Json{{"view", d.view},     {"board", d.board},         {"markers", d.markers},
              {"ids", d.ids},       {"corners_px", c},          {"reprojected_px", rp},
              {"used", d.used},     {"note", d.note}};
}

Json facet_json(const FacetEstimate& f) {
  NullRule rule;
  Json jf{{"id", f.id}};
  if (f.plane) {
    jf["n"] = rule.vec3(f.plane->n, "n");
    jf["d"] = rule.number(f.plane->d, "d");
    jf["covariance_order"] = Json::array({"nx", "ny", "nz", "d"});
    if (f.covariance) jf["covariance"] = rule.matrix(*f.covariance, "covariance");
    if (f.sigma_normal_deg) jf["sigma_normal_deg"] = rule.number(*f.sigma_normal_deg, "sigma_normal_deg");
    if (f.sigma_offset_mm) jf["sigma_offset_mm"] = rule.number(*f.sigma_offset_mm, "sigma_offset_mm");
  } else {
    jf["n"] = nullptr;
    jf["d"] = nullptr;
  }
  rule.finish(jf, f.status, f.note);
  return jf;
}

Json detection_json(const Detection& d) {
  Json c = Json::array(), cl = Json::array(), rp = Json::array();
  for (int k = 0; k < 4; ++k) {
    c.push_back(detail::to_json(d.corners_px[k]));
    cl.push_back(detail::to_json(d.library_corners_px[k]));
    rp.push_back(d.reprojected_px[k] ? detail::to_json(*d.reprojected_px[k]) : Json(nullptr));
  }
  Json j{{"view", d.view},
          {"tag", d.tag},
          {"family", d.family},
          {"mirrored", d.mirrored},
          {"facet", d.facet >= 0 ? Json(d.facet) : Json(nullptr)},
          {"corners_px", c},
          {"library_corners_px", cl},
          {"reprojected_px", rp},
          {"refined", d.refined},
          {"hamming", d.hamming},
          {"decision_margin", d.decision_margin},
          {"used", d.used},
          {"rejected_as_outlier", d.rejected_as_outlier}};
  if (!d.refined && !d.refine_note.empty()) j["refine_note"] = d.refine_note;
  return j;
}

Json solver_json(const SolverReport& s) {
  Json noise = Json::array();
  for (const NoiseClass& c : s.noise_model)
    noise.push_back({{"corners", c.corners},
                     {"shortest_side_px_from", c.shortest_side_px_from},
                     {"shortest_side_px_to", c.shortest_side_px_to ? Json(*c.shortest_side_px_to) : Json(nullptr)},
                     {"detections", c.detections},
                     {"sigma_px", c.sigma_px ? number_or_null(*c.sigma_px) : Json(nullptr)}});
  return Json{{"status", status_name(s.status)},
              {"message", s.message},
              {"rms_px", number_or_null(s.rms_px)},
              {"sigma_px", number_or_null(s.sigma_px)},
              {"iterations", s.iterations},
              {"residuals", s.residuals},
              {"parameters", s.parameters},
              {"loss", s.loss},
              {"loss_scale_px", s.loss_scale_px},
              {"derivatives", s.derivatives},
              {"noise_model", noise},
              {"estimated", {{"intrinsics", s.estimated_intrinsics},
                             {"tags", s.estimated_tags},
                             {"facets", s.estimated_facets}}}};
}

}  // namespace

Json to_json(const Calibration& c) {
  Json j;
  j["format"] = "lfsim-calibration";
  j["version"] = 1;
  j["camera"] = camera_json(c.camera);
  if (c.gauge.type == "tag")
    j["gauge"] = {{"type", c.gauge.type}, {"tag", c.gauge.tag}, {"note", c.gauge.note}};
  else if (c.gauge.type == "board")
    j["gauge"] = {{"type", c.gauge.type}, {"board", c.gauge.board}, {"note", c.gauge.note}};
  else
    j["gauge"] = {{"type", c.gauge.type}, {"note", c.gauge.note}};
  j["views"] = Json::array();
  for (const ViewEstimate& v : c.views) j["views"].push_back(view_json(v));
  if (!c.tags.empty()) {
    j["tags"] = Json::array();
    for (const TagEstimate& t : c.tags) j["tags"].push_back(tag_json(t));
  }
  if (!c.facets.empty()) {
    j["facets"] = Json::array();
    for (const FacetEstimate& f : c.facets) j["facets"].push_back(facet_json(f));
  }
  j["detections"] = Json::array();
  for (const Detection& d : c.detections) j["detections"].push_back(detection_json(d));
  if (!c.boards.empty()) {
    j["boards"] = Json::array();
    for (const BoardEstimate& b : c.boards) j["boards"].push_back(board_json(b));
    j["board_detections"] = Json::array();
    for (const BoardDetection& d : c.board_detections) j["board_detections"].push_back(board_detection_json(d));
  }
  j["solver"] = solver_json(c.solver);
  const DetectorSettings& d = c.detector;
  j["detector"] = {{"family", d.family},           {"decimate", d.decimate}, {"sigma", d.sigma},
                   {"max_hamming", d.max_hamming}, {"mirrored", d.mirrored}, {"refine", d.refine}};
  const CalibrationTimes& t = c.times;
  j["times_s"] = {{"load", t.load},         {"detection", t.detection},
                  {"pnp", t.pnp},           {"intrinsics", t.intrinsics},
                  {"bundle_adjustment", t.bundle_adjustment}, {"facets", t.facets},
                  {"write", t.write}};
  if (c.images) {
    const EncodingReport& e = *c.images;
    Json bias = Json::object();
    for (const auto& [curve, b] : e.edge_bias_px) bias[curve] = number_or_null(b);
    j["images"] = {{"encoding_declared", e.declared},
                   {"encoding_used", e.used},
                   {"encoding_likely", e.likely.empty() ? Json(nullptr) : Json(e.likely)},
                   {"contradicted", e.contradicted},
                   {"tags_measured", e.tags},
                   {"edge_bias_px", bias},
                   {"note", e.note}};
  }
  j["warnings"] = c.warnings;
  return j;
}

void write_calibration(const fs::path& file, const Calibration& c) {
  fs::create_directories(file.parent_path().empty() ? fs::path(".") : file.parent_path());
  write_json_file_atomic(file, to_json(c));
}

// ---------------------------------------------------------------------------
// Reader

namespace {

Status read_status(const JsonReader& r, const Json& j, const std::string& p) {
  const std::string s = r.string_at(j, p, "status");
  const std::optional<Status> st = status_from_name(s);
  if (!st) r.fail(JsonReader::at_key(p, "status"), "\"ok\", \"ill_conditioned\", \"insufficient\" or \"inconsistent\"");
  return *st;
}

std::string optional_string(const JsonReader& r, const Json& j, const std::string& p, const std::string& key) {
  const Json* v = r.find(j, p, key);
  return v ? r.string(*v, JsonReader::at_key(p, key)) : std::string();
}

// A number or null (null: not finite when written).
double number_or_nan(const JsonReader& r, const Json& j, const std::string& p) {
  return j.is_null() ? std::numeric_limits<double>::quiet_NaN() : r.number(j, p);
}

// A stated covariance must be one: symmetric, variances not negative, no
// correlation beyond +-1 (a necessary condition of positive
// semi-definiteness). A zero variance claims an exact estimate, which the
// null rule forbids (undetermined is written as null), except for a
// coefficient held fixed, whose whole row and column are zero: the camera's
// coefficients not estimated, a facet's, and a tag's (the gauge tag, or the
// marker map's given poses, are all zero). A view's pose is never held.
enum class Held { kNone, kSome, kAll };

Eigen::MatrixXd read_covariance(const JsonReader& r, const Json& j, const std::string& p, int n, Held held) {
  const Eigen::MatrixXd c = r.square(j, p, n);
  const double scale = c.cwiseAbs().maxCoeff();
  auto at = [&](int i, int k) { return JsonReader::at_index(JsonReader::at_index(p, i), k); };
  int held_rows = 0;
  for (int i = 0; i < n; ++i) {
    if (!(c(i, i) >= 0)) r.fail(at(i, i), "a variance >= 0, got " + std::to_string(c(i, i)));
    if (c(i, i) == 0) {
      if (held == Held::kNone)
        r.fail(at(i, i), "a variance > 0 (an undetermined covariance is written as null)");
      if (!c.row(i).isZero(0) || !c.col(i).isZero(0))
        r.fail(at(i, i), "a variance > 0, or 0 with its whole row and column 0 (a coefficient held fixed)");
      ++held_rows;
    }
    for (int k = 0; k < i; ++k) {
      if (std::abs(c(i, k) - c(k, i)) > 1e-9 * scale)
        r.fail(at(i, k), "a symmetric matrix (" + at(k, i) + " differs)");
      if (std::abs(c(i, k)) > std::sqrt(c(i, i) * c(k, k)) * (1 + 1e-9))
        r.fail(at(i, k), "a covariance: |c_ik| <= sqrt(c_ii c_kk) (a correlation beyond +-1 is impossible)");
    }
  }
  if (held_rows == n && held != Held::kAll)
    r.fail(p, "a covariance that is not all zero (an estimate with no uncertainty at all; an undetermined "
              "covariance is written as null)");
  return c;
}

CameraEstimate read_camera(const JsonReader& r, const Json& j) {
  const std::string p = "camera";
  CameraEstimate c;
  c.model = r.camera(j, p);
  c.estimated = r.boolean_at(j, p, "estimated");
  if (r.find(j, p, "status")) c.status = read_status(r, j, p);
  if (const Json* cov = r.find_value(j, p, "covariance")) c.covariance = read_covariance(r, *cov, p + ".covariance", 9, Held::kSome);
  if (const Json* s = r.find(j, p, "sigma")) {
    std::array<double, 9> sig{};
    for (int i = 0; i < 9; ++i)
      sig[i] = number_or_nan(r, r.at(*s, p + ".sigma", kCameraOrder[i]), p + ".sigma." + kCameraOrder[i]);
    c.sigma = sig;
  }
  c.note = optional_string(r, j, p, "note");
  return c;
}

Gauge read_gauge(const JsonReader& r, const Json& j) {
  Gauge g;
  g.type = r.string_at(j, "gauge", "type");
  if (g.type != "tag" && g.type != "marker_map" && g.type != "board")
    r.fail("gauge.type", "\"tag\", \"marker_map\" or \"board\"");
  if (g.type == "tag") g.tag = r.integer_at(j, "gauge", "tag", 0, 1 << 20);
  if (g.type == "board") g.board = r.string_at(j, "gauge", "board");  // a listed board: checked by the caller
  g.note = optional_string(r, j, "gauge", "note");
  return g;
}

ViewEstimate read_view(const JsonReader& r, const Json& j, const std::string& p) {
  ViewEstimate v;
  v.name = r.string_at(j, p, "name");
  if (const Json* T = r.find_value(j, p, "T_world_cam")) v.T_world_cam = r.pose(*T, p + ".T_world_cam");
  if (const Json* c = r.find_value(j, p, "covariance")) v.covariance = read_covariance(r, *c, p + ".covariance", 6, Held::kNone);
  v.sigma_rotation_deg = r.optional_number(j, p, "sigma_rotation_deg");
  v.sigma_position_mm = r.optional_number(j, p, "sigma_position_mm");
  v.rms_px = r.optional_number(j, p, "rms_px");
  v.status = read_status(r, j, p);
  v.tags_used = r.integer_at(j, p, "tags_used", 0, 1 << 20);
  if (const Json* a = r.find(j, p, "ippe_ambiguous")) v.ippe_ambiguous = r.boolean(*a, p + ".ippe_ambiguous");
  v.note = optional_string(r, j, p, "note");
  return v;
}

// A tag's or board's "status": "gauge" (the object fixes the world frame;
// its status is then ok) or one of read_status's names.
Status read_status_or_gauge(const JsonReader& r, const Json& j, const std::string& p, bool* gauge) {
  *gauge = r.string_at(j, p, "status") == "gauge";
  return *gauge ? Status::kOk : read_status(r, j, p);
}

TagEstimate read_tag(const JsonReader& r, const Json& j, const std::string& p) {
  TagEstimate t;
  t.id = r.integer_at(j, p, "id", 0, 1 << 20);
  t.family = r.string_at(j, p, "family");
  t.size = r.number_at(j, p, "size");
  if (const Json* T = r.find_value(j, p, "T_world_tag")) t.T_world_tag = r.pose(*T, p + ".T_world_tag");
  if (const Json* c = r.find_value(j, p, "covariance")) t.covariance = read_covariance(r, *c, p + ".covariance", 6, Held::kAll);
  t.status = read_status_or_gauge(r, j, p, &t.gauge);
  t.note = optional_string(r, j, p, "note");
  return t;
}

BoardEstimate read_board(const JsonReader& r, const Json& j, const std::string& p) {
  BoardEstimate b;
  b.name = r.string_at(j, p, "name");
  if (b.name.empty()) r.fail(JsonReader::at_key(p, "name"), "a board name, got \"\"");
  b.type = r.string_at(j, p, "type");
  if (const Json* T = r.find_value(j, p, "T_world_board")) b.T_world_board = r.pose(*T, p + ".T_world_board");
  if (const Json* c = r.find_value(j, p, "covariance")) b.covariance = read_covariance(r, *c, p + ".covariance", 6, Held::kAll);
  b.status = read_status_or_gauge(r, j, p, &b.gauge);
  b.note = optional_string(r, j, p, "note");
  return b;
}

BoardDetection read_board_detection(const JsonReader& r, const Json& j, const std::string& p) {
  BoardDetection d;
  d.view = r.string_at(j, p, "view");
  d.board = r.string_at(j, p, "board");
  d.markers = r.integer_at(j, p, "markers", 0, 1 << 20);
  // ids first: the other per-corner arrays must have as many entries.
  const Json& ids = r.array(r.at(j, p, "ids"), JsonReader::at_key(p, "ids"));
  for (std::size_t i = 0; i < ids.size(); ++i)
    d.ids.push_back(r.integer(ids[i], JsonReader::at_index(JsonReader::at_key(p, "ids"), i), 0, 1 << 20));
  auto per_id = [&](const std::string& key, auto&& read) {
    const std::string kp = JsonReader::at_key(p, key);
    const Json& a = r.array(r.at(j, p, key), kp);
    if (a.size() != d.ids.size())
      r.fail(kp, "one entry per id (" + std::to_string(d.ids.size()) + "), got " + std::to_string(a.size()));
    for (std::size_t i = 0; i < a.size(); ++i) read(a[i], JsonReader::at_index(kp, i));
  };
  per_id("corners_px", [&](const Json& q, const std::string& qp) { d.corners_px.push_back(r.vec2(q, qp)); });
  per_id("reprojected_px", [&](const Json& q, const std::string& qp) {
    d.reprojected_px.push_back(q.is_null() ? std::nullopt : std::optional<Vec2>(r.vec2(q, qp)));
  });
  per_id("used", [&](const Json& q, const std::string& qp) { d.used.push_back(r.boolean(q, qp)); });
  d.note = optional_string(r, j, p, "note");
  return d;
}

// Board names are unique; detections and a "board" gauge name a listed board.
void check_board_names(const JsonReader& r, const Calibration& c) {
  auto listed = [&](const std::string& name, std::size_t end) {
    for (std::size_t b = 0; b < end; ++b)
      if (c.boards[b].name == name) return true;
    return false;
  };
  for (std::size_t b = 0; b < c.boards.size(); ++b)
    if (listed(c.boards[b].name, b))
      r.fail(JsonReader::at_key(JsonReader::at_index("boards", b), "name"),
             "a name not already listed, got \"" + c.boards[b].name + "\" twice");
  for (std::size_t i = 0; i < c.board_detections.size(); ++i)
    if (!listed(c.board_detections[i].board, c.boards.size()))
      r.fail(JsonReader::at_key(JsonReader::at_index("board_detections", i), "board"),
             "the name of a board in \"boards\", got \"" + c.board_detections[i].board + "\"");
  if (c.gauge.type == "board" && !listed(c.gauge.board, c.boards.size()))
    r.fail("gauge.board", "the name of a board in \"boards\", got \"" + c.gauge.board + "\"");
}

FacetEstimate read_facet(const JsonReader& r, const Json& j, const std::string& p) {
  FacetEstimate f;
  f.id = r.integer_at(j, p, "id", 0, 1 << 20);
  if (const Json* n = r.find_value(j, p, "n")) f.plane = Plane{r.vec3(*n, p + ".n"), r.number_at(j, p, "d")};
  if (const Json* c = r.find_value(j, p, "covariance")) f.covariance = read_covariance(r, *c, p + ".covariance", 4, Held::kSome);
  f.sigma_normal_deg = r.optional_number(j, p, "sigma_normal_deg");
  f.sigma_offset_mm = r.optional_number(j, p, "sigma_offset_mm");
  f.status = read_status(r, j, p);
  f.note = optional_string(r, j, p, "note");
  return f;
}

Detection read_detection(const JsonReader& r, const Json& j, const std::string& p) {
  Detection d;
  d.view = r.string_at(j, p, "view");
  d.tag = r.integer_at(j, p, "tag", 0, 1 << 20);
  d.family = r.string_at(j, p, "family");
  d.mirrored = r.boolean_at(j, p, "mirrored");
  if (const Json* f = r.find_value(j, p, "facet")) d.facet = r.integer(*f, p + ".facet", 0, 1 << 20);
  auto four = [&](const std::string& key, bool nullable, auto&& set) {
    const Json& a = r.at(j, p, key);
    const std::string kp = JsonReader::at_key(p, key);
    if (!a.is_array() || a.size() != 4) r.fail(kp, "four [x, y] corners");
    for (int k = 0; k < 4; ++k)
      if (!(nullable && a[k].is_null())) set(k, r.vec2(a[k], JsonReader::at_index(kp, k)));
  };
  four("corners_px", false, [&](int k, const Vec2& q) { d.corners_px[k] = q; });
  four("library_corners_px", false, [&](int k, const Vec2& q) { d.library_corners_px[k] = q; });
  four("reprojected_px", true, [&](int k, const Vec2& q) { d.reprojected_px[k] = q; });
  d.refined = r.boolean_at(j, p, "refined");
  d.refine_note = optional_string(r, j, p, "refine_note");
  d.hamming = r.integer_at(j, p, "hamming", 0, 64);
  d.decision_margin = r.number_at(j, p, "decision_margin");
  d.used = r.boolean_at(j, p, "used");
  d.rejected_as_outlier = r.boolean_at(j, p, "rejected_as_outlier");
  return d;
}

SolverReport read_solver(const JsonReader& r, const Json& j) {
  const std::string p = "solver";
  SolverReport s;
  s.status = read_status(r, j, p);
  s.message = r.string_at(j, p, "message");
  s.rms_px = number_or_nan(r, r.at(j, p, "rms_px"), p + ".rms_px");
  s.sigma_px = number_or_nan(r, r.at(j, p, "sigma_px"), p + ".sigma_px");
  s.iterations = r.integer_at(j, p, "iterations", 0, 1LL << 30);
  s.residuals = r.integer_at(j, p, "residuals", 0, 1LL << 30);
  s.parameters = r.integer_at(j, p, "parameters", 0, 1LL << 30);
  s.loss = r.string_at(j, p, "loss");
  s.loss_scale_px = r.number_at(j, p, "loss_scale_px");
  s.derivatives = r.string_at(j, p, "derivatives");
  const Json& noise = r.array(r.at(j, p, "noise_model"), p + ".noise_model");
  for (std::size_t i = 0; i < noise.size(); ++i) {
    const std::string q = JsonReader::at_index(p + ".noise_model", i);
    NoiseClass c;
    c.corners = r.string_at(noise[i], q, "corners");
    c.shortest_side_px_from = r.number_at(noise[i], q, "shortest_side_px_from");
    c.shortest_side_px_to = r.optional_number(noise[i], q, "shortest_side_px_to");
    c.detections = r.integer_at(noise[i], q, "detections", 0, 1LL << 30);
    c.sigma_px = r.optional_number(noise[i], q, "sigma_px");
    s.noise_model.push_back(c);
  }
  const Json& e = r.at(j, p, "estimated");
  s.estimated_intrinsics = r.boolean_at(e, p + ".estimated", "intrinsics");
  s.estimated_tags = r.boolean_at(e, p + ".estimated", "tags");
  s.estimated_facets = r.boolean_at(e, p + ".estimated", "facets");
  return s;
}

DetectorSettings read_detector(const JsonReader& r, const Json& j) {
  const std::string p = "detector";
  DetectorSettings d;
  d.family = r.string_at(j, p, "family");
  d.decimate = r.number_at(j, p, "decimate");
  d.sigma = r.number_at(j, p, "sigma");
  d.max_hamming = r.integer_at(j, p, "max_hamming", 0, 64);
  d.mirrored = r.boolean_at(j, p, "mirrored");
  d.refine = r.boolean_at(j, p, "refine");
  return d;
}

CalibrationTimes read_times(const JsonReader& r, const Json& j) {
  const std::string p = "times_s";
  return CalibrationTimes{r.number_at(j, p, "load"),       r.number_at(j, p, "detection"),
                          r.number_at(j, p, "pnp"),        r.number_at(j, p, "intrinsics"),
                          r.number_at(j, p, "bundle_adjustment"), r.number_at(j, p, "facets"),
                          r.number_at(j, p, "write")};
}

EncodingReport read_encoding_report(const JsonReader& r, const Json& j) {
  const std::string p = "images";
  EncodingReport e;
  e.declared = r.string_at(j, p, "encoding_declared");
  e.used = r.string_at(j, p, "encoding_used");
  if (const Json* l = r.find_value(j, p, "encoding_likely")) e.likely = r.string(*l, p + ".encoding_likely");
  e.contradicted = r.boolean_at(j, p, "contradicted");
  e.tags = r.integer_at(j, p, "tags_measured", 0, 1 << 30);
  const Json& bias = r.at(j, p, "edge_bias_px");
  r.object(bias, p + ".edge_bias_px");
  for (auto it = bias.begin(); it != bias.end(); ++it)
    e.edge_bias_px.emplace_back(it.key(), it->is_null() ? std::nan("") : r.number(*it, p + ".edge_bias_px." + it.key()));
  e.note = r.string_at(j, p, "note");
  return e;
}

template <typename T, typename Read>
std::vector<T> read_list(const JsonReader& r, const Json& j, const std::string& key, Read read) {
  std::vector<T> out;
  const Json& a = r.array(r.at(j, "", key), key);
  for (std::size_t i = 0; i < a.size(); ++i) out.push_back(read(r, a[i], JsonReader::at_index(key, i)));
  return out;
}

}  // namespace

Calibration calibration_from_json(const Json& j, const std::string& file) {
  const JsonReader r(file);
  r.header(j, "lfsim-calibration", 1);
  Calibration c;
  c.camera = read_camera(r, r.at(j, "", "camera"));
  c.gauge = read_gauge(r, r.at(j, "", "gauge"));
  c.views = read_list<ViewEstimate>(r, j, "views", read_view);
  if (r.find(j, "", "tags")) c.tags = read_list<TagEstimate>(r, j, "tags", read_tag);
  if (r.find(j, "", "facets")) c.facets = read_list<FacetEstimate>(r, j, "facets", read_facet);
  c.detections = read_list<Detection>(r, j, "detections", read_detection);
  if (r.find(j, "", "boards")) c.boards = read_list<BoardEstimate>(r, j, "boards", read_board);
  if (r.find(j, "", "board_detections"))
    c.board_detections = read_list<BoardDetection>(r, j, "board_detections", read_board_detection);
  check_board_names(r, c);
  c.solver = read_solver(r, r.at(j, "", "solver"));
  c.detector = read_detector(r, r.at(j, "", "detector"));
  c.times = read_times(r, r.at(j, "", "times_s"));
  if (const Json* im = r.find(j, "", "images")) c.images = read_encoding_report(r, *im);
  if (const Json* w = r.find(j, "", "warnings")) {
    const Json& a = r.array(*w, "warnings");
    for (std::size_t i = 0; i < a.size(); ++i) c.warnings.push_back(r.string(a[i], JsonReader::at_index("warnings", i)));
  }
  return c;
}

Calibration read_calibration(const fs::path& file) {
  if (!fs::is_regular_file(file)) throw InputError(file.string() + ": no calibration (run lfsim calibrate first)");
  return calibration_from_json(read_json_file(file), file.string());
}

}  // namespace lfsim::formats
