// The built-in tag room rendered and run through the AprilTag 3 library's own
// detector (not lfsim's wrapper): every tag in view is found with its id, no
// other id appears, corner k of a detection is corner k of docs/design.md
// "Markers", and the corners agree with the true corners projected by the
// camera model once AprilTag's pixel convention is converted (docs/design.md
// "Pixels": x_at = x_cv + 0.5 at quad_decimate 1, measured here).
//
// The truth comes from the scene file's tag poses (the apriltag shapes'
// to_world = T_world_tag), not from the renderer.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <apriltag/apriltag.h>
#include <apriltag/common/zarray.h>
#include <apriltag/tag36h11.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lfsim/core/apriltag.h"
#include "lfsim/core/camera.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"
#include "lfsim/scenes/loader.h"

namespace lfsim::render {
namespace {

namespace fs = std::filesystem;

// sRGB transfer function (IEC 61966-2-1), written out here rather than taken
// from lfsim's image I/O.
double srgb_encode(double linear) {
  const double v = std::clamp(linear, 0.0, 1.0);
  return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1 / 2.4) - 0.055;
}

// 8-bit grey as a camera would store it: linear luminance, sRGB-encoded,
// rounded.
std::vector<std::uint8_t> to_grey8(const ImageBuffer& img, double* clipped_fraction) {
  const int r = img.channel("R"), g = img.channel("G"), b = img.channel("B");
  std::vector<std::uint8_t> out(static_cast<std::size_t>(img.width) * img.height);
  std::size_t clipped = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const double L = 0.2126 * img.at(r, x, y) + 0.7152 * img.at(g, x, y) + 0.0722 * img.at(b, x, y);
      clipped += L > 1.0;
      out[static_cast<std::size_t>(y) * img.width + x] =
          static_cast<std::uint8_t>(std::lround(255.0 * srgb_encode(L)));
    }
  *clipped_fraction = static_cast<double>(clipped) / out.size();
  return out;
}

struct TrueTag {
  int id = -1;
  double size = 0;
  std::array<Vec2, 4> corners_px;  // OpenCV convention, corner k of docs/design.md
  bool in_view = false;
  double shortest_side_px = 0;
};

// Tag poses from the scene file; corners projected by the sensor's camera
// model (core/camera.h), which ray generation uses too (and which
// GeometryTagroom checks against cv::projectPoints).
std::vector<TrueTag> true_tags(const fs::path& scene_file, const Sensor& sensor) {
  const CameraModel& cam = *sensor.camera_model();
  const Rigid3 T_cam_world = sensor.T_world_cam().inverse();
  const scenes::NodePtr root = scenes::load_scene_file(scene_file);
  std::vector<TrueTag> tags;
  for (const scenes::NodePtr& c : root->children) {
    if (c->category != "shape" || c->type != "apriltag") continue;
    EXPECT_EQ(c->get_string("family", "tag36h11"), "tag36h11");
    TrueTag t;
    t.id = static_cast<int>(c->get_integer("id", -1));
    t.size = c->get_float("size");
    Rigid3 T_world_tag;
    EXPECT_TRUE(to_rigid(c->get_transform("to_world", Mat4::Identity()), &T_world_tag, 1e-6));
    // docs/design.md "Markers": corner k in the tag frame (x right, y down).
    const double h = 0.5 * t.size;
    const Vec3 corners_tag[4] = {Vec3(-h, h, 0), Vec3(h, h, 0), Vec3(h, -h, 0), Vec3(-h, -h, 0)};
    const auto lib = tag_corners(t.size);
    t.in_view = true;
    for (int k = 0; k < 4; ++k) {
      EXPECT_LT((lib[k] - corners_tag[k]).norm(), 1e-15) << "lfsim::tag_corners differs from docs/design.md";
      const auto q = cam.project(T_cam_world * (T_world_tag * corners_tag[k]));
      if (!q) {
        t.in_view = false;
        continue;
      }
      t.corners_px[k] = *q;
      // Inside the image with a few pixels to spare for the detector.
      if (!(q->x() >= 2 && q->x() <= cam.width - 3 && q->y() >= 2 && q->y() <= cam.height - 3)) t.in_view = false;
    }
    t.shortest_side_px = 1e9;
    for (int k = 0; k < 4; ++k)
      t.shortest_side_px = std::min(t.shortest_side_px, (t.corners_px[(k + 1) % 4] - t.corners_px[k]).norm());
    tags.push_back(t);
  }
  return tags;
}

