// The batched path tracer's SIMD kernels (path_wavefront.h): one bounce of
// diffuse shading with next-event estimation, and the sampler's scrambles.
// Highway compiles them for each x86 target it knows (SSE4, AVX2, AVX-512,
// over the SSE2 baseline) and dispatches to the best one the CPU has, so a
// vector holds 4, 8 or 16 paths. Each lane's arithmetic is the same whatever
// the other lanes hold (no reductions across lanes), so an image does not
// depend on how paths are batched; it can differ in the last bits between
// targets (fused multiply-adds on AVX2 and AVX-512, Highway's sin / cos).
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "path_wavefront_kernels.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/highway.h>
#include <hwy/contrib/math/math-inl.h>

#include <cstdint>

#include "path_wavefront.h"

HWY_BEFORE_NAMESPACE();
namespace lfsim::render::wavefront {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using DF = hn::ScalableTag<float>;
using DI = hn::RebindToSigned<DF>;
using DU = hn::RebindToUnsigned<DF>;
using VF = hn::Vec<DF>;
using VI = hn::Vec<DI>;
using VU = hn::Vec<DU>;
using MF = hn::Mask<DF>;

struct V3 {
  VF x, y, z;
};
HWY_INLINE V3 load3(const float* x, const float* y, const float* z, int i) {
  const DF d;
  return {hn::LoadU(d, x + i), hn::LoadU(d, y + i), hn::LoadU(d, z + i)};
}
HWY_INLINE VF dot(const V3& a, const V3& b) { return hn::MulAdd(a.x, b.x, hn::MulAdd(a.y, b.y, hn::Mul(a.z, b.z))); }
HWY_INLINE V3 sub(const V3& a, const V3& b) { return {hn::Sub(a.x, b.x), hn::Sub(a.y, b.y), hn::Sub(a.z, b.z)}; }
HWY_INLINE V3 scale(const V3& a, VF s) { return {hn::Mul(a.x, s), hn::Mul(a.y, s), hn::Mul(a.z, s)}; }
// a + s * b
HWY_INLINE V3 madd(const V3& b, VF s, const V3& a) {
  return {hn::MulAdd(b.x, s, a.x), hn::MulAdd(b.y, s, a.y), hn::MulAdd(b.z, s, a.z)};
}
HWY_INLINE V3 gather3(const float* x, const float* y, const float* z, VI idx) {
  const DF d;
  return {hn::GatherIndex(d, x, idx), hn::GatherIndex(d, y, idx), hn::GatherIndex(d, z, idx)};
}
HWY_INLINE void store3(const V3& v, MF m, float* x, float* y, float* z, int i) {
  const DF d;
  hn::StoreU(hn::IfThenElse(m, v.x, hn::LoadU(d, x + i)), d, x + i);
  hn::StoreU(hn::IfThenElse(m, v.y, hn::LoadU(d, y + i)), d, y + i);
  hn::StoreU(hn::IfThenElse(m, v.z, hn::LoadU(d, z + i)), d, z + i);
}
HWY_INLINE void put3(const V3& v, float* x, float* y, float* z, int i) {
  const DF d;
  hn::StoreU(v.x, d, x + i), hn::StoreU(v.y, d, y + i), hn::StoreU(v.z, d, z + i);
}
HWY_INLINE void store1(VF v, MF m, float* x, int i) {
  const DF d;
  hn::StoreU(hn::IfThenElse(m, v, hn::LoadU(d, x + i)), d, x + i);
}
HWY_INLINE MF nonblack(const V3& c) {
  const DF d;
  const VF z = hn::Zero(d);
  return hn::Or(hn::Ne(c.x, z), hn::Or(hn::Ne(c.y, z), hn::Ne(c.z, z)));
}
// Power heuristic, 0 where both pdfs vanish (types.h mis_power).
HWY_INLINE VF mis(VF a, VF b) {
  const DF d;
  const VF a2 = hn::Mul(a, a), s = hn::MulAdd(b, b, a2);
  const MF pos = hn::Gt(s, hn::Zero(d));
  return hn::IfThenElseZero(pos, hn::Div(a2, hn::IfThenElse(pos, s, hn::Set(d, 1.0f))));
}
// SurfaceInteraction::spawn_origin: a margin above Embree's float error,
// along the new direction, with a push along the normal near grazing.
HWY_INLINE V3 spawn(const V3& p, const V3& dir, const V3& n) {
  const DF d;
  const VF scl = hn::Add(hn::Set(d, 1.0f), hn::Max(hn::Abs(p.x), hn::Max(hn::Abs(p.y), hn::Abs(p.z))));
  const VF eps = hn::Mul(hn::Set(d, 2e-5f), scl);
  const VF c = dot(dir, n), ac = hn::Abs(c);
  const MF steep = hn::Ge(ac, hn::Set(d, 0.05f));
  const VF along = hn::IfThenElse(steep, hn::Div(eps, hn::IfThenElse(steep, ac, hn::Set(d, 1.0f))),
                                  hn::Mul(hn::Set(d, 20.0f), eps));
  const VF push = hn::IfThenElseZero(hn::Not(steep), hn::IfThenElse(hn::Ge(c, hn::Zero(d)), eps, hn::Neg(eps)));
  return madd(n, push, madd(dir, along, p));
}
HWY_INLINE MF flag(VI flags, std::int32_t bit) {
  const DI di;
  const DF d;
  return hn::RebindMask(d, hn::Ne(hn::And(flags, hn::Set(di, bit)), hn::Zero(di)));
}

// Emission seen at the hit, MIS-weighted against light sampling.
HWY_INLINE void emission(const Bounce& b, int i, MF on, const V3& p, const V3& n, const V3& wi, V3 beta,
                         VI flags) {
  const DF d;
  const V3 le = load3(b.ler, b.leg, b.leb, i);
  const VF cos_l = dot(n, wi);
  on = hn::And(on, hn::And(nonblack(le), hn::Gt(cos_l, hn::Zero(d))));
  if (hn::AllFalse(d, on)) return;
  const V3 pp = load3(b.ppx, b.ppy, b.ppz, i);
  const V3 dp = sub(p, pp);
  const MF facing = hn::Gt(cos_l, hn::Set(d, 1e-9f));
  const VF lpdf = hn::IfThenElseZero(
      facing, hn::Mul(hn::Div(hn::Mul(dot(dp, dp), hn::LoadU(d, b.le_inv_area + i)),
                              hn::IfThenElse(facing, cos_l, hn::Set(d, 1.0f))),
                      hn::Set(d, b.sel)));
  const VF w = hn::IfThenElse(flag(flags, kSpecular), hn::Set(d, 1.0f), mis(hn::LoadU(d, b.prev_pdf + i), lpdf));
  const V3 L = load3(b.Lr, b.Lg, b.Lb, i);
  const V3 add = {hn::Mul(hn::Mul(beta.x, le.x), w), hn::Mul(hn::Mul(beta.y, le.y), w),
                  hn::Mul(hn::Mul(beta.z, le.z), w)};
  store3({hn::Add(L.x, add.x), hn::Add(L.y, add.y), hn::Add(L.z, add.z)}, on, b.Lr, b.Lg, b.Lb, i);
}

// One light sample (emitter picked uniformly; an area light's triangle by
// area, then a uniform point on it): the shadow ray and its contribution.
HWY_INLINE void light_sample(const Bounce& b, int i, MF on, const V3& p, const V3& n, const V3& wi, const V3& kd,
                             const V3& beta) {
  const DF d;
  const DI di;
  const Lights& l = *b.lights;
  // (Clamped both ways: lanes not shaded hold arbitrary numbers.)
  const VI k = hn::Max(hn::Min(hn::ConvertTo(di, hn::Mul(hn::LoadU(d, b.u_pick + i), hn::Set(d, float(l.count)))),
                               hn::Set(di, l.count - 1)),
                       hn::Zero(di));
  const MF point = hn::RebindMask(d, hn::Eq(hn::GatherIndex(di, l.kind, k), hn::Set(di, 1)));
  const VI first = hn::GatherIndex(di, l.tri_first, k), count = hn::GatherIndex(di, l.tri_count, k);
  const VF total = hn::GatherIndex(d, l.total_area, k);
  const VF target = hn::Mul(hn::LoadU(d, b.u_lx + i), total);
  // upper_bound over the emitter's triangle CDF: the triangles whose
  // cumulative area is <= target.
  VI below = hn::Zero(di);
  for (int j = 0; j < l.max_tris; ++j) {
    const VI jj = hn::Set(di, j);
    const VF c = hn::GatherIndex(d, l.cdf, hn::Add(first, hn::Min(jj, hn::Sub(count, hn::Set(di, 1)))));
    const auto in = hn::And(hn::Lt(jj, count), hn::RebindMask(di, hn::Le(c, target)));
    below = hn::Add(below, hn::IfThenElseZero(in, hn::Set(di, 1)));
  }
  const VI kk = hn::Min(below, hn::Sub(count, hn::Set(di, 1)));
  const VI tri = hn::Add(first, kk);
  const VF hi = hn::GatherIndex(d, l.cdf, tri);
  const MF first_tri = hn::RebindMask(d, hn::Eq(kk, hn::Zero(di)));
  const VF lo = hn::IfThenZeroElse(first_tri, hn::GatherIndex(d, l.cdf, hn::Max(hn::Sub(tri, hn::Set(di, 1)), hn::Zero(di))));
  const VF width = hn::Sub(hi, lo);
  const MF wpos = hn::Gt(width, hn::Zero(d));
  const VF ux = hn::IfThenElse(
      wpos,
      hn::Min(hn::Max(hn::Div(hn::Sub(target, lo), hn::IfThenElse(wpos, width, hn::Set(d, 1.0f))), hn::Zero(d)),
              hn::Set(d, 0.99999994f)),
      hn::Set(d, 0.5f));
  const VF su = hn::Sqrt(ux);
  const VF b0 = hn::Sub(hn::Set(d, 1.0f), su), b1 = hn::Mul(hn::LoadU(d, b.u_ly + i), su);
  const V3 p0 = gather3(l.p0x, l.p0y, l.p0z, tri);
  const V3 e1 = gather3(l.e1x, l.e1y, l.e1z, tri), e2 = gather3(l.e2x, l.e2y, l.e2z, tri);
  const V3 on_tri = madd(e2, b1, madd(e1, b0, p0));
  const V3 ppos = gather3(l.px, l.py, l.pz, k);
  const V3 pl = {hn::IfThenElse(point, ppos.x, on_tri.x), hn::IfThenElse(point, ppos.y, on_tri.y),
                 hn::IfThenElse(point, ppos.z, on_tri.z)};
  const V3 dv = sub(pl, p);
  const VF dist2 = dot(dv, dv);
  MF ok = hn::And(on, hn::Gt(dist2, hn::Zero(d)));
  const VF inv_dist = hn::Div(hn::Set(d, 1.0f), hn::Sqrt(hn::IfThenElse(ok, dist2, hn::Set(d, 1.0f))));
  const V3 wo = scale(dv, inv_dist);
  const V3 nl = gather3(l.nx, l.ny, l.nz, tri);
  const VF cos_l = hn::Neg(dot(nl, wo));
  ok = hn::And(ok, hn::Or(point, hn::Gt(cos_l, hn::Set(d, 1e-9f))));
  const VF pdf_l = hn::IfThenElse(point, hn::Set(d, 1.0f),
                                  hn::Div(dist2, hn::Mul(hn::IfThenElse(ok, cos_l, hn::Set(d, 1.0f)), total)));
  V3 le = gather3(l.vr, l.vg, l.vb, k);
  const VF inv_d2 = hn::Div(hn::Set(d, 1.0f), hn::IfThenElse(ok, dist2, hn::Set(d, 1.0f)));
  le = {hn::IfThenElse(point, hn::Mul(le.x, inv_d2), le.x), hn::IfThenElse(point, hn::Mul(le.y, inv_d2), le.y),
        hn::IfThenElse(point, hn::Mul(le.z, inv_d2), le.z)};
  const VF ci = dot(n, wi), co = dot(n, wo);
  ok = hn::And(ok, hn::And(nonblack(le), hn::And(hn::Gt(ci, hn::Zero(d)), hn::Gt(co, hn::Zero(d)))));
  const VF inv_pi = hn::Set(d, 0.318309886183790672f);
  const VF lpdf = hn::Mul(pdf_l, hn::Set(d, b.sel));
  const VF w = hn::IfThenElse(point, hn::Set(d, 1.0f), mis(lpdf, hn::Mul(co, inv_pi)));
  const VF s = hn::Div(hn::Mul(hn::Mul(co, inv_pi), w), hn::IfThenElse(ok, lpdf, hn::Set(d, 1.0f)));
  const V3 c = {hn::Mul(hn::Mul(beta.x, kd.x), hn::Mul(le.x, s)), hn::Mul(hn::Mul(beta.y, kd.y), hn::Mul(le.y, s)),
                hn::Mul(hn::Mul(beta.z, kd.z), hn::Mul(le.z, s))};
  const V3 so = spawn(p, wo, n);
  const V3 to = sub(pl, so);
  const VF len = hn::Sqrt(dot(to, to));
  const VF inv_len = hn::Div(hn::Set(d, 1.0f), hn::IfThenElse(ok, len, hn::Set(d, 1.0f)));
  const MF all = hn::FirstN(d, hn::Lanes(d));
  store3(so, all, b.sox, b.soy, b.soz, i);
  store3(scale(to, inv_len), all, b.sdx, b.sdy, b.sdz, i);
  hn::StoreU(hn::IfThenElseZero(ok, hn::Mul(len, hn::Set(d, 1.0f - 1e-4f))), d, b.stmax + i);
  hn::StoreU(hn::IfThenElseZero(ok, c.x), d, b.scr + i);
  hn::StoreU(hn::IfThenElseZero(ok, c.y), d, b.scg + i);
  hn::StoreU(hn::IfThenElseZero(ok, c.z), d, b.scb + i);
}

// Cosine-weighted direction (concentric disk, Malley), the throughput, the
// Russian roulette and the continuation ray.
HWY_INLINE void bsdf_sample(const Bounce& b, int i, MF shade, MF on, const V3& p, const V3& n, const V3& wi,
                            const V3& kd, V3 beta, VI flags) {
  const DF d;
  const DI di;
  const VF one = hn::Set(d, 1.0f), zero = hn::Zero(d);
  const VF x = hn::MulAdd(hn::Set(d, 2.0f), hn::LoadU(d, b.u_bx + i), hn::Set(d, -1.0f));
  const VF y = hn::MulAdd(hn::Set(d, 2.0f), hn::LoadU(d, b.u_by + i), hn::Set(d, -1.0f));
  const MF xmaj = hn::Gt(hn::Abs(x), hn::Abs(y));
  const VF qpi = hn::Set(d, 0.785398163397448310f);
  const VF phi_x = hn::Mul(qpi, hn::Div(y, hn::IfThenElse(hn::Eq(x, zero), one, x)));
  const VF phi_y = hn::Sub(hn::Set(d, 1.57079632679489662f), hn::Mul(qpi, hn::Div(x, hn::IfThenElse(hn::Eq(y, zero), one, y))));
  const MF origin = hn::And(hn::Eq(x, zero), hn::Eq(y, zero));
  const VF r = hn::IfThenZeroElse(origin, hn::IfThenElse(xmaj, x, y));
  const VF phi = hn::IfThenZeroElse(origin, hn::IfThenElse(xmaj, phi_x, phi_y));
  const VF lx = hn::Mul(r, hn::Cos(d, phi)), ly = hn::Mul(r, hn::Sin(d, phi));
  const VF lz = hn::Sqrt(hn::Max(zero, hn::Sub(one, hn::MulAdd(lx, lx, hn::Mul(ly, ly)))));
  const V3 s = load3(b.sx, b.sy, b.sz, i), t = load3(b.tx, b.ty, b.tz, i);
  const V3 wo = madd(n, lz, madd(t, ly, scale(s, lx)));
  const VF ci = dot(n, wi);
  MF ok = hn::And(on, hn::And(hn::Gt(ci, zero), hn::Gt(lz, zero)));
  ok = hn::And(ok, hn::Gt(hn::Mul(dot(wo, n), ci), zero));
  beta = {hn::Mul(beta.x, kd.x), hn::Mul(beta.y, kd.y), hn::Mul(beta.z, kd.z)};
  ok = hn::And(ok, nonblack(beta));
  const MF rr = flag(flags, kRoulette);
  const VF q = hn::Min(hn::Max(beta.x, hn::Max(beta.y, beta.z)), hn::Set(d, 0.95f));
  ok = hn::AndNot(hn::And(rr, hn::Ge(hn::LoadU(d, b.u_rr + i), q)), ok);
  const VF inv_q = hn::IfThenElse(rr, hn::Div(one, hn::IfThenElse(hn::Gt(q, zero), q, one)), one);
  store3(scale(beta, inv_q), ok, b.br, b.bg, b.bb, i);
  store1(hn::Mul(lz, hn::Set(d, 0.318309886183790672f)), ok, b.prev_pdf, i);
  store3(p, ok, b.ppx, b.ppy, b.ppz, i);
  store3(spawn(p, wo, n), ok, b.ox, b.oy, b.oz, i);
  store3(wo, ok, b.ndx, b.ndy, b.ndz, i);
  const VI alive_old = hn::LoadU(di, b.alive + i);
  const VI alive = hn::IfThenElseZero(hn::RebindMask(di, ok), hn::Set(di, 1));
  hn::StoreU(hn::IfThenElse(hn::RebindMask(di, shade), alive, alive_old), di, b.alive + i);
}

void Shade(const Bounce& b) {
  const DF d;
  const DI di;
  const int N = static_cast<int>(hn::Lanes(d));
  for (int i = 0; i < b.n; i += N) {
    const VI flags = hn::LoadU(di, b.flags + i);
    const MF shade = flag(flags, kShade);
    if (hn::AllFalse(d, shade)) continue;
    const V3 p = load3(b.px, b.py, b.pz, i), n = load3(b.nx, b.ny, b.nz, i);
    const V3 dir = load3(b.dx, b.dy, b.dz, i);
    const V3 wi = {hn::Neg(dir.x), hn::Neg(dir.y), hn::Neg(dir.z)};
    const V3 beta = load3(b.br, b.bg, b.bb, i);
    emission(b, i, hn::And(shade, flag(flags, kEmission)), p, n, wi, beta, flags);
    const MF on = hn::And(shade, flag(flags, kContinue));
    const V3 kd = load3(b.kr, b.kg, b.kb, i);
    light_sample(b, i, on, p, n, wi, kd, beta);
    bsdf_sample(b, i, shade, on, p, n, wi, kd, beta, flags);
  }
}

// sampler.h's reverse_bits: all 32 bits reversed.
HWY_INLINE VU reverse_bits(VU v) {
  const DU du;
  v = hn::Or(hn::And(hn::ShiftRight<1>(v), hn::Set(du, 0x55555555u)), hn::ShiftLeft<1>(hn::And(v, hn::Set(du, 0x55555555u))));
  v = hn::Or(hn::And(hn::ShiftRight<2>(v), hn::Set(du, 0x33333333u)), hn::ShiftLeft<2>(hn::And(v, hn::Set(du, 0x33333333u))));
  v = hn::Or(hn::And(hn::ShiftRight<4>(v), hn::Set(du, 0x0F0F0F0Fu)), hn::ShiftLeft<4>(hn::And(v, hn::Set(du, 0x0F0F0F0Fu))));
  v = hn::Or(hn::And(hn::ShiftRight<8>(v), hn::Set(du, 0x00FF00FFu)), hn::ShiftLeft<8>(hn::And(v, hn::Set(du, 0x00FF00FFu))));
  return hn::Or(hn::ShiftRight<16>(v), hn::ShiftLeft<16>(v));
}
HWY_INLINE VU laine_karras(VU v, VU seed) {
  const DU du;
  v = hn::Xor(v, hn::Mul(v, hn::Set(du, 0x3d20adeau)));
  v = hn::Add(v, seed);
  v = hn::Mul(v, hn::Or(hn::ShiftRight<16>(seed), hn::Set(du, 1u)));
  v = hn::Xor(v, hn::Mul(v, hn::Set(du, 0x05526c56u)));
  v = hn::Xor(v, hn::Mul(v, hn::Set(du, 0x53a22864u)));
  return v;
}
// A scrambled value in [0, 1): its top 24 bits, exact in float.
HWY_INLINE VF to_unit(VU bits) {
  const DF d;
  const DI di;
  return hn::Mul(hn::ConvertTo(d, hn::BitCast(di, hn::ShiftRight<8>(bits))), hn::Set(d, 0x1p-24f));
}

void Draw(const Draws& w) {
  const DF d;
  const DU du;
  const DI di;
  const int N = static_cast<int>(hn::Lanes(d));
  const auto& t = sampler_detail::kSobol1.t;
  for (int i = 0; i < w.n; i += N) {
    const VU h = hn::LoadU(du, w.idx_hash + i);
    const VU idx = hn::And(reverse_bits(laine_karras(reverse_bits(hn::LoadU(du, w.sample + i)), h)), hn::Set(du, w.mask));
    hn::StoreU(to_unit(reverse_bits(laine_karras(idx, hn::LoadU(du, w.seed + i)))), d, w.u + i);
    if (!w.v) continue;
    const VU b255 = hn::Set(du, 255u);
    const auto tab = [&](int k, VU byte) { return hn::GatherIndex(du, t[k], hn::BitCast(di, byte)); };
    const VU s1 = hn::Xor(hn::Xor(tab(0, hn::And(idx, b255)), tab(1, hn::And(hn::ShiftRight<8>(idx), b255))),
                          hn::Xor(tab(2, hn::And(hn::ShiftRight<16>(idx), b255)), tab(3, hn::ShiftRight<24>(idx))));
    hn::StoreU(to_unit(reverse_bits(laine_karras(s1, hn::LoadU(du, w.seed2 + i)))), d, w.v + i);
  }
}

void Complete(const Hits& h) {
  const DF d;
  const DI di;
  const int N = static_cast<int>(hn::Lanes(d));
  for (int i = 0; i < h.n; i += N) {
    const VI tri_raw = hn::LoadU(di, h.tri + i);
    const auto kernel = hn::Gt(tri_raw, hn::Set(di, -1));  // tri >= 0
    if (hn::AllFalse(di, kernel)) continue;
    const VI tri = hn::IfThenElseZero(kernel, tri_raw);
    const VF t = hn::LoadU(d, h.t + i);
    const V3 o = load3(h.ox, h.oy, h.oz, i), dir = load3(h.dx, h.dy, h.dz, i);
    // Along the ray by Embree's distance, then onto the triangle's plane:
    // the point is off the plane by float rounding of its own size, not by
    // the error of a long ray's distance (spawn's margin scales with |p|).
    const V3 n = gather3(h.tnx, h.tny, h.tnz, tri);
    const V3 p = madd(dir, t, o);
    put3(madd(n, hn::Sub(hn::GatherIndex(d, h.tpd, tri), dot(n, p)), p), h.px, h.py, h.pz, i);
    put3(n, h.nx, h.ny, h.nz, i);
    put3(gather3(h.tsx, h.tsy, h.tsz, tri), h.sx, h.sy, h.sz, i);
    put3(gather3(h.ttx, h.tty, h.ttz, tri), h.tx, h.ty, h.tz, i);
    const VI shape = hn::GatherIndex(di, h.tshape, tri);
    put3(gather3(h.skr, h.skg, h.skb, shape), h.kr, h.kg, h.kb, i);
    put3(gather3(h.sler, h.sleg, h.sleb, shape), h.ler, h.leg, h.leb, i);
    hn::StoreU(hn::GatherIndex(d, h.sinv_area, shape), d, h.le_inv_area + i);
  }
}

}  // namespace HWY_NAMESPACE
}  // namespace lfsim::render::wavefront
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace lfsim::render::wavefront {
HWY_EXPORT(Shade);
HWY_EXPORT(Draw);
HWY_EXPORT(Complete);
void shade(const Bounce& b) { HWY_DYNAMIC_DISPATCH(Shade)(b); }
void draw(const Draws& d) { HWY_DYNAMIC_DISPATCH(Draw)(d); }
void complete(const Hits& h) { HWY_DYNAMIC_DISPATCH(Complete)(h); }
}  // namespace lfsim::render::wavefront
#endif
