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

}  // namespace HWY_NAMESPACE
}  // namespace lfsim::render::aov_kernels
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace lfsim::render::aov_kernels {
HWY_EXPORT(CentreRays);
HWY_EXPORT(ToEmbree);
HWY_EXPORT(PlanePointsK);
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
}  // namespace lfsim::render::aov_kernels
#endif