struct Detection {
  int id = -1;
  int hamming = 0;
  double margin = 0;
  std::array<Vec2, 4> p_raw;  // as the library reports them
};

// The AprilTag 3 library, configured as docs/design.md's detector wrapper does at
// decimation 1. RAII for the C objects.
std::vector<Detection> detect(const std::vector<std::uint8_t>& grey, int width, int height) {
  std::unique_ptr<apriltag_family_t, void (*)(apriltag_family_t*)> family(tag36h11_create(), tag36h11_destroy);
  std::unique_ptr<apriltag_detector_t, void (*)(apriltag_detector_t*)> detector(apriltag_detector_create(),
                                                                                apriltag_detector_destroy);
  apriltag_detector_add_family(detector.get(), family.get());
  detector->quad_decimate = 1;
  detector->quad_sigma = 0;
  detector->refine_edges = 1;
  detector->nthreads = 2;
  // The library reads only through the struct (Debian's libapriltag does not
  // export the image_u8_* helpers), so it may wrap our buffer.
  image_u8_t im{width, height, width, const_cast<std::uint8_t*>(grey.data())};
  std::unique_ptr<zarray_t, void (*)(zarray_t*)> dets(apriltag_detector_detect(detector.get(), &im),
                                                      apriltag_detections_destroy);
  std::vector<Detection> out;
  for (int i = 0; i < zarray_size(dets.get()); ++i) {
    apriltag_detection_t* d = nullptr;
    zarray_get(dets.get(), i, &d);
    Detection det;
    det.id = d->id;
    det.hamming = d->hamming;
    det.margin = d->decision_margin;
    for (int k = 0; k < 4; ++k) det.p_raw[k] = Vec2(d->p[k][0], d->p[k][1]);
    out.push_back(det);
  }
  std::sort(out.begin(), out.end(), [](const Detection& a, const Detection& b) { return a.id < b.id; });
  return out;
}

void write_picture(const fs::path& path, const std::vector<std::uint8_t>& grey, int width, int height,
                   const std::vector<Detection>& dets, const std::vector<TrueTag>& truth) {
  cv::Mat g(height, width, CV_8UC1, const_cast<std::uint8_t*>(grey.data()));
  cv::Mat pic;
  cv::cvtColor(g, pic, cv::COLOR_GRAY2BGR);
  // Drawing with 4 fractional bits: OpenCV pixel centres, corners converted.
  const int shift = 4;
  const auto pt = [&](const Vec2& p) { return cv::Point(std::lround(p.x() * 16), std::lround(p.y() * 16)); };
  for (const TrueTag& t : truth)
    for (int k = 0; k < 4; ++k) cv::circle(pic, pt(t.corners_px[k]), 5 * 16, cv::Scalar(255, 160, 0), 1, cv::LINE_AA, shift);
  const cv::Scalar edge_colour[4] = {{0, 0, 255}, {0, 200, 0}, {255, 0, 0}, {0, 200, 255}};
  for (const Detection& d : dets) {
    std::array<Vec2, 4> p;
    for (int k = 0; k < 4; ++k) p[k] = d.p_raw[k] - Vec2(0.5, 0.5);
    for (int k = 0; k < 4; ++k)
      cv::line(pic, pt(p[k]), pt(p[(k + 1) % 4]), edge_colour[k], 1, cv::LINE_AA, shift);
    cv::circle(pic, pt(p[0]), 3 * 16, cv::Scalar(0, 0, 255), cv::FILLED, cv::LINE_AA, shift);
    const Vec2 c = 0.25 * (p[0] + p[1] + p[2] + p[3]);
    cv::putText(pic, std::to_string(d.id), cv::Point(static_cast<int>(c.x()) - 8, static_cast<int>(c.y()) + 6),
                cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 255), 2, cv::LINE_AA);
  }
  cv::putText(pic, "detected quad: edge k->k+1 red, green, blue, yellow; dot = corner 0; circles = truth",
              cv::Point(10, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 255), 1, cv::LINE_AA);
  ASSERT_TRUE(cv::imwrite(path.string(), pic)) << path;
}

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Inverse of the camera's encoding, as calibration does with the encoding
// dataset.json states (docs/design.md "Images"), requantised to the 8 bits the
// detector takes.
std::vector<std::uint8_t> linearise8(const std::vector<std::uint8_t>& srgb) {
  std::array<std::uint8_t, 256> lut;
  for (int v = 0; v < 256; ++v) {
    const double e = v / 255.0;
    const double l = e <= 0.04045 ? e / 12.92 : std::pow((e + 0.055) / 1.055, 2.4);
    lut[v] = static_cast<std::uint8_t>(std::lround(255.0 * l));
  }
  std::vector<std::uint8_t> out(srgb.size());
  for (std::size_t i = 0; i < srgb.size(); ++i) out[i] = lut[srgb[i]];
  return out;
}

