// dataset.json / truth.json readers and image linearisation (docs/design.md "Dataset").
// Errors name the file and the key path (JSON keeps no line numbers).
#include "lfsim/calib/dataset.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"

namespace lfsim::calib {

namespace fs = std::filesystem;

namespace {

struct Reader {
  std::string file;
  [[noreturn]] void fail(const std::string& key, const std::string& expected) const {
    throw InputError(SourceLocation{file, 0, 0}, key + ": expected " + expected);
  }
  const Json& at(const Json& j, const std::string& key, const std::string& path) const {
    if (!j.is_object() || !j.contains(key)) fail(path.empty() ? key : path + "." + key, "a value (missing)");
    return j.at(key);
  }
  double number(const Json& j, const std::string& path) const {
    if (!j.is_number() || !std::isfinite(j.get<double>())) fail(path, "a finite number");
    return j.get<double>();
  }
  int integer(const Json& j, const std::string& path, int lo, int hi) const {
    if (!j.is_number_integer() || j.get<long long>() < lo || j.get<long long>() > hi)
      fail(path, "an integer in " + std::to_string(lo) + ".." + std::to_string(hi));
    return static_cast<int>(j.get<long long>());
  }
  std::string string(const Json& j, const std::string& path) const {
    if (!j.is_string()) fail(path, "a string");
    return j.get<std::string>();
  }
  Vec3 vec3(const Json& j, const std::string& path) const {
    if (!j.is_array() || j.size() != 3) fail(path, "[x, y, z]");
    return Vec3(number(j[0], path + "[0]"), number(j[1], path + "[1]"), number(j[2], path + "[2]"));
  }
  Rigid3 pose(const Json& j, const std::string& path) const {
    Mat4 m;
    try {
      m = mat4_from_json(j, path);
    } catch (const InputError& e) {
      fail(path, "a 4x4 row-major matrix (" + e.detail() + ")");
    }
    Rigid3 out;
    if (!to_rigid(m, &out, 1e-6)) fail(path, "a rigid motion (orthonormal rotation, det +1, last row 0 0 0 1)");
    return out;
  }
  CameraModel camera(const Json& j, const std::string& path) const {
    try {
      return camera_from_json(j, path);
    } catch (const InputError& e) {
      throw InputError(SourceLocation{file, 0, 0}, e.detail());
    }
  }
  FacetNominal facet(const Json& f, const std::string& p) const {
    FacetNominal n;
    n.id = integer(at(f, "id", p), p + ".id", 0, 1 << 20);
    n.plane.n = vec3(at(f, "n", p), p + ".n");
    if (std::abs(n.plane.n.norm() - 1) > 1e-6) fail(p + ".n", "a unit vector");
    n.plane.n.normalize();
    n.plane.d = number(at(f, "d", p), p + ".d");
    const Json& c = at(f, "corners_world", p);
    if (!c.is_array() || c.size() != 4) fail(p + ".corners_world", "four [x, y, z] corners");
    for (int k = 0; k < 4; ++k) n.corners_world[k] = vec3(c[k], p + ".corners_world[" + std::to_string(k) + "]");
    return n;
  }
};

}  // namespace

bool Dataset::has_marker_map() const {
  return !markers.empty() &&
         std::all_of(markers.begin(), markers.end(), [](const MarkerInfo& m) { return m.T_world_tag.has_value(); });
}

Dataset load_dataset(const fs::path& folder) {
  const fs::path file = folder / "dataset.json";
  if (!fs::is_regular_file(file))
    throw InputError(folder.string() + ": not a dataset folder (expected " + file.string() + ")");
  const Json j = read_json_file(file);
  const Reader r{file.string()};
  if (!j.is_object()) r.fail("(top level)", "an object");
  if (r.string(r.at(j, "format", ""), "format") != "lfsim-dataset") r.fail("format", "\"lfsim-dataset\"");
  if (r.integer(r.at(j, "version", ""), "version", 1, 1000) != 1) r.fail("version", "1");

  Dataset ds;
  ds.root = fs::absolute(folder).lexically_normal();
  if (j.contains("camera")) ds.camera = r.camera(j["camera"], "camera");

  if (j.contains("images")) {
    const Json& im = j["images"];
    if (im.contains("encoding")) {
      ds.images.encoding = r.string(im["encoding"], "images.encoding");
      if (ds.images.encoding != "srgb" && ds.images.encoding != "linear")
        r.fail("images.encoding", "\"srgb\" or \"linear\"");
    }
    if (im.contains("bits")) {
      ds.images.bits = r.integer(im["bits"], "images.bits", 8, 16);
      if (ds.images.bits != 8 && ds.images.bits != 16) r.fail("images.bits", "8 or 16");
    }
    if (im.contains("adc_bits")) ds.images.adc_bits = r.integer(im["adc_bits"], "images.adc_bits", 1, 16);
    if (im.contains("black_level_dn")) {
      ds.images.black_level_dn = r.number(im["black_level_dn"], "images.black_level_dn");
      if (ds.images.black_level_dn < 0) r.fail("images.black_level_dn", "a number >= 0");
    }
  }

  const Json& markers = r.at(j, "markers", "");
  if (markers.contains("family")) ds.default_family = r.string(markers["family"], "markers.family");
  tag_family(ds.default_family);  // unknown families fail here with the list of known ones
  const Json& tags = r.at(markers, "tags", "markers");
  if (!tags.is_array() || tags.empty()) r.fail("markers.tags", "a non-empty array of tags");
  for (std::size_t i = 0; i < tags.size(); ++i) {
    const std::string p = "markers.tags[" + std::to_string(i) + "]";
    MarkerInfo m;
    m.family = tags[i].contains("family") ? r.string(tags[i]["family"], p + ".family") : ds.default_family;
    try {
      const TagFamilyInfo& fam = tag_family(m.family);
      m.id = r.integer(r.at(tags[i], "id", p), p + ".id", 0, fam.ncodes - 1);
    } catch (const InputError& e) {
      if (e.where().known()) throw;
      r.fail(p + ".family", "a known tag family (" + e.detail() + ")");
    }
    m.size = r.number(r.at(tags[i], "size", p), p + ".size");
    if (!(m.size > 0)) r.fail(p + ".size", "a positive size in metres (scale is unobservable without it)");
    if (tags[i].contains("T_world_tag")) m.T_world_tag = r.pose(tags[i]["T_world_tag"], p + ".T_world_tag");
    if (find_marker(ds.markers, m.id, m.family))
      r.fail(p, "each (id, family) once; " + m.family + " id " + std::to_string(m.id) + " repeats");
    ds.markers.push_back(m);
  }

  if (j.contains("mirrors")) {
    const Json& mj = j["mirrors"];
    ds.facet_count = r.integer(r.at(mj, "facets", "mirrors"), "mirrors.facets", 1, 10000);
    if (mj.contains("layout")) {
      const Json& l = mj["layout"];
      if (!l.is_array()) r.fail("mirrors.layout", "an array of facets");
      for (std::size_t i = 0; i < l.size(); ++i)
        ds.facet_layout.push_back(r.facet(l[i], "mirrors.layout[" + std::to_string(i) + "]"));
    }
  }

  const Json& views = r.at(j, "views", "");
  if (!views.is_array() || views.empty()) r.fail("views", "a non-empty array of views");
  for (std::size_t i = 0; i < views.size(); ++i) {
    const std::string p = "views[" + std::to_string(i) + "]";
    ViewInfo v;
    v.name = r.string(r.at(views[i], "name", p), p + ".name");
    v.image = ds.root / r.string(r.at(views[i], "image", p), p + ".image");
    if (views[i].contains("exposure_s")) v.exposure_s = r.number(views[i]["exposure_s"], p + ".exposure_s");
    for (const ViewInfo& o : ds.views)
      if (o.name == v.name) r.fail(p + ".name", "a unique view name; \"" + v.name + "\" repeats");
    ds.views.push_back(v);
  }
  return ds;
}

// ---------------------------------------------------------------------------
// Images

namespace {
double srgb_to_linear(double e) { return e <= 0.04045 ? e / 12.92 : std::pow((e + 0.055) / 1.055, 2.4); }
}  // namespace

GreyImage load_grey(const fs::path& path, const ImageEncoding& enc) {
  if (!fs::is_regular_file(path)) throw InputError(path.string() + ": image file not found");
  cv::Mat m = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (m.empty()) throw InputError(path.string() + ": cannot read the image (expected PNG, 8 or 16 bit)");
  if (m.depth() != CV_8U && m.depth() != CV_16U)
    throw InputError(path.string() + ": expected an 8- or 16-bit image");
  const int file_bits = m.depth() == CV_8U ? 8 : 16;
  if (file_bits != enc.bits)
    throw InputError(path.string() + ": dataset.json says images.bits = " + std::to_string(enc.bits) +
                     ", the file has " + std::to_string(file_bits) + " bits");
  const int ch = m.channels();
  if (ch != 1 && ch != 3 && ch != 4)
    throw InputError(path.string() + ": expected a grey, RGB or RGBA image, got " + std::to_string(ch) + " channels");

  // Code value -> linear intensity, one table for every code.
  const double code_max = std::ldexp(1.0, file_bits) - 1.0;
  std::vector<float> lut(static_cast<std::size_t>(code_max) + 1);
  for (std::size_t c = 0; c < lut.size(); ++c) {
    double v;
    if (enc.encoding == "srgb") {
      v = srgb_to_linear(c / code_max);
    } else if (enc.adc_bits > 0) {
      // Linear sensor-model images keep ADC codes MSB-aligned, black level included.
      const double dn = std::ldexp(static_cast<double>(c), enc.adc_bits - file_bits);
      const double max_dn = std::ldexp(1.0, enc.adc_bits) - 1.0;
      v = (dn - enc.black_level_dn) / (max_dn - enc.black_level_dn);
    } else {
      v = c / code_max;
    }
    lut[c] = static_cast<float>(v);
  }

  GreyImage g;
  g.width = m.cols;
  g.height = m.rows;
  const std::size_t n = static_cast<std::size_t>(g.width) * g.height;
  g.linear.resize(n);
  g.encoded.resize(n);
  // Luminance (Rec. 709) in linear light; the detector's 8-bit copy re-encodes
  // it the way the file is encoded.
  const bool srgb = enc.encoding == "srgb";
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      double L;
      if (ch == 1) {
        L = file_bits == 8 ? lut[m.at<std::uint8_t>(y, x)] : lut[m.at<std::uint16_t>(y, x)];
      } else {
        double rgb[3];
        for (int c = 0; c < 3; ++c) {  // OpenCV stores BGR
          const int code = file_bits == 8 ? m.ptr<std::uint8_t>(y)[x * ch + c] : m.ptr<std::uint16_t>(y)[x * ch + c];
          rgb[2 - c] = lut[code];
        }
        L = 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];
      }
      const std::size_t i = static_cast<std::size_t>(y) * g.width + x;
      g.linear[i] = static_cast<float>(L);
      const double e = std::clamp(L, 0.0, 1.0);
      const double enc8 = srgb ? (e <= 0.0031308 ? 12.92 * e : 1.055 * std::pow(e, 1 / 2.4) - 0.055) : e;
      g.encoded[i] = static_cast<std::uint8_t>(std::lround(255.0 * enc8));
    }
  return g;
}

