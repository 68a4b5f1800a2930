// Kalibr's AprilGrid in a simulated capture (scene aprilgrid, rig
// aprilgrid-handheld): the rendered tags found by the AprilTag 3 library
// (with Kalibr's 2-bit-border tag36h11, defined here from Kalibr's layout:
// the quad 10 bits across, the 6 x 6 code bits 2 in from its edge) at the
// corners truth.json gives; and `lfsim calibrate` + `verify` on a few views,
// the grid being the dataset's known tag layout.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <vector>

#include <apriltag/apriltag.h>
#include <apriltag/common/zarray.h>
#include <apriltag/tag36h11.h>

#include "lfsim/core/json.h"
#include "lfsim/core/transform.h"
#include "lfsim/render/image_io.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

namespace lfsim::sim {
namespace {

namespace fs = std::filesystem;
using test::run_lfsim;
using test::ScratchDir;

// Six poses of the built-in rig aprilgrid-handheld (its views 2, 6, 13, 17,
// 21, 28): tilts up to 40 deg, at 0.55 and 0.95 m, rolled.
std::string rig_text(const std::string& dataset) {
  std::ifstream in(std::string(LFSIM_TEST_DATA) + "/../../sim/rigs/aprilgrid-handheld.yaml");
  std::vector<std::string> poses;
  for (std::string line; std::getline(in, line);)
    if (line.rfind("    - {position:", 0) == 0) poses.push_back(line);
  EXPECT_EQ(poses.size(), 30u);
  std::string text = "scene: aprilgrid\nrender: {spp: 4, integrator: direct, seed: 3}\n" + dataset +
                     "path:\n  type: poses\n  poses:\n";
  for (int i : {2, 6, 13, 17, 21, 28}) text += poses.at(i) + "\n";
  return text;
}

fs::path simulate(const fs::path& dir, const std::string& rig) {
  std::ofstream(dir / "rig.yaml") << rig;
  const auto r = run_lfsim({"simulate", (dir / "rig.yaml").string(), "-o", (dir / "ds").string(), "-q"}, dir);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return dir / "ds";
}

std::vector<std::uint8_t> grey(const fs::path& png, int* w, int* h) {
  const render::ImageBuffer img = render::read_image(png, /*raw=*/true);
  *w = img.width;
  *h = img.height;
  std::vector<std::uint8_t> g(static_cast<std::size_t>(img.width) * img.height);
  const bool one = img.channels.size() == 1;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      double v = 0;
      for (int c = 0; c < 3; ++c) v += (c == 1 ? 0.587 : c == 0 ? 0.299 : 0.114) * img.at(one ? 0 : c, x, y);
      g[static_cast<std::size_t>(y) * img.width + x] = static_cast<std::uint8_t>(std::lround(255 * v));
    }
  return g;
}

struct Found {
  int id;
  std::array<Vec2, 4> cv;  // OpenCV pixel convention (x_at - 0.5), library order
};

// The AprilTag 3 detector with tag36h11's codes; `kalibr_border`: the quad is
// Kalibr's 10 bits (2-bit black border) instead of AprilTag 3's 8.
std::vector<Found> detect(const std::vector<std::uint8_t>& g, int w, int h, bool kalibr_border) {
  std::unique_ptr<apriltag_family_t, void (*)(apriltag_family_t*)> fam(tag36h11_create(), tag36h11_destroy);
  if (kalibr_border) {
    fam->width_at_border = 10;
    fam->total_width = 12;
    for (uint32_t i = 0; i < fam->nbits; ++i) fam->bit_x[i] += 1, fam->bit_y[i] += 1;
  }
  std::unique_ptr<apriltag_detector_t, void (*)(apriltag_detector_t*)> det(apriltag_detector_create(),
                                                                          apriltag_detector_destroy);
  apriltag_detector_add_family(det.get(), fam.get());
  det->quad_decimate = 1;
  det->refine_edges = 1;
  det->nthreads = 2;
  image_u8_t im{w, h, w, const_cast<std::uint8_t*>(g.data())};
  std::unique_ptr<zarray_t, void (*)(zarray_t*)> dets(apriltag_detector_detect(det.get(), &im),
                                                      apriltag_detections_destroy);
  std::vector<Found> out;
  for (int i = 0; i < zarray_size(dets.get()); ++i) {
    apriltag_detection_t* d = nullptr;
    zarray_get(dets.get(), i, &d);
    Found f{d->id, {}};
    for (int k = 0; k < 4; ++k) f.cv[k] = Vec2(d->p[k][0] - 0.5, d->p[k][1] - 0.5);
    out.push_back(f);
  }
  return out;
}

TEST(AprilGridRig, DetectedCornersMatchTruthAndCalibrateVerifies) {
  const ScratchDir dir("aprilgrid_rig");
  const fs::path ds = simulate(dir.path(), rig_text("dataset: {intrinsics: false, marker_map: true}\n"));
  // The grid's 36 tags are the dataset's marker map, with their poses.
  const Json dataset = read_json_file(ds / "dataset.json");
  ASSERT_EQ(dataset.at("markers").at("tags").size(), 36u);
  EXPECT_EQ(dataset.at("markers").at("family"), "tag36h11b2");
  const Json truth = read_json_file(ds / "truth.json");
  ASSERT_EQ(truth.at("tags").size(), 36u);
  for (int i = 0; i < 36; ++i) EXPECT_EQ(truth.at("tags")[i].at("id").get<int>(), i);

  // Eligible observations (all corners visible, shortest side >= 20 px) by view.
  std::map<std::string, std::map<int, std::array<Vec2, 4>>> eligible;
  for (const Json& o : truth.at("observations")) {
    bool all = true;
    for (int k = 0; k < 4; ++k) all = all && o.at("visible")[k].get<bool>();
    if (!all || o.at("shortest_side_px").get<double>() < 20) continue;
    std::array<Vec2, 4> c;
    for (int k = 0; k < 4; ++k) c[k] = Vec2(o.at("corners_px")[k][0].get<double>(), o.at("corners_px")[k][1].get<double>());
    eligible[o.at("view").get<std::string>()][o.at("tag").get<int>()] = c;
  }
  std::vector<double> errors;
  int n_eligible = 0, n_found = 0, stray = 0, standard_found = 0;
  for (const Json& v : dataset.at("views")) {
    const std::string name = v.at("name").get<std::string>();
    int w = 0, h = 0;
    const auto g = grey(ds / v.at("image").get<std::string>(), &w, &h);
    const auto& want = eligible[name];
    n_eligible += static_cast<int>(want.size());
    const int found_before = n_found;
    std::vector<double> missed_r;  // radius from the image centre of missed tags
    std::map<int, bool> hit;
    for (const Found& f : detect(g, w, h, true)) {
      const auto it = want.find(f.id);
      if (it == want.end()) {
        // A tag cut by the image border or under 20 px may be found too; an
        // id not in this view's truth at all is a false detection.
        bool observed = false;
        for (const Json& o : truth.at("observations"))
          observed = observed || (o.at("view") == name && o.at("tag").get<int>() == f.id);
        stray += !observed;
        continue;
      }
      ++n_found;
      hit[f.id] = true;
      for (int k = 0; k < 4; ++k) errors.push_back((f.cv[k] - it->second[k]).norm());
    }
    for (const auto& [id, c] : want)
      if (!hit.count(id)) missed_r.push_back((0.25 * (c[0] + c[1] + c[2] + c[3]) - Vec2(0.5 * w, 0.5 * h)).norm());
    std::string radii;
    for (double r : missed_r) radii += " " + std::to_string(static_cast<int>(r));
    std::printf("[aprilgrid] %s: %d of %zu eligible found; missed at radius (px):%s\n", name.c_str(),
                n_found - found_before, want.size(), radii.c_str());
    // AprilTag 3's own tag36h11 (1-bit border) decodes none of Kalibr's tags.
    standard_found += static_cast<int>(detect(g, w, h, false).size());
  }
  ASSERT_FALSE(errors.empty());
  std::sort(errors.begin(), errors.end());
  const double median = errors[errors.size() / 2], p95 = errors[errors.size() * 95 / 100];
  std::printf("[aprilgrid] %d of %d eligible tags found in 6 views, %d stray; corner error median %.3f px, "
              "95%% %.3f px, max %.3f px; standard tag36h11 found %d\n",
              n_found, n_eligible, stray, median, p95, errors.back(), standard_found);
  // Measured (4 spp, direct): 185 of 192 found, 0 stray; corner error median
  // 0.22 px, 95 % 0.45 px, max 0.75 px; the standard family decodes none.
  // The misses are not at the image's rim: they sit in the two views where
  // the board is seen small and turned in the image (views 2 and 3, 2 and 5
  // misses; more with more roll, and not fewer at 32 spp). Likely (not
  // checked further) because at ~25 px a tag's black square and the corner
  // squares touching its corners merge into one region in the AprilTag 3
  // library's segmentation, so no quad is fitted.
  EXPECT_GE(n_eligible, 150);
  EXPECT_GE(n_found, n_eligible * 90 / 100);
  EXPECT_EQ(stray, 0);
  EXPECT_LE(standard_found, 3);  // AprilTag 3's 1-bit-border tag36h11 decodes (almost) none
  EXPECT_LT(median, 0.3);
  EXPECT_LT(p95, 0.6);

  // Calibrate (intrinsics unknown, the grid's layout known) and verify.
  const fs::path logs = dir.path() / "logs";
  auto r = run_lfsim({"calibrate", ds.string(), "-q", "--no-overlays"}, logs);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Measured: focal error 0.007 %, rotation max 0.014 deg, translation max
  // 0.16 mm, recall 185 / 192 (the misses above); thresholds 3 to 14 times those.
  r = run_lfsim({"verify", ds.string(), "--threshold", "focal_percent_max=0.1", "--threshold",
                 "translation_mm_max=1", "--threshold", "rotation_deg_max=0.05", "--threshold", "recall_min=0.9"},
                logs);
  const Json ver = read_json_file(ds / "verification.json");
  std::printf("[aprilgrid] calibrate + verify, 6 views: focal error %.4f %%, rotation median %.4f deg (max %.4f), "
              "translation median %.3f mm (max %.3f)\n",
              ver["intrinsics"]["focal_error_percent"].get<double>(), ver["poses"]["rotation_deg"]["median"].get<double>(),
              ver["poses"]["rotation_deg"]["max"].get<double>(), ver["poses"]["translation_mm"]["median"].get<double>(),
              ver["poses"]["translation_mm"]["max"].get<double>());
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
}

}  // namespace
}  // namespace lfsim::sim
