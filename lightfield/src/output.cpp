// Info and output files (output.h).
#include "lfsim/lightfield/output.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "lfsim/core/error.h"
#include "lfsim/render/image_io.h"

namespace lfsim::lightfield {

namespace {

Json vec(const Vec3& v) { return Json::array({v.x(), v.y(), v.z()}); }

// The focal-plane footprint of a view: its image border, sampled, cast to
// the focal plane (st-plane coordinates); empty when it does not reach it.
std::vector<Vec2> footprint(const LightField& lf, std::size_t i) {
  const formats::SlabView& v = lf.header().views[i];
  const formats::SlabPlanes& p = lf.planes();
  std::vector<Vec2> poly;
  const int W = v.camera.width, H = v.camera.height, k = 16;
  std::vector<Vec2> border;
  for (int j = 0; j < k; ++j) border.emplace_back(-0.5 + W * double(j) / k, -0.5);
  for (int j = 0; j < k; ++j) border.emplace_back(W - 0.5, -0.5 + H * double(j) / k);
  for (int j = 0; j < k; ++j) border.emplace_back(W - 0.5 - W * double(j) / k, H - 0.5);
  for (int j = 0; j < k; ++j) border.emplace_back(-0.5, H - 0.5 - H * double(j) / k);
  for (const Vec2& q : border) {
    const std::optional<Vec3> d = v.camera.unproject(q);
    if (!d) continue;
    Vec2 st;
    Vec3 P;
    if (!lf.cross(v.T_world_cam.translation(), v.T_world_cam.linear() * *d, p.focal_depth, &st, &P)) return {};
    const Vec3 r = P - p.origin;
    poly.emplace_back(r.dot(p.s_axis), r.dot(p.t_axis));
  }
  return poly;
}

bool inside(const std::vector<Vec2>& poly, const Vec2& x) {
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++)
    if ((poly[i].y() > x.y()) != (poly[j].y() > x.y()) &&
        x.x() < (poly[j].x() - poly[i].x()) * (x.y() - poly[i].y()) / (poly[j].y() - poly[i].y()) + poly[i].x())
      in = !in;
  return in;
}

// One line for the gate's record (its JSON is in `lfsim lightfield info --json`).
std::string gate_text(const Json& g) {
  std::ostringstream s;
  const std::string type = g.value("type", std::string("?"));
  const bool passed = g.value("passed", false);
  s << "gate: " << type << (passed ? " passed" : " FAILED");
  if (g.contains("enforced") && g["enforced"].is_boolean() && !g["enforced"].get<bool>()) s << " (recorded, not enforced)";
  if (type == "verification" && g.contains("failures"))
    for (const Json& f : g["failures"]) s << "; " << f.get<std::string>();
  if (type == "covariance" && g.contains("views")) {
    double worst = 0;
    int refused = 0;
    for (const Json& v : g["views"]) {
      if (v.contains("ray_error_px") && v["ray_error_px"].is_number()) worst = std::max(worst, v["ray_error_px"].get<double>());
      refused += !v.value("passed", true);
    }
    char buf[160];
    std::snprintf(buf, sizeof buf, ": worst ray error %.3f px (limit %.3f px) at %.3f m, %d of %zu views over", worst,
                  g.value("max_ray_error_px", 0.0), g.value("focal_depth_m", 0.0), refused, g["views"].size());
    s << buf;
  }
  s << "\n";
  return s.str();
}

}  // namespace

