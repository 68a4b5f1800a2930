// dataset.json reader and writer (dataset.h).
#include "lfsim/formats/dataset.h"

#include <algorithm>
#include <cmath>

#include "board_io.h"
#include "facet_io.h"
#include "json_reader.h"
#include "rolling_io.h"
#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"

namespace lfsim::formats {

namespace fs = std::filesystem;
using detail::JsonReader;

bool Dataset::has_marker_map() const {
  return !markers.empty() &&
         std::all_of(markers.begin(), markers.end(), [](const MarkerInfo& m) { return m.T_world_tag.has_value(); });
}

namespace detail {

FacetNominal read_facet(const JsonReader& r, const Json& f, const std::string& p) {
  FacetNominal n;
  n.id = r.integer_at(f, p, "id", 0, 1 << 20);
  n.plane.n = r.vec3(r.at(f, p, "n"), p + ".n");
  if (std::abs(n.plane.n.norm() - 1) > 1e-6) r.fail(p + ".n", "a unit vector");
  n.plane.n.normalize();
  n.plane.d = r.number_at(f, p, "d");
  n.corners_world = r.corners(r.at(f, p, "corners_world"), p + ".corners_world");
  return n;
}

Json facet_json(const FacetNominal& f) {
  return Json{{"id", f.id}, {"n", to_json(f.plane.n)}, {"d", f.plane.d}, {"corners_world", corners_json(f.corners_world)}};
}

}  // namespace detail

namespace {

ImageEncoding read_images(const JsonReader& r, const Json& im) {
  const std::string p = "images";
  ImageEncoding e;
  if (const Json* v = r.find(im, p, "encoding")) {
    e.encoding = r.string(*v, "images.encoding");
    if (e.encoding != "srgb" && e.encoding != "linear" && e.encoding != "auto")
      r.fail("images.encoding", "\"srgb\", \"linear\" or \"auto\" (estimated from the tags by calibrate)");
  }
  if (const Json* v = r.find(im, p, "bits")) {
    e.bits = r.integer(*v, "images.bits", 8, 16);
    if (e.bits != 8 && e.bits != 16) r.fail("images.bits", "8 or 16");
  }
  if (const Json* v = r.find(im, p, "sensor_model")) e.sensor_model = r.boolean(*v, "images.sensor_model");
  if (const Json* v = r.find(im, p, "adc_bits")) e.adc_bits = r.integer(*v, "images.adc_bits", 1, 16);
  if (const Json* v = r.find(im, p, "black_level_dn")) {
    e.black_level_dn = r.number(*v, "images.black_level_dn");
    if (e.black_level_dn < 0) r.fail("images.black_level_dn", "a number >= 0");
  }
  if (const Json* v = r.find(im, p, "gain_e_per_dn")) e.gain_e_per_dn = r.number(*v, "images.gain_e_per_dn");
  // The black level is subtracted from ADC codes (docs/dataset.md): at or above
  // the largest code no signal is left, and without adc_bits it is never read.
  if (e.black_level_dn > 0 && e.adc_bits == 0)
    r.fail("images.black_level_dn", "images.adc_bits beside it (a black level is in ADC codes; without adc_bits "
                                    "nothing reads it)");
  if (e.adc_bits > 0 && e.black_level_dn >= std::ldexp(1.0, e.adc_bits) - 1)
    r.fail("images.black_level_dn", "a number below " + std::to_string(static_cast<long>(std::ldexp(1.0, e.adc_bits) - 1)) +
                                        ", the largest code of a " + std::to_string(e.adc_bits) +
                                        "-bit ADC (images.adc_bits); got " + std::to_string(e.black_level_dn));
  return e;
}

void read_markers(const JsonReader& r, const Json& markers, Dataset* ds) {
  if (const Json* f = r.find(markers, "markers", "family")) ds->default_family = r.string(*f, "markers.family");
  try {
    tag_family(ds->default_family);
  } catch (const InputError& e) {
    r.fail("markers.family", "a known tag family (" + e.detail() + ")");
  }
  const Json& tags = r.at(markers, "markers", "tags");
  r.array(tags, "markers.tags");
  for (std::size_t i = 0; i < tags.size(); ++i) {
    const std::string p = JsonReader::at_index("markers.tags", i);
    MarkerInfo m;
    const Json* fam = r.find(tags[i], p, "family");
    m.family = fam ? r.string(*fam, p + ".family") : ds->default_family;
    int ncodes = 0;
    try {
      ncodes = tag_family(m.family).ncodes;
    } catch (const InputError& e) {
      r.fail(p + ".family", "a known tag family (" + e.detail() + ")");
    }
    m.id = r.integer_at(tags[i], p, "id", 0, ncodes - 1);
    m.size = r.number_at(tags[i], p, "size");
    if (!(m.size > 0)) r.fail(p + ".size", "a positive size in metres (scale is unobservable without it)");
    if (const Json* T = r.find(tags[i], p, "T_world_tag")) m.T_world_tag = r.pose(*T, p + ".T_world_tag");
    for (const MarkerInfo& o : ds->markers)
      if (o.id == m.id && o.family == m.family)
        r.fail(p, "each (id, family) once; " + m.family + " id " + std::to_string(m.id) + " repeats");
    ds->markers.push_back(m);
  }
}

void read_boards(const JsonReader& r, const Json& boards, Dataset* ds) {
  r.array(boards, "boards");
  for (std::size_t i = 0; i < boards.size(); ++i) {
    const std::string p = JsonReader::at_index("boards", i);
    BoardInfo b;
    b.name = r.string_at(boards[i], p, "name");
    b.layout = detail::read_board_layout(r, r.at(boards[i], p, "layout"), p + ".layout");
    if (const Json* T = r.find(boards[i], p, "T_world_board")) b.T_world_board = r.pose(*T, p + ".T_world_board");
    for (const BoardInfo& o : ds->boards)
      if (o.name == b.name) r.fail(p + ".name", "a name no other board has (\"" + b.name + "\" repeats)");
    ds->boards.push_back(b);
  }
}

}  // namespace

Dataset dataset_from_json(const Json& j, const std::string& file, const fs::path& root) {
  const JsonReader r(file);
  r.header(j, "lfsim-dataset", 1);
  Dataset ds;
  ds.root = root;
  if (const Json* c = r.find(j, "", "camera")) ds.camera = r.camera(*c, "camera");
  if (const Json* im = r.find(j, "", "images")) ds.images = read_images(r, *im);
  read_markers(r, r.at(j, "", "markers"), &ds);
  if (const Json* b = r.find(j, "", "boards")) read_boards(r, *b, &ds);

  if (const Json* mj = r.find(j, "", "mirrors")) {
    ds.facet_count = r.integer_at(*mj, "mirrors", "facets", 1, 10000);
    if (const Json* l = r.find(*mj, "mirrors", "layout")) {
      r.array(*l, "mirrors.layout");
      for (std::size_t i = 0; i < l->size(); ++i)
        ds.facet_layout.push_back(detail::read_facet(r, (*l)[i], JsonReader::at_index("mirrors.layout", i)));
    }
  }

  const Json& views = r.at(j, "", "views");
  if (!views.is_array() || views.empty()) r.fail("views", "a non-empty array of views");
  for (std::size_t i = 0; i < views.size(); ++i) {
    const std::string p = JsonReader::at_index("views", i);
    ViewInfo v;
    v.name = r.string_at(views[i], p, "name");
    v.file = r.string_at(views[i], p, "image");
    v.image = root / v.file;
    v.exposure_s = r.optional_number(views[i], p, "exposure_s");
    v.rolling_shutter = detail::read_rolling_shutter(r, views[i], p);
    for (const ViewInfo& o : ds.views)
      if (o.name == v.name) r.fail(p + ".name", "a unique view name; \"" + v.name + "\" repeats");
    ds.views.push_back(v);
  }
  return ds;
}

Dataset read_dataset(const fs::path& folder) {
  const fs::path file = folder / "dataset.json";
  if (!fs::is_regular_file(file))
    throw InputError(folder.string() + ": not a dataset folder (expected " + file.string() + ")");
  return dataset_from_json(read_json_file(file), file.string(), fs::absolute(folder).lexically_normal());
}

Json to_json(const Dataset& ds) {
  Json d;
  d["format"] = "lfsim-dataset";
  d["version"] = 1;
  if (ds.camera) d["camera"] = lfsim::to_json(*ds.camera);
  const ImageEncoding& e = ds.images;
  Json images{{"encoding", e.encoding}, {"bits", e.bits}};
  if (e.sensor_model) images["sensor_model"] = *e.sensor_model;
  if (e.adc_bits > 0) images["adc_bits"] = e.adc_bits;
  if (e.adc_bits > 0 || e.black_level_dn != 0) images["black_level_dn"] = e.black_level_dn;
  if (e.gain_e_per_dn) images["gain_e_per_dn"] = *e.gain_e_per_dn;
  d["images"] = images;
  Json tags = Json::array();
  for (const MarkerInfo& m : ds.markers) {
    Json jt{{"id", m.id}, {"size", m.size}, {"family", m.family}};
    if (m.T_world_tag) jt["T_world_tag"] = lfsim::to_json(Mat4(m.T_world_tag->matrix()));
    tags.push_back(jt);
  }
  d["markers"] = {{"family", ds.default_family}, {"tags", tags}};
  if (!ds.boards.empty()) {
    Json boards = Json::array();
    for (const BoardInfo& b : ds.boards) {
      Json jb{{"name", b.name}, {"layout", detail::board_layout_json(b.layout)}};
      if (b.T_world_board) jb["T_world_board"] = lfsim::to_json(Mat4(b.T_world_board->matrix()));
      boards.push_back(jb);
    }
    d["boards"] = boards;
  }
  if (ds.facet_count > 0) {
    Json m{{"facets", ds.facet_count}};
    if (!ds.facet_layout.empty()) {
      Json layout = Json::array();
      for (const FacetNominal& f : ds.facet_layout) layout.push_back(detail::facet_json(f));
      m["layout"] = layout;
    }
    d["mirrors"] = m;
  }
  Json views = Json::array();
  for (const ViewInfo& v : ds.views) {
    Json jv{{"name", v.name}, {"image", v.file}};
    if (v.exposure_s) jv["exposure_s"] = *v.exposure_s;
    if (v.rolling_shutter) jv["rolling_shutter"] = detail::rolling_shutter_json(*v.rolling_shutter);
    views.push_back(jv);
  }
  d["views"] = views;
  return d;
}

std::string dataset_text(const Dataset& ds) { return to_json(ds).dump(2) + "\n"; }

void write_dataset(const fs::path& folder, const Dataset& ds) {
  write_file_atomic(folder / "dataset.json", dataset_text(ds));
}

}  // namespace lfsim::formats
