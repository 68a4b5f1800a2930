// verify --detections with another detector's corners: OpenCV's ArUco
// (DICT_APRILTAG_36h11) on synthesised views, its corners written as ArUco
// numbers them. Read with --corner-order aruco they match truth; read in
// lfsim's order every corner lands on a neighbouring one (a whole side
// away), so none matches. This measures the order mapping the option
// applies, independently of it.
#include <cmath>
#include <cstdio>
#include <fstream>

#include <gtest/gtest.h>

#include <opencv2/aruco.hpp>
#include <opencv2/imgcodecs.hpp>

#include "lfsim/calib/verify.h"
#include "scratch_dir.h"
#include "synth_dataset.h"

namespace lfsim::calib {
namespace {

namespace fs = std::filesystem;

TEST(VerifyExternal, ArucoCornersMatchTruthOnlyInTheirOwnOrder) {
  const lfsim::test::ScratchDir scratch("verify_ext_aruco");
  const fs::path& dir = scratch.path();
  CameraModel cam = CameraModel::pinhole(1280, 960, 820, 820);
  const auto tags = test::room_tags(12, 0.16);
  const auto views = test::room_views(2, 1.2);
  test::SynthDatasetOptions o;
  o.image.samples = 4;
  test::write_synth_dataset(dir, cam, views, tags, o);

  // ArUco's corners as an OpenCV pipeline writes them (CSV, OpenCV pixels).
  cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_APRILTAG_36h11);
  cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  std::string csv = "view,tag,x0,y0,x1,y1,x2,y2,x3,y3\n";
  int detections = 0;
  for (const test::SynthView& v : views) {
    const cv::Mat img = cv::imread((dir / "images" / (v.name + ".png")).string(), cv::IMREAD_GRAYSCALE);
    std::vector<std::vector<cv::Point2f>> corners;
    std::vector<int> ids;
    cv::aruco::detectMarkers(img, dict, corners, ids, params);
    for (std::size_t i = 0; i < ids.size(); ++i) {
      csv += v.name + ".png," + std::to_string(ids[i]);
      for (const cv::Point2f& p : corners[i]) csv += "," + std::to_string(p.x) + "," + std::to_string(p.y);
      csv += "\n";
      ++detections;
    }
  }
  ASSERT_GE(detections, 8);
  const fs::path file = scratch.write("aruco.csv", csv);

  VerifyOptions vo;
  vo.quiet = true;
  vo.output_dir = dir / "aruco_order";
  vo.external.detections = file;
  vo.external.corner_order = formats::CornerOrder::kAruco;
  const VerifyResult r = verify(dir, vo);
  const Json& d = r.verification["detection"];
  std::printf("[verify external] ArUco corners, aruco order: recall %d / %d, false %d, corner error median %.3f px\n",
              d["recalled"].get<int>(), d["eligible"].get<int>(), d["false_detections"].get<int>(),
              d["corner_error_px"]["refined_median"].get<double>());
  EXPECT_EQ(d["false_detections"], 0) << r.table;
  EXPECT_GE(d["recall"].get<double>(), 0.9) << r.table;
  EXPECT_LT(d["corner_error_px"]["refined_median"].get<double>(), 0.5) << r.table;
  EXPECT_TRUE(r.passed) << r.table;
  EXPECT_EQ(r.verification["external_detections"]["corner_order"], "aruco");

  vo.output_dir = dir / "lfsim_order";
  vo.external.corner_order = formats::CornerOrder::kLfsim;
  const VerifyResult wrong = verify(dir, vo);
  EXPECT_EQ(wrong.verification["detection"]["false_detections"], detections) << wrong.table;
  EXPECT_FALSE(wrong.passed);
}

}  // namespace
}  // namespace lfsim::calib
