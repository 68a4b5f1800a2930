// truth.json reader and writer (truth.h).
#include "lfsim/formats/truth.h"

#include <map>

#include "board_io.h"
#include "facet_io.h"
#include "json_reader.h"
#include "rolling_io.h"
#include "lfsim/core/error.h"

namespace lfsim::formats {

namespace fs = std::filesystem;
using detail::JsonReader;
using detail::number_or_null;

namespace {

constexpr int kMaxId = 1 << 20;

TruthCapture read_capture(const JsonReader& r, const Json& c) {
  TruthCapture cap;
  cap.type = r.string_at(c, "capture", "type");
  cap.path = r.string_at(c, "capture", "path");
  if (const Json* g = r.find(c, "capture", "grid")) {
    const std::string p = "capture.grid";
    TruthGrid grid;
    grid.rows = r.integer_at(*g, p, "rows", 1, kMaxId);
    grid.columns = r.integer_at(*g, p, "columns", 1, kMaxId);
    const Vec2 s = r.vec2(r.at(*g, p, "spacing"), p + ".spacing");
    grid.spacing_x = s.x();
    grid.spacing_y = s.y();
    grid.parallel = r.boolean_at(*g, p, "parallel");
    cap.grid = grid;
  }
  return cap;
}

TruthView read_view(const JsonReader& r, const Json& v, const std::string& p) {
  TruthView tv;
  tv.name = r.string_at(v, p, "name");
  tv.T_world_cam = r.pose(r.at(v, p, "T_world_cam"), p + ".T_world_cam");
  tv.time_s = r.optional_number(v, p, "time_s");
  tv.rolling_shutter = detail::read_rolling_shutter(r, v, p);
  if (const Json* g = r.find(v, p, "grid")) {
    if (!g->is_array() || g->size() != 2) r.fail(p + ".grid", "[row, column]");
    tv.grid = std::array<int, 2>{r.integer((*g)[0], p + ".grid[0]", 0, kMaxId),
                                 r.integer((*g)[1], p + ".grid[1]", 0, kMaxId)};
  }
  return tv;
}

TruthTag read_tag(const JsonReader& r, const Json& t, const std::string& p) {
  TruthTag tag;
  tag.id = r.integer_at(t, p, "id", 0, kMaxId);
  tag.family = r.string_at(t, p, "family");
  tag.size = r.number_at(t, p, "size");
  tag.T_world_tag = r.pose(r.at(t, p, "T_world_tag"), p + ".T_world_tag");
  if (const Json* c = r.find(t, p, "corners_world")) tag.corners_world = r.corners(*c, p + ".corners_world");
  return tag;
}

TruthObservation read_observation(const JsonReader& r, const Json& o, const std::string& p) {
  TruthObservation to;
  to.view = r.string_at(o, p, "view");
  to.tag = r.integer_at(o, p, "tag", 0, kMaxId);
  if (const Json* f = r.find_value(o, p, "facet")) to.facet = r.integer(*f, p + ".facet", 0, kMaxId);
  const Json& c = r.at(o, p, "corners_px");
  const Json& vis = r.at(o, p, "visible");
  if (!c.is_array() || c.size() != 4) r.fail(p + ".corners_px", "four [x, y] corners (null: not projected)");
  if (!vis.is_array() || vis.size() != 4) r.fail(p + ".visible", "four true/false flags");
  for (int k = 0; k < 4; ++k) {
    if (!c[k].is_null()) to.corners_px[k] = r.vec2(c[k], JsonReader::at_index(p + ".corners_px", k));
    to.visible[k] = r.boolean(vis[k], JsonReader::at_index(p + ".visible", k));
  }
  to.shortest_side_px = r.optional_number(o, p, "shortest_side_px");
  return to;
}

TruthBoard read_board(const JsonReader& r, const Json& b, const std::string& p) {
  TruthBoard tb;
  tb.name = r.string_at(b, p, "name");
  tb.layout = detail::read_board_layout(r, r.at(b, p, "layout"), p + ".layout");
  tb.T_world_board = r.pose(r.at(b, p, "T_world_board"), p + ".T_world_board");
  return tb;
}

TruthBoardObservation read_board_observation(const JsonReader& r, const Json& o, const std::string& p,
                                             const std::vector<TruthBoard>& boards) {
  TruthBoardObservation to;
  to.view = r.string_at(o, p, "view");
  to.board = r.integer_at(o, p, "board", 0, static_cast<long long>(boards.size()) - 1);
  if (const Json* f = r.find_value(o, p, "facet")) to.facet = r.integer(*f, p + ".facet", 0, kMaxId);
  const std::size_t n = static_cast<std::size_t>(boards[to.board].layout.inner_corner_count());
  const Json& c = r.at(o, p, "corners_px");
  const Json& vis = r.at(o, p, "visible");
  if (!c.is_array() || c.size() != n)
    r.fail(p + ".corners_px", std::to_string(n) + " [x, y] inner corners of board " + std::to_string(to.board) +
                                  " (null: not projected)");
  if (!vis.is_array() || vis.size() != n) r.fail(p + ".visible", std::to_string(n) + " true/false flags");
  for (std::size_t k = 0; k < n; ++k) {
    to.corners_px.push_back(c[k].is_null() ? std::nullopt
                                           : std::optional<Vec2>(r.vec2(c[k], JsonReader::at_index(p + ".corners_px", k))));
    to.visible.push_back(r.boolean(vis[k], JsonReader::at_index(p + ".visible", k)));
  }
  return to;
}

}  // namespace

Truth truth_from_json(const Json& j, const std::string& file) {
  const JsonReader r(file);
  r.header(j, "lfsim-truth", 1);
  Truth t;
  t.camera = r.camera(r.at(j, "", "camera"), "camera");
  if (const Json* c = r.find(j, "", "capture")) t.capture = read_capture(r, *c);
  const Json& views = r.array(r.at(j, "", "views"), "views");
  std::map<std::string, std::size_t> view_index;  // a later view of the same name would silently win
  for (std::size_t i = 0; i < views.size(); ++i) {
    t.views.push_back(read_view(r, views[i], JsonReader::at_index("views", i)));
    const auto [it, added] = view_index.emplace(t.views[i].name, i);
    if (!added)
      r.fail(JsonReader::at_index("views", i) + ".name", "a name no other view has (\"" + t.views[i].name +
                                                             "\" is also views[" + std::to_string(it->second) + "])");
  }
  const Json& tags = r.array(r.at(j, "", "tags"), "tags");
  for (std::size_t i = 0; i < tags.size(); ++i) t.tags.push_back(read_tag(r, tags[i], JsonReader::at_index("tags", i)));
  if (const Json* facets = r.find(j, "", "facets")) {
    r.array(*facets, "facets");
    for (std::size_t i = 0; i < facets->size(); ++i) {
      const std::string p = JsonReader::at_index("facets", i);
      TruthFacet f;
      static_cast<FacetNominal&>(f) = detail::read_facet(r, (*facets)[i], p);
      if (const Json* s = r.find((*facets)[i], p, "size")) f.size = r.vec2(*s, p + ".size");
      t.facets.push_back(f);
    }
  }
  const Json& obs = r.array(r.at(j, "", "observations"), "observations");
  for (std::size_t i = 0; i < obs.size(); ++i)
    t.observations.push_back(read_observation(r, obs[i], JsonReader::at_index("observations", i)));
  if (const Json* b = r.find(j, "", "boards")) {
    r.array(*b, "boards");
    for (std::size_t i = 0; i < b->size(); ++i) t.boards.push_back(read_board(r, (*b)[i], JsonReader::at_index("boards", i)));
  }
  if (const Json* bo = r.find(j, "", "board_observations")) {
    r.array(*bo, "board_observations");
    for (std::size_t i = 0; i < bo->size(); ++i)
      t.board_observations.push_back(
          read_board_observation(r, (*bo)[i], JsonReader::at_index("board_observations", i), t.boards));
  }
  if (const Json* s = r.find(j, "", "simulation"))
    t.simulation = TruthSimulation{r.string_at(*s, "simulation", "rig"), r.string_at(*s, "simulation", "fingerprint")};
  return t;
}

std::optional<Truth> read_truth(const fs::path& folder) {
  const fs::path file = folder / "truth.json";
  if (!fs::is_regular_file(file)) return std::nullopt;
  return truth_from_json(read_json_file(file), file.string());
}

namespace {

Json observation_json(const TruthObservation& o) {
  Json corners = Json::array(), visible = Json::array();
  for (int k = 0; k < 4; ++k) {
    corners.push_back(o.corners_px[k] ? detail::to_json(*o.corners_px[k]) : Json());
    visible.push_back(o.visible[k]);
  }
  return Json{{"view", o.view},
              {"tag", o.tag},
              {"facet", o.facet < 0 ? Json() : Json(o.facet)},
              {"corners_px", corners},
              {"visible", visible},
              {"shortest_side_px", o.shortest_side_px ? Json(*o.shortest_side_px) : Json()}};
}

Json board_observation_json(const TruthBoardObservation& o) {
  Json corners = Json::array(), visible = Json::array();
  for (std::size_t k = 0; k < o.corners_px.size(); ++k) {
    corners.push_back(o.corners_px[k] ? detail::to_json(*o.corners_px[k]) : Json());
    visible.push_back(k < o.visible.size() && o.visible[k]);
  }
  return Json{{"view", o.view},
              {"board", o.board},
              {"facet", o.facet < 0 ? Json() : Json(o.facet)},
              {"corners_px", corners},
              {"visible", visible}};
}

}  // namespace

Json to_json(const Truth& t) {
  Json truth;
  truth["format"] = "lfsim-truth";
  truth["version"] = 1;
  truth["camera"] = lfsim::to_json(t.camera);
  if (t.capture) {
    Json capture{{"type", t.capture->type}, {"path", t.capture->path}};
    if (const auto& g = t.capture->grid)
      capture["grid"] = {{"rows", g->rows},
                         {"columns", g->columns},
                         {"spacing", Json::array({g->spacing_x, g->spacing_y})},
                         {"parallel", g->parallel}};
    truth["capture"] = capture;
  }
  Json views = Json::array();
  for (const TruthView& v : t.views) {
    Json jv{{"name", v.name}, {"T_world_cam", lfsim::to_json(Mat4(v.T_world_cam.matrix()))}};
    if (v.time_s) jv["time_s"] = *v.time_s;
    if (v.grid) jv["grid"] = Json::array({(*v.grid)[0], (*v.grid)[1]});
    if (v.rolling_shutter) jv["rolling_shutter"] = detail::rolling_shutter_json(*v.rolling_shutter);
    views.push_back(jv);
  }
  truth["views"] = views;
  Json tags = Json::array();
  for (const TruthTag& tag : t.tags) {
    Json jt{{"id", tag.id},
            {"family", tag.family},
            {"size", tag.size},
            {"T_world_tag", lfsim::to_json(Mat4(tag.T_world_tag.matrix()))}};
    if (tag.corners_world) jt["corners_world"] = detail::corners_json(*tag.corners_world);
    tags.push_back(jt);
  }
  truth["tags"] = tags;
  Json facets = Json::array();
  for (const TruthFacet& f : t.facets) {
    Json jf = detail::facet_json(f);
    if (f.size) jf["size"] = detail::to_json(*f.size);
    facets.push_back(jf);
  }
  truth["facets"] = facets;
  Json obs = Json::array();
  for (const TruthObservation& o : t.observations) obs.push_back(observation_json(o));
  truth["observations"] = obs;
  if (!t.boards.empty() || !t.board_observations.empty()) {
    Json boards = Json::array(), bobs = Json::array();
    for (const TruthBoard& b : t.boards)
      boards.push_back(Json{{"name", b.name},
                            {"layout", detail::board_layout_json(b.layout)},
                            {"T_world_board", lfsim::to_json(Mat4(b.T_world_board.matrix()))}});
    for (const TruthBoardObservation& o : t.board_observations) bobs.push_back(board_observation_json(o));
    truth["boards"] = boards;
    truth["board_observations"] = bobs;
  }
  if (t.simulation) truth["simulation"] = {{"rig", t.simulation->rig}, {"fingerprint", t.simulation->fingerprint}};
  return truth;
}

std::string truth_text(const Truth& t) { return to_json(t).dump(2) + "\n"; }

void write_truth(const fs::path& folder, const Truth& t) { write_file_atomic(folder / "truth.json", truth_text(t)); }

}  // namespace lfsim::formats