// ---------------------------------------------------------------------------
// truth.json

std::optional<Truth> load_truth(const fs::path& folder) {
  const fs::path file = folder / "truth.json";
  if (!fs::is_regular_file(file)) return std::nullopt;
  const Json j = read_json_file(file);
  const Reader r{file.string()};
  if (r.string(r.at(j, "format", ""), "format") != "lfsim-truth") r.fail("format", "\"lfsim-truth\"");
  Truth t;
  t.camera = r.camera(r.at(j, "camera", ""), "camera");
  const Json& views = r.at(j, "views", "");
  for (std::size_t i = 0; i < views.size(); ++i) {
    const std::string p = "views[" + std::to_string(i) + "]";
    t.view_names.push_back(r.string(r.at(views[i], "name", p), p + ".name"));
    t.T_world_cam.push_back(r.pose(r.at(views[i], "T_world_cam", p), p + ".T_world_cam"));
  }
  const Json& tags = r.at(j, "tags", "");
  for (std::size_t i = 0; i < tags.size(); ++i) {
    const std::string p = "tags[" + std::to_string(i) + "]";
    t.tags.push_back({r.integer(r.at(tags[i], "id", p), p + ".id", 0, 1 << 20),
                      r.string(r.at(tags[i], "family", p), p + ".family"),
                      r.number(r.at(tags[i], "size", p), p + ".size"),
                      r.pose(r.at(tags[i], "T_world_tag", p), p + ".T_world_tag")});
  }
  if (j.contains("facets"))
    for (std::size_t i = 0; i < j["facets"].size(); ++i)
      t.facets.push_back(r.facet(j["facets"][i], "facets[" + std::to_string(i) + "]"));
  const Json& obs = r.at(j, "observations", "");
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const std::string p = "observations[" + std::to_string(i) + "]";
    const Json& o = obs[i];
    TruthObservation to;
    to.view = r.string(r.at(o, "view", p), p + ".view");
    to.tag = r.integer(r.at(o, "tag", p), p + ".tag", 0, 1 << 20);
    to.facet = o.contains("facet") && !o["facet"].is_null() ? r.integer(o["facet"], p + ".facet", 0, 1 << 20) : -1;
    const Json& c = r.at(o, "corners_px", p);
    const Json& vis = r.at(o, "visible", p);
    if (!c.is_array() || c.size() != 4 || !vis.is_array() || vis.size() != 4)
      r.fail(p, "four corners_px and four visible flags");
    for (int k = 0; k < 4; ++k) {
      if (!c[k].is_null()) to.corners_px[k] = Vec2(r.number(c[k][0], p + ".corners_px"), r.number(c[k][1], p + ".corners_px"));
      to.visible[k] = vis[k].is_boolean() && vis[k].get<bool>();
    }
    if (o.contains("shortest_side_px") && o["shortest_side_px"].is_number())
      to.shortest_side_px = o["shortest_side_px"].get<double>();
    t.observations.push_back(to);
  }
  return t;
}

}  // namespace lfsim::calib
