// calibration.json as calibrate writes it (calib/src/output.cpp through
// lfsim_formats): a bundle result whose covariance is not finite must not
// be written as zero uncertainty. The null rule: null, status
// ill_conditioned, a note.
#include "lfsim/calib/internal/output.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "lfsim/core/json.h"

namespace lfsim::calib {
namespace {

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// One view, one estimated tag, one facet, intrinsics estimated: a state as
// calibrate() hands it to write_calibration_json, with finite covariances
// unless a test changes them.
struct OneViewState {
  Dataset ds;
  std::vector<ViewDetections> dets = std::vector<ViewDetections>(1);
  BundleResult ba;
  CalibrationState st;
  Rigid3 T = Rigid3::Identity();

  OneViewState() {
    const CameraModel cam = CameraModel::pinhole(640, 480, 600, 600);
    T.translation() = Vec3(0.1, 0.2, -1.0);

    ds.views.push_back({"v0", "images/v0.png", "/nowhere/images/v0.png", 0.01, std::nullopt});
    ds.markers.push_back({1, "tag36h11", 0.1, Rigid3::Identity()});
    ds.facet_count = 1;
    dets[0].view = "v0";

    ba.status = Status::kOk;
    ba.camera = cam;
    ba.camera_covariance = Eigen::Matrix<double, 9, 9>::Identity() * 1e-4;
    ba.T_world_cam = {T};
    Mat6 cv = Mat6::Identity() * 1e-6;
    ba.view_covariance = {cv};
    ba.view_status = {Status::kOk};
    ba.view_rms_px = {0.1};
    ba.T_world_tag = {Rigid3::Identity()};
    ba.tag_covariance = {Mat6::Zero()};
    ba.tag_status = {Status::kOk};
    ba.facets = {Plane{Vec3(0, 0, 1), 2.0}};
    Eigen::Matrix4d cf = Eigen::Matrix4d::Identity() * 1e-8;
    ba.facet_covariance = {cf};
    ba.facet_status = {Status::kOk};
    ba.rms_px = 0.1;
    ba.sigma_px = 1.0;
    ba.covariance_known = true;

    st.dataset = &ds;
    st.detections = &dets;
    st.camera = cam;
    st.intrinsics_estimated = true;
    st.intrinsics_status = Status::kOk;
    st.markers = ds.markers;
    ViewPose pose;
    pose.status = Status::kOk;
    pose.T_world_cam = T;
    pose.tags = 1;
    st.poses = {pose};
    st.view_notes = {""};
    st.facet_notes = {""};
    st.view_slot = {0};
    st.tag_slot = {0};
    st.facet_slot = {0};
    st.bundle = &ba;
  }
  OneViewState(const OneViewState&) = delete;

