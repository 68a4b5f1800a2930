// verification.json reader and writer (verification.h).
#include "lfsim/formats/verification.h"

#include <limits>

#include "json_reader.h"
#include "lfsim/core/error.h"

namespace lfsim::formats {

namespace fs = std::filesystem;
using detail::JsonReader;

namespace {

Json opt(const std::optional<double>& x) { return x ? detail::number_or_null(*x) : Json(nullptr); }
void put_if(Json& j, const char* key, const std::optional<double>& x) {
  if (x) j[key] = *x;
}

Json sigma_json(const SigmaCheck& s) {
  Json j{{"components", s.components},
         {"within_1_sigma", opt(s.within_1_sigma)},
         {"within_2_sigma", opt(s.within_2_sigma)},
         {"within_3_sigma", opt(s.within_3_sigma)},
         {"expected", {0.6827, 0.9545, 0.9973}}};
  if (const auto& m = s.mahalanobis)
    j["mahalanobis"] = {{"poses", m->poses},           {"mean_d2", m->mean_d2},
                        {"expected_mean_d2", 6},       {"within_chi2_6_68", m->within_68},
                        {"within_chi2_6_95", m->within_95}, {"within_chi2_6_99.7", m->within_99_7}};
  return j;
}

Json poses_json(const PoseErrors& p) {
  Json status = Json::object();
  for (const auto& [k, n] : p.status) status[k] = n;
  Json rows = Json::array();
  for (const ViewError& v : p.per_view) {
    Json row{{"name", v.name}, {"status", v.status}};
    put_if(row, "rotation_error_deg", v.rotation_error_deg);
    put_if(row, "translation_error_mm", v.translation_error_mm);
    put_if(row, "rms_px", v.rms_px);
    put_if(row, "mahalanobis_d2", v.mahalanobis_d2);
    rows.push_back(row);
  }
  return Json{{"views", p.views},
              {"without_pose", p.without_pose},
              {"status", status},
              {"rotation_deg", {{"median", opt(p.rotation_deg.median)}, {"p95", opt(p.rotation_deg.p95)}, {"max", opt(p.rotation_deg.max)}}},
              {"translation_mm", {{"median", opt(p.translation_mm.median)}, {"p95", opt(p.translation_mm.p95)}, {"max", opt(p.translation_mm.max)}}},
              {"per_view", rows}};
}

Json facets_json(const FacetErrors& f) {
  Json rows = Json::array();
  for (const FacetError& e : f.per_facet) {
    Json row{{"id", e.id}, {"status", e.status}};
    put_if(row, "normal_error_deg", e.normal_error_deg);
    put_if(row, "offset_error_mm", e.offset_error_mm);
    rows.push_back(row);
  }
  return Json{{"normal_error_deg", {{"median", opt(f.normal_error_deg.median)}, {"max", opt(f.normal_error_deg.max)}}},
              {"offset_error_mm", {{"median", opt(f.offset_error_mm.median)}, {"max", opt(f.offset_error_mm.max)}}},
              {"wrong_facet_assignments", f.wrong_facet_assignments},
              {"per_facet", rows}};
}

Json detection_json(const DetectionErrors& d) {
  const CornerErrors& c = d.corner_error_px;
  return Json{{"eligible", d.eligible},
              {"recalled", d.recalled},
              {"recall", opt(d.recall)},
              {"false_detections", d.false_detections},
              {"corner_error_px", {{"refined_median", opt(c.refined_median)},
                                   {"refined_p95", opt(c.refined_p95)},
                                   {"library_median", opt(c.library_median)},
                                   {"library_p95", opt(c.library_p95)},
                                   {"corners", c.corners}}}};
}

Json stats_json(const ErrorStatistics& s) {
  return Json{{"count", s.count}, {"rmse", opt(s.rmse)}, {"mean", opt(s.mean)}, {"median", opt(s.median)},
              {"std", opt(s.std)},     {"min", opt(s.min)},   {"max", opt(s.max)}};
}

Json trajectory_json(const TrajectoryErrors& t) {
  return Json{{"poses_file", t.poses_file},
              {"format", t.format},
              {"format_note", t.format_note},
              {"matching", t.matching},
              {"views", t.views},
              {"matched", t.matched},
              {"alignment", t.alignment},
              {"T_truth_estimate", lfsim::to_json(t.T_truth_estimate)},
              {"scale", t.scale},
              {"ate_translation_m", stats_json(t.ate_translation_m)},
              {"ate_rotation_deg", stats_json(t.ate_rotation_deg)},
              {"rpe", {{"unit", t.rpe_unit},
                       {"delta", t.rpe_delta},
                       {"translation_m", stats_json(t.rpe_translation_m)},
                       {"rotation_deg", stats_json(t.rpe_rotation_deg)}}}};
}

}  // namespace

Json to_json(const Verification& v) {
  Json j;
  j["format"] = "lfsim-verification";
  j["version"] = 1;
  j["passed"] = v.passed;
  j["failures"] = Json::array();
  for (const std::string& f : v.failures) j["failures"].push_back(f);
  j["calibrations"] = Json::array();
  for (const std::string& c : v.calibrations) j["calibrations"].push_back(c);
  Json th = Json::object();
  for (const auto& [k, x] : v.thresholds) th[k] = opt(x);
  j["thresholds"] = th;
  j["poses"] = poses_json(v.poses);
  if (const auto& i = v.intrinsics)
    j["intrinsics"] = {{"focal_error_percent", opt(i->focal_error_percent)},
                       {"cx_error_px", opt(i->cx_error_px)},
                       {"cy_error_px", opt(i->cy_error_px)}};
  if (v.facets) j["facets"] = facets_json(*v.facets);
  j["reprojection_rms_px"] = v.reprojection_rms_px;
  j["detection"] = detection_json(v.detection);
  j["uncertainty"] = {{"poses", sigma_json(v.uncertainty.poses)},
                      {"intrinsics", sigma_json(v.uncertainty.intrinsics)},
                      {"facets", sigma_json(v.uncertainty.facets)},
                      {"note", v.uncertainty.note}};
  if (v.trajectory) j["trajectory"] = trajectory_json(*v.trajectory);
  if (const auto& d = v.external_detections)
    j["external_detections"] = {{"file", d->file}, {"pixel_convention", d->pixel_convention}, {"detections", d->detections},
                                {"corner_order", d->corner_order}};
  return j;
}

void write_verification(const fs::path& file, const Verification& v) { write_json_file_atomic(file, to_json(v)); }

// ---------------------------------------------------------------------------
// Reader

namespace {

std::size_t count_at(const JsonReader& r, const Json& j, const std::string& p, const std::string& key) {
  return static_cast<std::size_t>(r.integer_at(j, p, key, 0, 1LL << 40));
}

SigmaCheck read_sigma(const JsonReader& r, const Json& j, const std::string& p) {
  SigmaCheck s;
  s.components = count_at(r, j, p, "components");
  s.within_1_sigma = r.optional_number(j, p, "within_1_sigma");
  s.within_2_sigma = r.optional_number(j, p, "within_2_sigma");
  s.within_3_sigma = r.optional_number(j, p, "within_3_sigma");
  if (const Json* m = r.find(j, p, "mahalanobis")) {
    const std::string q = p + ".mahalanobis";
    s.mahalanobis = MahalanobisCheck{count_at(r, *m, q, "poses"), r.number_at(*m, q, "mean_d2"),
                                     r.number_at(*m, q, "within_chi2_6_68"), r.number_at(*m, q, "within_chi2_6_95"),
                                     r.number_at(*m, q, "within_chi2_6_99.7")};
  }
  return s;
}

ErrorSpread read_spread(const JsonReader& r, const Json& j, const std::string& p) {
  return ErrorSpread{r.optional_number(j, p, "median"), r.optional_number(j, p, "p95"), r.optional_number(j, p, "max")};
}
ErrorRange read_range(const JsonReader& r, const Json& j, const std::string& p) {
  return ErrorRange{r.optional_number(j, p, "median"), r.optional_number(j, p, "max")};
}

PoseErrors read_poses(const JsonReader& r, const Json& j) {
  const std::string p = "poses";
  PoseErrors e;
  e.views = r.integer_at(j, p, "views", 0, 1 << 30);
  e.without_pose = r.integer_at(j, p, "without_pose", 0, 1 << 30);
  const Json& st = r.at(j, p, "status");
  r.object(st, p + ".status");
  for (const auto& [k, n] : st.items()) e.status[k] = r.integer(n, p + ".status." + k, 0, 1 << 30);
  e.rotation_deg = read_spread(r, r.at(j, p, "rotation_deg"), p + ".rotation_deg");
  e.translation_mm = read_spread(r, r.at(j, p, "translation_mm"), p + ".translation_mm");
  const Json& rows = r.array(r.at(j, p, "per_view"), p + ".per_view");
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const std::string q = JsonReader::at_index(p + ".per_view", i);
    e.per_view.push_back(ViewError{r.string_at(rows[i], q, "name"), r.string_at(rows[i], q, "status"),
                                   r.optional_number(rows[i], q, "rotation_error_deg"),
                                   r.optional_number(rows[i], q, "translation_error_mm"),
                                   r.optional_number(rows[i], q, "rms_px"),
                                   r.optional_number(rows[i], q, "mahalanobis_d2")});
  }
  return e;
}

FacetErrors read_facets(const JsonReader& r, const Json& j) {
  const std::string p = "facets";
  FacetErrors f;
  f.normal_error_deg = read_range(r, r.at(j, p, "normal_error_deg"), p + ".normal_error_deg");
  f.offset_error_mm = read_range(r, r.at(j, p, "offset_error_mm"), p + ".offset_error_mm");
  f.wrong_facet_assignments = r.integer_at(j, p, "wrong_facet_assignments", 0, 1 << 30);
  const Json& rows = r.array(r.at(j, p, "per_facet"), p + ".per_facet");
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const std::string q = JsonReader::at_index(p + ".per_facet", i);
    f.per_facet.push_back(FacetError{r.integer_at(rows[i], q, "id", 0, 1 << 20), r.string_at(rows[i], q, "status"),
                                     r.optional_number(rows[i], q, "normal_error_deg"),
                                     r.optional_number(rows[i], q, "offset_error_mm")});
  }
  return f;
}