struct CornerStats {
  Vec2 raw_offset = Vec2::Zero();  // mean of raw library corner - true corner
  double median = NAN, max = NAN;  // |converted - true|
  double inward = NAN;             // mean displacement toward the tag centre (> 0: quad too small)
  int n = 0;
};

// Ids: all tags in view found, nothing else, each once, without bit errors.
void check_ids(const std::vector<Detection>& dets, const std::vector<TrueTag>& truth, const char* label) {
  std::set<int> known, seen;
  for (const TrueTag& t : truth) known.insert(t.id);
  for (const Detection& d : dets) {
    EXPECT_TRUE(known.count(d.id)) << label << ": detected id " << d.id << " is not in the scene";
    EXPECT_TRUE(seen.insert(d.id).second) << label << ": id " << d.id << " detected twice";
    EXPECT_EQ(d.hamming, 0) << label << ": id " << d.id << " decoded with bit errors";
  }
  // In view: all four corners inside the image; shortest side >= 20 px
  // (docs/design.md's rule for detection tests).
  for (const TrueTag& t : truth) {
    if (t.in_view && t.shortest_side_px >= 20) {
      EXPECT_TRUE(seen.count(t.id)) << label << ": tag " << t.id << " is in view (shortest side "
                                    << t.shortest_side_px << " px) but was not detected";
    }
  }
}

// Corner k of each detection against true corner k (never reordered);
// converted = raw - (0.5, 0.5) (docs/design.md "Pixels").
CornerStats compare_corners(const std::vector<Detection>& dets, const std::vector<TrueTag>& truth,
                            const char* label, double max_corner_error) {
  std::map<int, const TrueTag*> by_id;
  for (const TrueTag& t : truth) by_id[t.id] = &t;
  CornerStats st;
  std::vector<double> err;
  double inward = 0;
  std::printf("[AprilTag %s] per-corner error after conversion, corners 0..3:\n", label);
  for (const Detection& d : dets) {
    if (!by_id.count(d.id)) continue;
    const TrueTag& t = *by_id[d.id];
    const Vec2 centre = 0.25 * (t.corners_px[0] + t.corners_px[1] + t.corners_px[2] + t.corners_px[3]);
    std::printf("  id %2d (size %.2f m, shortest side %5.1f px, margin %5.1f):", d.id, t.size,
                t.shortest_side_px, d.margin);
    for (int k = 0; k < 4; ++k) {
      st.raw_offset += d.p_raw[k] - t.corners_px[k];
      const Vec2 cv_px = d.p_raw[k] - Vec2(0.5, 0.5);
      const double e = (cv_px - t.corners_px[k]).norm();
      err.push_back(e);
      inward += (cv_px - t.corners_px[k]).dot((centre - t.corners_px[k]).normalized());
      ++st.n;
      std::printf(" %.3f", e);
      // The nearest true corner must be corner k itself.
      for (int m = 0; m < 4; ++m) {
        if (m != k) {
          EXPECT_LT(e, (cv_px - t.corners_px[m]).norm())
              << label << ": id " << d.id << ": detection p[" << k << "] is nearer true corner " << m;
        }
      }
      EXPECT_LT(e, max_corner_error) << label << ": id " << d.id << " corner " << k << " at (" << cv_px.x()
                                     << ", " << cv_px.y() << "), true (" << t.corners_px[k].x() << ", "
                                     << t.corners_px[k].y() << ")";
    }
    std::printf(" px\n");
  }
  if (st.n == 0) return st;
  st.raw_offset /= st.n;
  st.inward = inward / st.n;
  st.median = median(err);
  st.max = *std::max_element(err.begin(), err.end());
  std::printf("[AprilTag %s] %d corners: mean raw library corner - projected true corner: dx = %+.4f px, "
              "dy = %+.4f px; after conversion: median %.4f px, max %.4f px, mean inward %+.4f px\n",
              label, st.n, st.raw_offset.x(), st.raw_offset.y(), st.median, st.max, st.inward);
  return st;
}