  Json write(const std::string& name) const {
    const fs::path file = fs::path(testing::TempDir()) / name / "calibration.json";
    fs::remove_all(file.parent_path());
    write_calibration_json(st, file, StageTimes{});
    return read_json_file(file);
  }
};

TEST(CalibrationOutput, NonFiniteCovarianceIsWrittenAsNullWithStatusAndNote) {
  OneViewState s;
  s.ba.camera_covariance(0, 0) = kNaN;
  s.ba.view_covariance[0](1, 1) = kNaN;  // in the rotation block
  s.ba.facet_covariance[0](3, 3) = std::numeric_limits<double>::infinity();
  const Json j = s.write("lfsim_calib_output_null_rule");

  const Json& v = j["views"][0];
  EXPECT_TRUE(v["covariance"].is_null()) << v.dump();
  EXPECT_TRUE(v["sigma_rotation_deg"].is_null()) << v.dump();
  EXPECT_TRUE(v["sigma_position_mm"].is_number()) << v.dump();  // its block is finite
  EXPECT_EQ(v["status"], "ill_conditioned");
  EXPECT_NE(v.value("note", "").find("not finite"), std::string::npos) << v.dump();
  EXPECT_FALSE(v["T_world_cam"].is_null());

  const Json& c = j["camera"];
  EXPECT_TRUE(c["covariance"].is_null());
  EXPECT_TRUE(c["sigma"]["fx"].is_null());
  EXPECT_EQ(c["sigma"]["fy"], 0.01);
  EXPECT_EQ(c["status"], "ill_conditioned");
  EXPECT_NE(c.value("note", "").find("covariance"), std::string::npos) << c.dump();

  const Json& f = j["facets"][0];
  EXPECT_TRUE(f["covariance"].is_null());
  EXPECT_TRUE(f["sigma_offset_mm"].is_null());
  EXPECT_TRUE(f["sigma_normal_deg"].is_number());
  EXPECT_EQ(f["status"], "ill_conditioned");
  EXPECT_NE(f.value("note", "").find("sigma_offset_mm"), std::string::npos) << f.dump();

  // The reader agrees: no covariance, and the status says why.
  const formats::Calibration r =
      formats::read_calibration(fs::path(testing::TempDir()) / "lfsim_calib_output_null_rule" / "calibration.json");
  EXPECT_FALSE(r.views[0].covariance.has_value());
  EXPECT_EQ(r.views[0].status, Status::kIllConditioned);
  EXPECT_FALSE(r.facets[0].covariance.has_value());
}


// Where the covariance step failed, or a block lies in the Jacobian's null
// space (BundleResult status kIllConditioned), BundleResult holds zeros for
// the covariance: they must reach calibration.json as null with a note, not
// as an exact estimate. An estimated tag keeps the bundle's status.
TEST(CalibrationOutput, UndeterminedCovarianceIsNullNotZero) {
  {
    OneViewState s;
    s.st.layout_estimated = true;  // tags are written when their layout was estimated
    s.st.gauge_tag_id = 7;         // some other tag fixes the frame
    s.ba.view_status[0] = Status::kIllConditioned;
    s.ba.view_covariance[0].setZero();
    s.ba.tag_status[0] = Status::kIllConditioned;
    s.ba.facet_status[0] = Status::kIllConditioned;
    s.ba.facet_covariance[0].setZero();
    const Json j = s.write("lfsim_calib_output_undetermined");
    const Json& v = j["views"][0];
    EXPECT_TRUE(v["covariance"].is_null()) << v.dump();
    EXPECT_TRUE(v["sigma_position_mm"].is_null()) << v.dump();
    EXPECT_EQ(v["status"], "ill_conditioned");
    EXPECT_NE(v.value("note", "").find("undetermined"), std::string::npos) << v.dump();
    EXPECT_FALSE(v["T_world_cam"].is_null());
    ASSERT_EQ(j["tags"].size(), 1u);
    EXPECT_EQ(j["tags"][0]["status"], "ill_conditioned") << j["tags"][0].dump();
    EXPECT_FALSE(j["tags"][0].contains("covariance") && !j["tags"][0]["covariance"].is_null());
    EXPECT_EQ(j["facets"][0]["status"], "ill_conditioned");
    EXPECT_TRUE(!j["facets"][0].contains("covariance") || j["facets"][0]["covariance"].is_null());
    EXPECT_TRUE(j["camera"]["covariance"].is_array());  // the camera's block was determined
  }
  {
    OneViewState s;
    s.ba.covariance_known = false;  // the covariance step failed as a whole
    s.ba.camera_covariance.setZero();
    const Json j = s.write("lfsim_calib_output_no_covariance");
    EXPECT_TRUE(j["camera"]["covariance"].is_null() || !j["camera"].contains("covariance")) << j["camera"].dump();
    EXPECT_EQ(j["camera"]["status"], "ill_conditioned");
    EXPECT_EQ(j["views"][0]["status"], "ill_conditioned");
    EXPECT_TRUE(j["views"][0]["covariance"].is_null());
  }
  {
    OneViewState s;  // a view the bundle adjustment left out (fewer than 4 usable corners)
    s.ba.view_status[0] = Status::kInsufficient;
    s.ba.view_covariance[0].setZero();
    const Json j = s.write("lfsim_calib_output_view_left_out");
    const Json& v = j["views"][0];
    EXPECT_EQ(v["status"], "insufficient") << v.dump();
    EXPECT_TRUE(v["covariance"].is_null()) << v.dump();
    EXPECT_TRUE(v["sigma_position_mm"].is_null()) << v.dump();
    EXPECT_NE(v.value("note", "").find("initial pose"), std::string::npos) << v.dump();
  }
  {
    OneViewState s;  // everything determined: stated as computed
    s.st.layout_estimated = true;
    s.st.gauge_tag_id = 7;
    const Json j = s.write("lfsim_calib_output_determined");
    EXPECT_EQ(j["views"][0]["status"], "ok");
    EXPECT_TRUE(j["views"][0]["covariance"].is_array());
    EXPECT_EQ(j["tags"][0]["status"], "ok");
  }
}

}  // namespace
}  // namespace lfsim::calib