Json slab_info(const LightField& lf) {
  const formats::SlabHeader& h = lf.header();
  Json j;
  j["file"] = lf.slab().path().string();
  j["bytes"] = lf.slab().file_bytes();
  const formats::SlabPlanes& p = h.planes;
  j["planes"] = {{"origin", vec(p.origin)},
                 {"normal", vec(p.normal)},
                 {"s_axis", vec(p.s_axis)},
                 {"t_axis", vec(p.t_axis)},
                 {"focal_depth_m", p.focal_depth},
                 {"focal_depth_source", p.focal_depth_source},
                 {"depth_range_m", p.depth_range ? Json::array({(*p.depth_range)[0], (*p.depth_range)[1]}) : Json(nullptr)}};
  double off_max = 0, off_rms = 0;
  Vec2 lo = h.views[0].st, hi = lo;
  std::uint64_t pixels = 0;
  int masked_views = 0, flipped = 0, with_depth = 0;
  for (std::size_t i = 0; i < h.views.size(); ++i) {
    const formats::SlabView& v = h.views[i];
    off_max = std::max(off_max, std::abs(v.off_plane_m));
    off_rms += v.off_plane_m * v.off_plane_m;
    lo = lo.cwiseMin(v.st);
    hi = hi.cwiseMax(v.st);
    pixels += std::uint64_t(v.camera.width) * v.camera.height;
    flipped += v.flipped;
    with_depth += v.depth.has_value();
    const std::uint8_t* px = lf.slab().pixels(i);
    for (std::size_t k = 0; k < std::size_t(v.camera.width) * v.camera.height; k += 97)
      if (px[k * 4 + 3] == 0) {
        ++masked_views;
        break;
      }
  }
  off_rms = std::sqrt(off_rms / h.views.size());
  j["views"] = {{"count", h.views.size()},
                {"pixels", pixels},
                {"flipped", flipped},
                {"masked", masked_views},
                {"with_depth", with_depth},
                {"camera_plane_extent_m", Json::array({hi.x() - lo.x(), hi.y() - lo.y()})},
                {"off_plane_max_m", off_max},
                {"off_plane_rms_m", off_rms},
                {"grid", h.grid ? Json{{"rows", h.grid->rows},
                                       {"columns", h.grid->columns},
                                       {"holes", std::count(h.grid->index.begin(), h.grid->index.end(), -1)}}
                                : Json(nullptr)}};
  Json names = Json::array();
  for (const formats::SlabView& v : h.views) names.push_back(v.name);
  j["views"]["names"] = names;

  // Coverage of the focal plane: a raster over the footprints' bounding box.
  std::vector<std::vector<Vec2>> fps;
  Vec2 flo(1e300, 1e300), fhi(-1e300, -1e300);
  for (std::size_t i = 0; i < h.views.size(); ++i) {
    fps.push_back(footprint(lf, i));
    for (const Vec2& q : fps.back()) flo = flo.cwiseMin(q), fhi = fhi.cwiseMax(q);
  }
  if (fhi.x() > flo.x() && fhi.y() > flo.y()) {
    const int R = 200;
    int any = 0, all = 0;
    for (int y = 0; y < R; ++y)
      for (int x = 0; x < R; ++x) {
        const Vec2 q = flo + (fhi - flo).cwiseProduct(Vec2((x + 0.5) / R, (y + 0.5) / R));
        int n = 0;
        for (const auto& fp : fps) n += !fp.empty() && inside(fp, q);
        any += n > 0;
        all += n == static_cast<int>(fps.size());
      }
    const double cell = (fhi - flo).prod() / (R * R);
    j["focal_plane"] = {{"extent_m", Json::array({fhi.x() - flo.x(), fhi.y() - flo.y()})},
                        {"seen_by_any_m2", any * cell},
                        {"seen_by_all_m2", all * cell}};
  } else {
    j["focal_plane"] = nullptr;
  }
  j["memory"] = {{"mapped_bytes", lf.slab().file_bytes()}};
  const formats::SlabProvenance& b = h.provenance;
  j["build"] = {{"input", b.input}, {"input_type", b.input_type}, {"poses", b.poses}, {"gate", b.gate},
                {"forced", b.forced}, {"notes", b.notes}, {"lfsim_version", b.lfsim_version}};
  return j;
}

