// The aov pass's SIMD kernels (aov_kernels.cpp: Highway, run-time dispatch
// between SSE4, AVX2 and AVX-512 as path_wavefront_kernels.cpp does). Unlike
// the path tracer's, these are exact: every lane performs the scalar code's
// double operations in the same order, without fused multiply-adds (the file
// is compiled with -ffp-contract=off), so their results are bit-identical to
// it on every target: the rays of CameraSensor::rays_for_pixel_centres and the
// points of TriangleMesh::hit_point.
#pragma once

#include <embree3/rtcore.h>

#include "lfsim/render/base/sensor.h"

namespace lfsim::render::aov_kernels {

// World-frame pixel-centre rays from camera-frame unit directions (AoS, n of
// them): d = R * dirs[i] (R row-major) where valid[i], else +z; o, tmin 0 and
// tmax infinity for all.
void centre_rays(const double R[9], const double o[3], const double* dirs, const char* valid, int n,
                 const RayArrays& out);

// A 16-ray packet's rays in double precision, lane by lane (ok 0: no ray).
struct PacketRays {
  alignas(64) double ox[16], oy[16], oz[16], dx[16], dy[16], dz[16], tmin[16], tmax[16];
  alignas(64) int ok[16];
};

// Writes lanes 0 .. count - 1 of r into the packet as Embree reads it (floats,
// geomID and instID invalid) with valid[k] = -1 where r.ok[k], and every other
// lane inactive (valid 0, tfar -1). time, mask, id and flags are not written.
void to_embree(const PacketRays& r, int count, RTCRayHit16& rh, int* valid);

// The exact hit points of a packet on the planes of the triangles Embree hit:
// for each of the 16 lanes, TriangleMesh::hit_point of ray k with the
// triangle's first vertex p0 and unit normal n and Embree's distance tfar as
// the hint, and the depth z = c . p + cz (the third row of T_cam_world).
// Lanes that are not hits compute garbage, harmlessly.
struct PlanePoints {
  alignas(64) double p0x[16], p0y[16], p0z[16], nx[16], ny[16], nz[16];
  alignas(64) double t[16], px[16], py[16], pz[16], depth[16];
};
void plane_points(const PacketRays& r, const float* tfar, const double c[4], PlanePoints& pp);

// Newton on distort(xy) = target for the n samples of one pixel of a
// distorted camera (CameraSensor::rays_for_pixel_samples), newton_near's
// arithmetic lane by lane: target = ((x + ox - cx) / fx, (y + oy - cy) / fy)
// for the sample's offset (ox, oy); the seed xy_c + J_inv (target - target_c);
// at most 6 steps; done once the pixel-unit residual is at most 1e-12 px with
// x^2 + y^2 < s_lim; failed (ok 0) when the residual does not fall at a step,
// the Jacobian is singular or not finite, or 6 steps do not reach it
// (ok[i] 1 when done, 0 when failed).
struct SampleNewton {
  double fx, fy, cx, cy;
  double k1, k2, p1, p2, k3;
  double s_lim;
  double x, y;          // the pixel (its centre, film coordinates)
  double tcx, tcy;      // target_c: the centre's normalised distorted point
  double xcx, xcy;      // xy_c: its preimage
  double J_inv[4];      // row-major inverse Jacobian of distort at xy_c
};
void sample_newton(const SampleNewton& s, const double* off_x, const double* off_y, int n, double* x, double* y,
                   double* ok);

}  // namespace lfsim::render::aov_kernels