// Accuracy (measured on this scene with 16 spp path tracing, and checked
// with 64 spp direct lighting and with the distortion removed):
//  - on the sRGB image the library's edge refinement (squared differences of
//    nearest-pixel samples) sees the gamma-compressed edge ramp and places
//    the edge on the dark side: every quad comes out ~0.18 px too small
//    (median error ~0.22 px). The mean offset over all corners cancels that
//    by symmetry and stays at +0.5.
//  - on the linearised image the quad size is right (mean inward ~-0.04 px)
//    and the median error is ~0.10 px (0.085 px at 64 spp, the same without
//    distortion): the detector's own floor on 25-55 px tags; the renderer's
//    geometry is exact to 1e-12 px (GeometryTagroom).
// A median below 0.08 px is out of this detector's reach on either image,
// so the bounds below sit above the measured values, with margin.
TEST(AprilTagDetection, TagroomTagsFoundWithExactCornersInDesignOrder) {
  const auto t0 = std::chrono::steady_clock::now();
  auto scene = load_scene("tagroom");  // the file's 16 spp, auto integrator
  ASSERT_NE(scene->sensor().camera_model(), nullptr);
  const int W = scene->sensor().film.width, H = scene->sensor().film.height;
  ASSERT_EQ(W, 1280);
  ASSERT_EQ(H, 960);
  RenderOptions opts;
  opts.threads = 2;
  opts.progress = false;
  opts.quiet = true;
  const RenderResult r = render(*scene, opts);
  double clipped = 0;
  const std::vector<std::uint8_t> grey = to_grey8(r.image, &clipped);
  const std::vector<std::uint8_t> grey_linear = linearise8(grey);
  const auto t1 = std::chrono::steady_clock::now();
  const std::vector<Detection> dets = detect(grey, W, H);
  const std::vector<Detection> dets_linear = detect(grey_linear, W, H);
  const auto t2 = std::chrono::steady_clock::now();
  const std::vector<TrueTag> truth = true_tags(scenes::builtin_scene_path("tagroom"), scene->sensor());
  std::printf("[AprilTag] rendered with %s, %d spp in %.1f s (%s); %.2f %% of pixels clip; detector %.2f s for "
              "two images; %zu detections (sRGB), %zu (linearised)\n",
              r.integrator.c_str(), scene->sensor().sampler.sample_count,
              std::chrono::duration<double>(t1 - t0).count(), r.reason.c_str(), 100 * clipped,
              std::chrono::duration<double>(t2 - t1).count(), dets.size(), dets_linear.size());

  const fs::path picture = fs::path(::testing::TempDir()) / "apriltag_detections_tagroom.png";
  write_picture(picture, grey, W, H, dets, truth);
  std::printf("[AprilTag] picture of the detections (sRGB image): %s\n", picture.c_str());

  int in_view = 0;
  for (const TrueTag& t : truth) in_view += t.in_view;
  ASSERT_EQ(truth.size(), 14u);
  EXPECT_EQ(in_view, 14) << "the tag room is built so that all 14 tags are in view";
  EXPECT_LT(clipped, 0.01) << "the exposure clips too much of the image";

  check_ids(dets, truth, "sRGB");
  check_ids(dets_linear, truth, "linearised");
  const CornerStats srgb = compare_corners(dets, truth, "sRGB", 1.0);
  const CornerStats lin = compare_corners(dets_linear, truth, "linearised", 0.5);
  ASSERT_GT(srgb.n, 0);
  ASSERT_GT(lin.n, 0);

  // The library's pixel convention, measured: x_at = x_cv + 0.5.
  EXPECT_NEAR(srgb.raw_offset.x(), 0.5, 0.05);
  EXPECT_NEAR(srgb.raw_offset.y(), 0.5, 0.05);
  EXPECT_NEAR(lin.raw_offset.x(), 0.5, 0.05);
  EXPECT_NEAR(lin.raw_offset.y(), 0.5, 0.05);

  // Converted corners against the truth (see the measurements above).
  EXPECT_LT(lin.median, 0.15);
  EXPECT_LT(std::abs(lin.inward), 0.08) << "the detected quads are too small or too large: tag size or pattern";
  EXPECT_LT(srgb.median, 0.3);
}

}  // namespace
}  // namespace lfsim::render