std::string slab_info_text(const Json& j) {
  std::ostringstream s;
  char buf[512];
  auto v3 = [](const Json& a) {
    char b[128];
    std::snprintf(b, sizeof b, "(%.4f, %.4f, %.4f)", a[0].get<double>(), a[1].get<double>(), a[2].get<double>());
    return std::string(b);
  };
  s << "light slab " << j["file"].get<std::string>() << "\n";
  const Json& p = j["planes"];
  s << "camera plane: origin " << v3(p["origin"]) << " m, normal " << v3(p["normal"]) << ", s axis " << v3(p["s_axis"])
    << "\n";
  std::snprintf(buf, sizeof buf, "focal plane: %.4f m from the camera plane (%s)", p["focal_depth_m"].get<double>(),
                p["focal_depth_source"].get<std::string>().c_str());
  s << buf;
  if (!p["depth_range_m"].is_null()) {
    std::snprintf(buf, sizeof buf, "; scene depth %.3f to %.3f m", p["depth_range_m"][0].get<double>(),
                  p["depth_range_m"][1].get<double>());
    s << buf;
  }
  s << "\n";
  const Json& v = j["views"];
  std::snprintf(buf, sizeof buf, "views: %d (%s), camera-plane extent %.4f x %.4f m", v["count"].get<int>(),
                v["grid"].is_null() ? "not a grid: barycentric over a triangulation"
                                    : (std::to_string(v["grid"]["rows"].get<int>()) + "x" +
                                       std::to_string(v["grid"]["columns"].get<int>()) + " grid" +
                                       (v["grid"]["holes"].get<int>() > 0
                                            ? " with " + std::to_string(v["grid"]["holes"].get<int>()) +
                                                  " holes (barycentric around them)"
                                            : std::string()))
                                          .c_str(),
                v["camera_plane_extent_m"][0].get<double>(), v["camera_plane_extent_m"][1].get<double>());
  s << buf << "\n";
  std::snprintf(buf, sizeof buf, "off the camera plane: max %.3f mm, rms %.3f mm%s", 1e3 * v["off_plane_max_m"].get<double>(),
                1e3 * v["off_plane_rms_m"].get<double>(),
                v["off_plane_max_m"].get<double>() > 0.01 ? " (a non-planar capture: rays are still looked up per view)" : "");
  s << buf << "\n";
  if (v["flipped"].get<int>() > 0) s << "mirror-facet views (flipped): " << v["flipped"].get<int>() << "\n";
  if (v["with_depth"].get<int>() > 0) s << "views with depth: " << v["with_depth"].get<int>() << "\n";
  if (!j["focal_plane"].is_null()) {
    const Json& f = j["focal_plane"];
    std::snprintf(buf, sizeof buf, "focal-plane coverage: %.4f m^2 seen by at least one view, %.4f m^2 by all (extent %.3f x %.3f m)",
                  f["seen_by_any_m2"].get<double>(), f["seen_by_all_m2"].get<double>(), f["extent_m"][0].get<double>(),
                  f["extent_m"][1].get<double>());
    s << buf << "\n";
  }
  s << "memory: " << (j["memory"]["mapped_bytes"].get<double>() / (1 << 20)) << " MiB mapped, "
    << v["pixels"].get<std::uint64_t>() << " pixels\n";
  const Json& b = j["build"];
  s << "built from: " << b["input"].get<std::string>() << " (" << b["input_type"].get<std::string>() << "), poses "
    << b["poses"].get<std::string>() << (b["forced"].get<bool>() ? ", FORCED past a failed gate" : "") << "\n";
  if (!b["gate"].empty()) s << gate_text(b["gate"]);
  for (const Json& n : b["notes"]) s << "note: " << n.get<std::string>() << "\n";
  return s.str();
}

void write_novel_view(const std::filesystem::path& path, const NovelView& v) {
  render::ImageBuffer im;
  im.resize(v.width, v.height, {"R", "G", "B"});
  for (std::size_t i = 0; i < v.rgb.size(); ++i) im.data[i] = v.rgb[i];
  render::write_image(path, im);
}

void write_coverage(const std::filesystem::path& path, const NovelView& v) {
  std::vector<std::uint16_t> s(v.coverage.begin(), v.coverage.end());
  render::write_png(path, v.width, v.height, 1, 8, s);
}

void write_depth(const std::filesystem::path& path, const NovelView& v) {
  if (v.depth.empty()) throw InputError(path.string() + ": this method computes no depth map (only --method depth does)");
  render::ImageBuffer im;
  im.resize(v.width, v.height, {"depth"});
  for (std::size_t i = 0; i < v.depth.size(); ++i) im.data[i] = v.depth[i];
  render::write_image(path, im);
}

}  // namespace lfsim::lightfield