DetectionErrors read_detection(const JsonReader& r, const Json& j) {
  const std::string p = "detection";
  DetectionErrors d;
  d.eligible = r.integer_at(j, p, "eligible", 0, 1 << 30);
  d.recalled = r.integer_at(j, p, "recalled", 0, 1 << 30);
  d.recall = r.optional_number(j, p, "recall");
  d.false_detections = r.integer_at(j, p, "false_detections", 0, 1 << 30);
  const std::string q = p + ".corner_error_px";
  const Json& c = r.at(j, p, "corner_error_px");
  d.corner_error_px = CornerErrors{r.optional_number(c, q, "refined_median"), r.optional_number(c, q, "refined_p95"),
                                   r.optional_number(c, q, "library_median"), r.optional_number(c, q, "library_p95"),
                                   count_at(r, c, q, "corners")};
  return d;
}

ErrorStatistics read_stats(const JsonReader& r, const Json& j, const std::string& p) {
  return ErrorStatistics{count_at(r, j, p, "count"),         r.optional_number(j, p, "rmse"),
                         r.optional_number(j, p, "mean"),    r.optional_number(j, p, "median"),
                         r.optional_number(j, p, "std"),     r.optional_number(j, p, "min"),
                         r.optional_number(j, p, "max")};
}

TrajectoryErrors read_trajectory(const JsonReader& r, const Json& j) {
  const std::string p = "trajectory";
  TrajectoryErrors t;
  t.poses_file = r.string_at(j, p, "poses_file");
  t.format = r.string_at(j, p, "format");
  t.format_note = r.string_at(j, p, "format_note");
  t.matching = r.string_at(j, p, "matching");
  t.views = r.integer_at(j, p, "views", 0, 1 << 30);
  t.matched = r.integer_at(j, p, "matched", 0, 1 << 30);
  t.alignment = r.string_at(j, p, "alignment");
  t.T_truth_estimate = r.mat4(r.at(j, p, "T_truth_estimate"), p + ".T_truth_estimate");
  t.scale = r.number_at(j, p, "scale");
  t.ate_translation_m = read_stats(r, r.at(j, p, "ate_translation_m"), p + ".ate_translation_m");
  t.ate_rotation_deg = read_stats(r, r.at(j, p, "ate_rotation_deg"), p + ".ate_rotation_deg");
  const std::string q = p + ".rpe";
  const Json& rpe = r.at(j, p, "rpe");
  t.rpe_unit = r.string_at(rpe, q, "unit");
  t.rpe_delta = r.number_at(rpe, q, "delta");
  t.rpe_translation_m = read_stats(r, r.at(rpe, q, "translation_m"), q + ".translation_m");
  t.rpe_rotation_deg = read_stats(r, r.at(rpe, q, "rotation_deg"), q + ".rotation_deg");
  return t;
}

