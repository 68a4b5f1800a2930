// The aov pass's exact SIMD kernels (aov_kernels.h). Each lane's operations
// are the scalar code's, in its order: a . b is (ax bx + ay by) + az bz, as
// Eigen evaluates a 3-vector dot product and each row of a 3x3 product.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "aov_kernels.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/highway.h>

#include <cstring>
#include <limits>

#include "aov_kernels.h"

HWY_BEFORE_NAMESPACE();
namespace lfsim::render::aov_kernels {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// (ax bx + ay by) + az bz
template <class V>
HWY_INLINE V dot3(V ax, V ay, V az, V bx, V by, V bz) {
  return hn::Add(hn::Add(hn::Mul(ax, bx), hn::Mul(ay, by)), hn::Mul(az, bz));
}

// Rays i .. n - 1 while a whole vector fits; returns the first not done.
template <class D>
HWY_INLINE int centre_dirs(D d, const double R[9], const double* dirs, int i, int n, const RayArrays& out) {
  using V = hn::Vec<D>;
  const int N = static_cast<int>(hn::Lanes(d));
  for (; i + N <= n; i += N) {
    V x, y, z;
    hn::LoadInterleaved3(d, dirs + 3 * i, x, y, z);
    hn::StoreU(dot3(hn::Set(d, R[0]), hn::Set(d, R[1]), hn::Set(d, R[2]), x, y, z), d, out.dx + i);
    hn::StoreU(dot3(hn::Set(d, R[3]), hn::Set(d, R[4]), hn::Set(d, R[5]), x, y, z), d, out.dy + i);
    // The third row as Eigen's R * d in rays_for_pixel_centres computes it
    // (vectors for the first two rows, scalars for the third):
    // R20 x + (R21 y + R22 z). tests/render/aov_arrays_test.cpp checks it.
    hn::StoreU(hn::Add(hn::Mul(hn::Set(d, R[6]), x), hn::Add(hn::Mul(hn::Set(d, R[7]), y), hn::Mul(hn::Set(d, R[8]), z))),
               d, out.dz + i);
  }
  return i;
}

void CentreRays(const double R[9], const double o[3], const double* dirs, const char* valid, int n,
                const RayArrays& out) {
  const hn::ScalableTag<double> d;
  const int N = static_cast<int>(hn::Lanes(d));
  int i = 0;
  for (; i + N <= n; i += N) {
    hn::StoreU(hn::Set(d, o[0]), d, out.ox + i);
    hn::StoreU(hn::Set(d, o[1]), d, out.oy + i);
    hn::StoreU(hn::Set(d, o[2]), d, out.oz + i);
    hn::StoreU(hn::Zero(d), d, out.tmin + i);
    hn::StoreU(hn::Set(d, std::numeric_limits<double>::infinity()), d, out.tmax + i);
  }
  for (; i < n; ++i) {
    out.ox[i] = o[0], out.oy[i] = o[1], out.oz[i] = o[2];
    out.tmin[i] = 0, out.tmax[i] = std::numeric_limits<double>::infinity();
  }
  i = centre_dirs(d, R, dirs, 0, n, out);
  centre_dirs(hn::CappedTag<double, 1>(), R, dirs, i, n, out);
  // Pixels without a preimage (rare: beyond the distortion's valid radius).
  std::memcpy(out.ok, valid, n);  // 0 or 1
  if (std::memchr(valid, 0, n))
    for (int k = 0; k < n; ++k)
      if (!valid[k]) out.dx[k] = 0, out.dy[k] = 0, out.dz[k] = 1;
}

void ToEmbree(const PacketRays& r, int count, RTCRayHit16& rh, int* valid) {
  const hn::ScalableTag<double> d;
  const hn::Rebind<float, decltype(d)> df;
  const hn::Rebind<int32_t, decltype(d)> di;
  const int N = static_cast<int>(hn::Lanes(d));
  const auto lane = hn::Iota(di, 0);
  const auto inv = hn::Set(di, -1);  // RTC_INVALID_GEOMETRY_ID
  for (int i = 0; i < 16; i += N) {
    const auto on = hn::And(hn::Lt(hn::Add(lane, hn::Set(di, i)), hn::Set(di, count)),
                            hn::Ne(hn::LoadU(di, r.ok + i), hn::Zero(di)));
    const auto m = hn::RebindMask(df, on);
    const auto put = [&](const double* src, float* dst, float off) {
      hn::StoreU(hn::IfThenElse(m, hn::DemoteTo(df, hn::LoadU(d, src + i)), hn::Set(df, off)), df, dst + i);
    };
    put(r.ox, rh.ray.org_x, 0.f);
    put(r.oy, rh.ray.org_y, 0.f);
    put(r.oz, rh.ray.org_z, 0.f);
    put(r.dx, rh.ray.dir_x, 0.f);
    put(r.dy, rh.ray.dir_y, 0.f);
    put(r.dz, rh.ray.dir_z, 1.f);
    put(r.tmin, rh.ray.tnear, 0.f);
    put(r.tmax, rh.ray.tfar, -1.f);
    hn::StoreU(hn::VecFromMask(di, on), di, valid + i);
    hn::StoreU(inv, di, reinterpret_cast<int32_t*>(rh.hit.geomID) + i);
    hn::StoreU(inv, di, reinterpret_cast<int32_t*>(rh.hit.instID[0]) + i);
  }
}

void PlanePointsK(const PacketRays& r, const float* tfar, const double c[4], PlanePoints& pp) {
  const hn::ScalableTag<double> d;
  const hn::Rebind<float, decltype(d)> df;
  using V = hn::Vec<decltype(d)>;
  const int N = static_cast<int>(hn::Lanes(d));
  const V inf = hn::Set(d, std::numeric_limits<double>::infinity());
  for (int i = 0; i < 16; i += N) {
    const V ox = hn::LoadU(d, r.ox + i), oy = hn::LoadU(d, r.oy + i), oz = hn::LoadU(d, r.oz + i);
    const V dx = hn::LoadU(d, r.dx + i), dy = hn::LoadU(d, r.dy + i), dz = hn::LoadU(d, r.dz + i);
    const V nx = hn::LoadU(d, pp.nx + i), ny = hn::LoadU(d, pp.ny + i), nz = hn::LoadU(d, pp.nz + i);
    const V denom = dot3(dx, dy, dz, nx, ny, nz);
    const V qx = hn::Sub(hn::LoadU(d, pp.p0x + i), ox), qy = hn::Sub(hn::LoadU(d, pp.p0y + i), oy),
            qz = hn::Sub(hn::LoadU(d, pp.p0z + i), oz);
    const V t_plane = hn::Div(dot3(qx, qy, qz, nx, ny, nz), denom);
    // denom != 0 && isfinite(t_plane) (NaN fails the comparison too)
    const auto use = hn::And(hn::Ne(denom, hn::Zero(d)), hn::Lt(hn::Abs(t_plane), inf));
    const V t = hn::IfThenElse(use, t_plane, hn::PromoteTo(d, hn::LoadU(df, tfar + i)));
    const V px = hn::Add(ox, hn::Mul(t, dx)), py = hn::Add(oy, hn::Mul(t, dy)), pz = hn::Add(oz, hn::Mul(t, dz));
    hn::StoreU(t, d, pp.t + i);
    hn::StoreU(px, d, pp.px + i);
    hn::StoreU(py, d, pp.py + i);
    hn::StoreU(pz, d, pp.pz + i);
    hn::StoreU(hn::Add(dot3(hn::Set(d, c[0]), hn::Set(d, c[1]), hn::Set(d, c[2]), px, py, pz), hn::Set(d, c[3])), d,
               pp.depth + i);
  }
}

// Lanes i .. i + N - 1 (all of them valid offsets).
template <class D>
HWY_INLINE void newton_lanes(D d, const SampleNewton& s, const double* off_x, const double* off_y, int i, double* out_x,
                             double* out_y, double* ok) {
  using V = hn::Vec<D>;
  using M = hn::Mask<D>;
  const V fx = hn::Set(d, s.fx), fy = hn::Set(d, s.fy);
  const V k1 = hn::Set(d, s.k1), k2 = hn::Set(d, s.k2), k3 = hn::Set(d, s.k3);
  const V p1 = hn::Set(d, s.p1), p2 = hn::Set(d, s.p2);
  const V one = hn::Set(d, 1.0), two = hn::Set(d, 2.0), three = hn::Set(d, 3.0), six = hn::Set(d, 6.0);
  const V inf = hn::Set(d, std::numeric_limits<double>::infinity());
  // target: unproject's arithmetic on pixel = centre + offset.
  const V tx = hn::Div(hn::Sub(hn::Add(hn::Set(d, s.x), hn::LoadU(d, off_x + i)), hn::Set(d, s.cx)), fx);
  const V ty = hn::Div(hn::Sub(hn::Add(hn::Set(d, s.y), hn::LoadU(d, off_y + i)), hn::Set(d, s.cy)), fy);
  // Seed: xy_c + J_inv (target - target_c), as Eigen's 2x2 product sums it.
  const V ax = hn::Sub(tx, hn::Set(d, s.tcx)), ay = hn::Sub(ty, hn::Set(d, s.tcy));
  V x = hn::Add(hn::Set(d, s.xcx), hn::Add(hn::Mul(hn::Set(d, s.J_inv[0]), ax), hn::Mul(hn::Set(d, s.J_inv[1]), ay)));
  V y = hn::Add(hn::Set(d, s.xcy), hn::Add(hn::Mul(hn::Set(d, s.J_inv[2]), ax), hn::Mul(hn::Set(d, s.J_inv[3]), ay)));
  V cost = inf;
  M live = hn::Eq(one, one), good = hn::Lt(one, one);
  for (int it = 0; it < 6 && !hn::AllFalse(d, live); ++it) {
    // CameraModel::distort with its Jacobian, term for term.
    const V x2 = hn::Mul(x, x), y2 = hn::Mul(y, y), xy2 = hn::Mul(hn::Mul(two, x), y);
    const V ss = hn::Add(x2, y2);
    const V radial = hn::Add(one, hn::Mul(ss, hn::Add(k1, hn::Mul(ss, hn::Add(k2, hn::Mul(ss, k3))))));
    const V dxv = hn::Add(hn::Add(hn::Mul(x, radial), hn::Mul(p1, xy2)), hn::Mul(p2, hn::Add(ss, hn::Mul(two, x2))));
    const V dyv = hn::Add(hn::Add(hn::Mul(y, radial), hn::Mul(p1, hn::Add(ss, hn::Mul(two, y2)))), hn::Mul(p2, xy2));
    const V dr = hn::Add(k1, hn::Mul(ss, hn::Add(hn::Mul(two, k2), hn::Mul(hn::Mul(ss, three), k3))));
    const V off = hn::Add(hn::Add(hn::Mul(xy2, dr), hn::Mul(hn::Mul(two, p1), x)), hn::Mul(hn::Mul(two, p2), y));
    const V j00 = hn::Add(hn::Add(hn::Add(radial, hn::Mul(hn::Mul(two, x2), dr)), hn::Mul(hn::Mul(two, p1), y)),
                          hn::Mul(hn::Mul(six, p2), x));
    const V j11 = hn::Add(hn::Add(hn::Add(radial, hn::Mul(hn::Mul(two, y2), dr)), hn::Mul(hn::Mul(six, p1), y)),
                          hn::Mul(hn::Mul(two, p2), x));
    const V fxv = hn::Sub(dxv, tx), fyv = hn::Sub(dyv, ty);
    const V ex = hn::Mul(fx, fxv), ey = hn::Mul(fy, fyv);
    const V c = hn::Add(hn::Mul(ex, ex), hn::Mul(ey, ey));
    const M falls = hn::Lt(c, cost);
    const M there = hn::And(falls, hn::Le(c, hn::Set(d, 1e-24)));
    good = hn::Or(good, hn::And(live, hn::And(there, hn::Lt(hn::Add(x2, y2), hn::Set(d, s.s_lim)))));
    const V det = hn::Sub(hn::Mul(j00, j11), hn::Mul(off, off));
    const M step = hn::And(hn::AndNot(there, falls), hn::And(hn::Ne(det, hn::Zero(d)), hn::Lt(hn::Abs(det), inf)));
    live = hn::And(live, step);
    cost = c;
    const V nx = hn::Sub(x, hn::Div(hn::Sub(hn::Mul(j11, fxv), hn::Mul(off, fyv)), det));
    const V ny = hn::Sub(y, hn::Div(hn::Sub(hn::Mul(j00, fyv), hn::Mul(off, fxv)), det));
    x = hn::IfThenElse(live, nx, x);
    y = hn::IfThenElse(live, ny, y);
  }
  hn::StoreU(x, d, out_x + i);
  hn::StoreU(y, d, out_y + i);
  hn::StoreU(hn::IfThenElseZero(good, one), d, ok + i);
}

void SampleNewtonK(const SampleNewton& s, const double* off_x, const double* off_y, int n, double* x, double* y,
                   double* ok) {
  const hn::ScalableTag<double> d;
  const int N = static_cast<int>(hn::Lanes(d));
  int i = 0;
  for (; i + N <= n; i += N) newton_lanes(d, s, off_x, off_y, i, x, y, ok);
  for (; i < n; ++i) newton_lanes(hn::CappedTag<double, 1>(), s, off_x, off_y, i, x, y, ok);
}

}  // namespace HWY_NAMESPACE
}  // namespace lfsim::render::aov_kernels
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace lfsim::render::aov_kernels {
HWY_EXPORT(CentreRays);
HWY_EXPORT(ToEmbree);
HWY_EXPORT(PlanePointsK);
HWY_EXPORT(SampleNewtonK);
void centre_rays(const double R[9], const double o[3], const double* dirs, const char* valid, int n,
                 const RayArrays& out) {
  HWY_DYNAMIC_DISPATCH(CentreRays)(R, o, dirs, valid, n, out);
}
void to_embree(const PacketRays& r, int count, RTCRayHit16& rh, int* valid) {
  HWY_DYNAMIC_DISPATCH(ToEmbree)(r, count, rh, valid);
}
void plane_points(const PacketRays& r, const float* tfar, const double c[4], PlanePoints& pp) {
  HWY_DYNAMIC_DISPATCH(PlanePointsK)(r, tfar, c, pp);
}
void sample_newton(const SampleNewton& s, const double* off_x, const double* off_y, int n, double* x, double* y,
                   double* ok) {
  HWY_DYNAMIC_DISPATCH(SampleNewtonK)(s, off_x, off_y, n, x, y, ok);
}
}  // namespace lfsim::render::aov_kernels
#endif
