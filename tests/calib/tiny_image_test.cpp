// Images too small to hold any tag (1 x 1, 2 x 2, 320 x 1 px: the AprilTag
// library crashed on images a few pixels high) are refused with an
// InputError naming the size and the minimum, and calibrate names the file.
#include <gtest/gtest.h>

#include <string>

#include "lfsim/calib/calibrate.h"
#include "lfsim/calib/detect.h"
#include "lfsim/core/error.h"
#include "scratch_dir.h"
#include "synth_dataset.h"

namespace lfsim::calib {
namespace {

GreyImage flat_image(int w, int h) {
  GreyImage im;
  im.width = w;
  im.height = h;
  im.linear.assign(static_cast<std::size_t>(w) * h, 0.5f);
  im.encoded.assign(static_cast<std::size_t>(w) * h, 128);
  return im;
}

std::string detect_error(const TagDetector& det, const GreyImage& im) {
  try {
    det.detect(im);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(TinyImage, DetectorRefusesImagesSmallerThanTheFamilysPattern) {
  DetectorOptions o;
  o.mirrored = true;  // the flipped pass must not see the image either
  const TagDetector det(o);
  // tag36h11 prints 10 x 10 cells (core/apriltag.h): no tag fits in fewer pixels.
  EXPECT_EQ(det.min_image_side(), 10);
  for (auto [w, h] : {std::pair{1, 1}, {2, 2}, {320, 1}, {1, 320}, {320, 2}, {9, 240}, {320, 9}}) {
    const std::string err = detect_error(det, flat_image(w, h));
    EXPECT_NE(err.find(std::to_string(w) + " x " + std::to_string(h) + " px"), std::string::npos) << err;
    EXPECT_NE(err.find("at least 10 x 10 px"), std::string::npos) << err;
  }
  // At the minimum the image is searched (a flat image holds no tag).
  EXPECT_TRUE(det.detect(flat_image(10, 10)).empty());
  EXPECT_TRUE(det.detect(flat_image(320, 10)).empty());
}

TEST(TinyImage, MinimumScalesWithDecimationAndFamily) {
  DetectorOptions o;
  o.decimate = 2;
  EXPECT_EQ(TagDetector(o).min_image_side(), 20);
  o.decimate = 1;
  o.family = "tagStandard41h12";  // 9 x 9 cells
  EXPECT_EQ(TagDetector(o).min_image_side(), 9);
  o.decimate = 1.5;
  const TagDetector det(o);
  EXPECT_EQ(det.min_image_side(), 14);  // ceil(9 * 1.5)
  EXPECT_NE(detect_error(det, flat_image(13, 100)).find("at least 14 x 14 px"), std::string::npos);
  EXPECT_TRUE(det.detect(flat_image(14, 14)).empty());
}

TEST(TinyImage, CalibrateNamesTheImage) {
  lfsim::test::ScratchDir dir("tiny_image_calibrate");
  for (auto [w, h] : {std::pair{1, 1}, {2, 2}, {320, 1}}) {
    const std::filesystem::path ds = dir.path() / ("ds_" + std::to_string(w) + "x" + std::to_string(h));
    const CameraModel cam = CameraModel::pinhole(w, h, 300, 300);
    test::write_synth_dataset(ds, cam, test::room_views(1, 0.5), test::room_tags(4, 0.16), {});
    CalibrateOptions opt;
    opt.quiet = true;
    opt.overlays = false;
    try {
      calibrate(ds, opt);
      ADD_FAILURE() << w << " x " << h << ": calibrate accepted the image";
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("view_000"), std::string::npos) << msg;
      EXPECT_NE(msg.find("too small"), std::string::npos) << msg;
    }
  }
}

}  // namespace
}  // namespace lfsim::calib