std::vector<std::string> read_strings(const JsonReader& r, const Json& j, const std::string& key) {
  std::vector<std::string> out;
  const Json& a = r.array(r.at(j, "", key), key);
  for (std::size_t i = 0; i < a.size(); ++i) out.push_back(r.string(a[i], JsonReader::at_index(key, i)));
  return out;
}

}  // namespace

Verification verification_from_json(const Json& j, const std::string& file) {
  const JsonReader r(file);
  r.header(j, "lfsim-verification", 1);
  Verification v;
  v.passed = r.boolean_at(j, "", "passed");
  v.failures = read_strings(r, j, "failures");
  v.calibrations = read_strings(r, j, "calibrations");
  const Json& th = r.at(j, "", "thresholds");
  r.object(th, "thresholds");
  for (const auto& [k, x] : th.items())
    v.thresholds[k] = x.is_null() ? std::nullopt : std::optional<double>(r.number(x, "thresholds." + k));
  v.poses = read_poses(r, r.at(j, "", "poses"));
  if (const Json* i = r.find(j, "", "intrinsics"))
    v.intrinsics = IntrinsicsErrors{r.optional_number(*i, "intrinsics", "focal_error_percent"),
                                    r.optional_number(*i, "intrinsics", "cx_error_px"),
                                    r.optional_number(*i, "intrinsics", "cy_error_px")};
  if (const Json* f = r.find(j, "", "facets")) v.facets = read_facets(r, *f);
  // null: undetermined (a calibration stated no finite RMS; verify failed it).
  const Json& rms = r.at(j, "", "reprojection_rms_px");
  v.reprojection_rms_px = rms.is_null() ? std::numeric_limits<double>::quiet_NaN() : r.number(rms, "reprojection_rms_px");
  v.detection = read_detection(r, r.at(j, "", "detection"));
  const Json& u = r.at(j, "", "uncertainty");
  v.uncertainty.poses = read_sigma(r, r.at(u, "uncertainty", "poses"), "uncertainty.poses");
  v.uncertainty.intrinsics = read_sigma(r, r.at(u, "uncertainty", "intrinsics"), "uncertainty.intrinsics");
  v.uncertainty.facets = read_sigma(r, r.at(u, "uncertainty", "facets"), "uncertainty.facets");
  v.uncertainty.note = r.string_at(u, "uncertainty", "note");
  if (const Json* t = r.find(j, "", "trajectory")) v.trajectory = read_trajectory(r, *t);
  if (const Json* d = r.find(j, "", "external_detections"))
    v.external_detections = ExternalDetectionsInfo{r.string_at(*d, "external_detections", "file"),
                                                   r.string_at(*d, "external_detections", "pixel_convention"),
                                                   r.integer_at(*d, "external_detections", "detections", 0, 1 << 30),
                                                   r.string_at(*d, "external_detections", "corner_order")};
  return v;
}

Verification read_verification(const fs::path& file) {
  if (!fs::is_regular_file(file)) throw InputError(file.string() + ": no verification (run lfsim verify first)");
  return verification_from_json(read_json_file(file), file.string());
}

}  // namespace lfsim::formats
