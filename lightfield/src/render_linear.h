// Internal to blend and depth: a pinhole output camera makes a pixel's ray,
// its camera-plane crossing and, for any plane parallel to the slab's, the
// plane point's pixel in an undistorted view linear forms of the homogeneous
// pixel p = (x, y, 1) (the same algebra as the quadrilinear kernel in
// render.cpp): the ray d = B p (B = R K^-1), w = n . d, st = (A_s p, A_t p) / w,
// and for the plane at depth D the view's pixel q ~ H p with
// H = K_i (R_i o + t_i) n^T B + (D - h) K_i R_i B (h: the output centre's
// height above the camera plane). The third component of H p is w times the
// point's depth in the view, so its sign (times w's) says whether the view
// sees the point in front of it.
#pragma once

#include <cmath>

#include "lfsim/lightfield/lightfield.h"

namespace lfsim::lightfield::detail {

class LinearCamera {
 public:
  LinearCamera(const LightField& lf, const CameraModel& cam, const Rigid3& T_world_cam) {
    const formats::SlabPlanes& pl = lf.planes();
    Mat3 Kinv = Mat3::Identity();
    Kinv(0, 0) = 1 / cam.fx;
    Kinv(1, 1) = 1 / cam.fy;
    Kinv(0, 2) = -cam.cx / cam.fx;
    Kinv(1, 2) = -cam.cy / cam.fy;
    B = T_world_cam.linear() * Kinv;
    o = T_world_cam.translation();
    const Vec3 rel = o - pl.origin;
    h = rel.dot(pl.normal);
    aw = B.transpose() * pl.normal;
    as = rel.dot(pl.s_axis) * aw - h * (B.transpose() * pl.s_axis);
    at = rel.dot(pl.t_axis) * aw - h * (B.transpose() * pl.t_axis);
  }
  // H = H0 + (D - h) H1 for view v (pinhole part only: valid for undistorted views).
  void homography_parts(const ViewData& v, Mat3* H0, Mat3* H1) const {
    Mat3 K = Mat3::Identity();
    K(0, 0) = v.camera.fx;
    K(1, 1) = v.camera.fy;
    K(0, 2) = v.camera.cx;
    K(1, 2) = v.camera.cy;
    *H0 = K * (v.R_cam_world * o + v.t_cam_world) * aw.transpose();
    *H1 = K * v.R_cam_world * B;
  }
  Mat3 homography(const ViewData& v, double depth) const {
    Mat3 H0, H1;
    homography_parts(v, &H0, &H1);
    return H0 + (depth - h) * H1;
  }

  Mat3 B;
  Vec3 o, aw, as, at;
  double h = 0;
};

// q = H p / (H p)_z for p = (x, y, 1); false when the point lies behind the
// view (w: the pixel's n . d).
inline bool apply_homography(const Mat3& H, double x, double y, double w, double* qx, double* qy) {
  const double hz = H(2, 0) * x + H(2, 1) * y + H(2, 2);
  if (!(hz * w > 0)) return false;
  const double ih = 1 / hz;
  *qx = (H(0, 0) * x + H(0, 1) * y + H(0, 2)) * ih;
  *qy = (H(1, 0) * x + H(1, 1) * y + H(1, 2)) * ih;
  return true;
}

}  // namespace lfsim::lightfield::detail
