// The quadrilinear row kernel with SIMD (render_simd.h): Highway, compiled
// for the x86 targets Highway knows (SSSE3, SSE4, AVX2, AVX-512 and AVX-512
// with VBMI, over the SSE2 baseline) and dispatched at run time to the best
// one the CPU has. Only the AVX-512 targets vectorise (below: the others lost
// to the scalar kernel where measured); the others leave every pixel to the
// scalar kernel.
//
// A vector holds N = 8 consecutive output pixels of a row. When all of them
// cross the camera plane inside one grid cell, the four views are looked up
// for all lanes at once: the plane homography in double (as the scalar
// kernel does it, so q is the same to the last bit), the in-image and alpha
// checks as masks, the two RGBA8 pixel pairs of each bilinear footprint as
// 64-bit words (two contiguous loads and a lane permute when the footprints
// lie on two image rows within one vector's span, gathers otherwise), the
// sRGB codes decoded to the table's floats (byte permutes with VBMI,
// gathers without), and the bilinear and cell weights in float, summed in
// the scalar kernel's order. Lanes whose lookup the fast path cannot take
// (near a border, a masked tap) are not served, as in the scalar kernel;
// vectors it cannot take whole (a cell or grid edge inside, the row's tail)
// are left to the scalar kernel.
//
// Exactness needs every multiply and add rounded on its own: this file is
// compiled with -ffp-contract=off (lightfield/CMakeLists.txt), since GCC
// would otherwise fuse the intrinsics' multiplies and adds on FMA targets.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "render_simd.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/cache_control.h>
#include <hwy/highway.h>

#include <algorithm>
#include <cstdint>
#include <cstring>

#include "render_simd.h"

HWY_BEFORE_NAMESPACE();
namespace lfsim::lightfield::detail {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

#if HWY_TARGET != HWY_AVX3 && HWY_TARGET != HWY_AVX3_DL
// Below AVX-512 the scalar kernels do it all: compiled for AVX2, the
// quadrilinear code below (portable Highway code) took 47-50 ms
// single-threaded against the scalar kernel's 41 ms on the machine measured
// (AMD Zen 4, whose gathers are slow), for SSE4 65 ms (docs/lightfield.md).
void QuadrilinearRow(const QuadRow& row, float* HWY_RESTRICT, std::uint8_t* HWY_RESTRICT status) {
  std::fill(status, status + row.width, kRowScalar);
}
void NearestRow(const QuadRow& row, float* HWY_RESTRICT, std::uint8_t* HWY_RESTRICT status) {
  std::fill(status, status + row.width, kRowNotServed);
}
#else
using DD = hn::ScalableTag<double>;
using DF = hn::Rebind<float, DD>;              // N floats (half a vector)
using DF2 = hn::Repartition<float, DD>;        // 2N floats
using DU32 = hn::Repartition<std::uint32_t, DD>;
using DI32 = hn::Repartition<std::int32_t, DD>;
using DU64 = hn::RebindToUnsigned<DD>;
using DI64 = hn::RebindToSigned<DD>;
using VD = hn::Vec<DD>;
using VF = hn::Vec<DF>;
using MD = hn::Mask<DD>;
using VF2 = hn::Vec<DF2>;
using VU64 = hn::Vec<DU64>;

// sRGB decoding of the 4 RGBA8 taps of N bilinear footprints, given as two
// 64-bit words per footprint (p0: the left and right pixel of the upper
// image row, p1: of the lower one): left[ch] holds the left taps' linear
// channel ch, the upper row's N in the lower half and the lower row's in the
// upper half; right[ch] the right taps'. The values are the table's
// (srgb_decode_table), whichever way they are looked up.
#if HWY_TARGET == HWY_AVX3_DL
// AVX-512 VBMI: the table's 256 floats as four planes of bytes (byte j of
// every entry), each plane in four registers; a two-register byte permute
// (vpermi2b) looks up 64 codes in 128 entries, the code's top bit picks the
// half, and byte unpacks reassemble the floats. 16 permutes, 8 blends and 12
// unpacks decode the 128 bytes of 8 footprints, against 96 gathered floats.
struct Decoder {
  __m512i plane[4][4];  // [byte of the float][64 entries]
  __m512i order[2];     // the codes' arrangement before the lookup (below)
  Decoder() {
    alignas(64) std::uint8_t bytes[4][256];
    const auto& lut = srgb_decode_table();
    for (int c = 0; c < 256; ++c) {
      std::uint32_t bits;
      std::memcpy(&bits, &lut[c], 4);
      for (int j = 0; j < 4; ++j) bytes[j][c] = static_cast<std::uint8_t>(bits >> (8 * j));
    }
    for (int j = 0; j < 4; ++j)
      for (int q = 0; q < 4; ++q) plane[j][q] = _mm512_load_si512(bytes[j] + 64 * q);
    // The unpacks below put byte 16 l + 4 k + m of the looked-up planes into
    // float 4 l + m of output k. Float e of an output is lane e & 7 of row
    // e >> 3; outputs (left, right) x (r, g) from the first arrangement,
    // (left, right) x b (twice) from the second. The source byte of lane i,
    // row rho, side sigma, channel ch is 64 rho + 8 i + 4 sigma + ch.
    alignas(64) std::uint8_t idx[2][64];
    for (int a = 0; a < 2; ++a)
      for (int l = 0; l < 4; ++l)
        for (int k = 0; k < 4; ++k)
          for (int m = 0; m < 4; ++m) {
            const int e = 4 * l + m, sigma = k & 1, ch = a == 0 ? k >> 1 : 2;
            idx[a][16 * l + 4 * k + m] = static_cast<std::uint8_t>(64 * (e >> 3) + 8 * (e & 7) + 4 * sigma + ch);
          }
    order[0] = _mm512_load_si512(idx[0]);
    order[1] = _mm512_load_si512(idx[1]);
  }
  // 64 codes -> the four byte planes of their floats, reassembled.
  HWY_INLINE void lookup(__m512i codes, __m512 out[4]) const {
    const __mmask64 high = _mm512_movepi8_mask(codes);
    __m512i b[4];
    for (int j = 0; j < 4; ++j)
      b[j] = _mm512_mask_blend_epi8(high, _mm512_permutex2var_epi8(plane[j][0], codes, plane[j][1]),
                                    _mm512_permutex2var_epi8(plane[j][2], codes, plane[j][3]));
    const __m512i lo01 = _mm512_unpacklo_epi8(b[0], b[1]), hi01 = _mm512_unpackhi_epi8(b[0], b[1]);
    const __m512i lo23 = _mm512_unpacklo_epi8(b[2], b[3]), hi23 = _mm512_unpackhi_epi8(b[2], b[3]);
    out[0] = _mm512_castsi512_ps(_mm512_unpacklo_epi16(lo01, lo23));
    out[1] = _mm512_castsi512_ps(_mm512_unpackhi_epi16(lo01, lo23));
    out[2] = _mm512_castsi512_ps(_mm512_unpacklo_epi16(hi01, hi23));
    out[3] = _mm512_castsi512_ps(_mm512_unpackhi_epi16(hi01, hi23));
  }
};

HWY_INLINE void decode_footprints(const Decoder& dec, VU64 p0, VU64 p1, VF2 left[3], VF2 right[3]) {
  __m512 f[4];
  dec.lookup(_mm512_permutex2var_epi8(p0.raw, dec.order[0], p1.raw), f);
  left[0] = VF2{f[0]}, right[0] = VF2{f[1]}, left[1] = VF2{f[2]}, right[1] = VF2{f[3]};
  dec.lookup(_mm512_permutex2var_epi8(p0.raw, dec.order[1], p1.raw), f);
  left[2] = VF2{f[0]}, right[2] = VF2{f[1]};
}
#else
// Gathers from the float table: six of 2N lanes.
struct Decoder {
  const float* lut = srgb_decode_table().data();
};

HWY_INLINE void decode_footprints(const Decoder& dec, VU64 p0, VU64 p1, VF2 left[3], VF2 right[3]) {
  const DF2 df2;
  const DU32 du32;
  const DI32 di32;
  // [row 0 | row 1] of the left and of the right pixels, as 2N words.
  const auto l = hn::ConcatEven(du32, hn::BitCast(du32, p1), hn::BitCast(du32, p0));
  const auto r = hn::ConcatOdd(du32, hn::BitCast(du32, p1), hn::BitCast(du32, p0));
  const auto byte = hn::Set(du32, 0xFF);
  for (int ch = 0; ch < 3; ++ch) {
    left[ch] = hn::GatherIndex(df2, dec.lut, hn::BitCast(di32, hn::And(hn::ShiftRightSame(l, 8 * ch), byte)));
    right[ch] = hn::GatherIndex(df2, dec.lut, hn::BitCast(di32, hn::And(hn::ShiftRightSame(r, 8 * ch), byte)));
  }
}
#endif

// The accumulated colour and weight of a vector of pixels over the cell's views.
struct Accum {
  VF r, g, b, wsum;
  MD good;  // false: a view's lookup left the fast path (border, masked tap)
};

// The common case of a view seen at about its own scale without much
// rotation: all lanes' footprints lie on the same two image rows within 2N
// consecutive pixels. Two unaligned loads of 2N pixels and two lane permutes
// then replace the gathers. false: not the case (the caller gathers).
HWY_INLINE bool span_footprints(const RowTap& tp, MD use, VD ix, VD iy, VU64* p0, VU64* p1) {
  const DD dd;
  const DU32 du32;
  const DI32 di32;
  const DI64 di64;
  const int n2 = static_cast<int>(hn::Lanes(du32));
  if (!hn::AllTrue(dd, use)) return false;
  const double y = hn::GetLane(iy);
  // ix is monotonic along the row (a ratio of linear forms without a pole
  // between the lanes), up to rounding, which the range check below catches.
  const double x = std::min(hn::GetLane(ix), hn::ExtractLane(ix, hn::Lanes(dd) - 1));
  const VD j = hn::Sub(ix, hn::Set(dd, x));
  if (!hn::AllTrue(dd, hn::And(hn::Eq(iy, hn::Set(dd, y)), hn::And(hn::Ge(j, hn::Zero(dd)),
                                                                  hn::Le(j, hn::Set(dd, n2 - 2.0))))))
    return false;
  // The loads (2N pixels from the footprints' first, on both rows) must end inside the image.
  if (!((y + 1) * tp.W + x + n2 <= static_cast<double>(tp.W) * tp.H)) return false;
  const std::uint32_t* row0 = reinterpret_cast<const std::uint32_t*>(tp.rgba) +
                              static_cast<std::size_t>(y) * tp.W + static_cast<std::size_t>(x);
  const auto r0 = hn::LoadU(du32, row0), r1 = hn::LoadU(du32, row0 + tp.W);
  // The next output row reads about the next image row: ask for it early
  // (a prefetch never faults, past the image's end included).
  hwy::Prefetch(row0 + 2 * tp.W);
  // Word lanes 2i, 2i + 1 of the result: pixels j_i, j_i + 1 of the span.
  const auto ji = hn::ConvertTo(di64, j);
  const auto pair = hn::Or(ji, hn::ShiftLeft<32>(hn::Add(ji, hn::Set(di64, 1))));
  const auto idx = hn::IndicesFromVec(du32, hn::BitCast(di32, pair));
  const DU64 du64;
  *p0 = hn::BitCast(du64, hn::TableLookupLanes(r0, idx));
  *p1 = hn::BitCast(du64, hn::TableLookupLanes(r1, idx));
  return true;
}

// One view's bilinear lookup for all lanes, added to acc with cell weight wk.
HWY_INLINE void add_view(const RowTap& tp, const Decoder& dec, VD xv, VD w, VF wk, Accum& acc) {
  const DD dd;
  const DF df;
  const DU64 du64;
  const DI64 di64;
  const VD zero = hn::Zero(dd);
  const VD hz = hn::Add(hn::Set(dd, tp.z0), hn::Mul(hn::Set(dd, tp.zx), xv));
  // The scalar kernel skips a view of weight 0 and one that sees the point behind it.
  const MD active = hn::And(hn::Gt(hn::PromoteTo(dd, wk), zero), hn::Gt(hn::Mul(hz, w), zero));
  if (hn::AllFalse(dd, active)) return;
  if (tp.W < 2 || tp.H < 2) {  // no footprint fits (the scalar kernel's border test fails)
    acc.good = hn::AndNot(active, acc.good);
    return;
  }
  const VD ih = hn::Div(hn::Set(dd, 1.0), hz);
  const VD qx = hn::Mul(hn::Add(hn::Set(dd, tp.x0), hn::Mul(hn::Set(dd, tp.xx), xv)), ih);
  const VD qy = hn::Mul(hn::Add(hn::Set(dd, tp.y0), hn::Mul(hn::Set(dd, tp.yx), xv)), ih);
  const MD inside = hn::And(hn::And(hn::Ge(qx, zero), hn::Ge(qy, zero)),
                            hn::And(hn::Lt(qx, hn::Set(dd, tp.W - 1.0)), hn::Lt(qy, hn::Set(dd, tp.H - 1.0))));
  acc.good = hn::AndNot(hn::AndNot(inside, active), acc.good);
  const MD use = hn::And(active, inside);
  // Lanes not used read pixel (0, 0) and get weight 0.
  const VD qxu = hn::IfThenElseZero(use, qx), qyu = hn::IfThenElseZero(use, qy);
  const VD ix = hn::Trunc(qxu), iy = hn::Trunc(qyu);  // >= 0: the floor
  // Each 64-bit word: the footprint's left and right pixel of one image row.
  VU64 p0, p1;
  if (!span_footprints(tp, use, ix, iy, &p0, &p1)) {
    const auto off = hn::ConvertTo(di64, hn::Mul(hn::Add(hn::Mul(iy, hn::Set(dd, tp.W)), ix), hn::Set(dd, 4.0)));
    const std::uint64_t* base = reinterpret_cast<const std::uint64_t*>(tp.rgba);
    p0 = hn::GatherOffset(du64, base, off);
    p1 = hn::GatherOffset(du64, base, hn::Add(off, hn::Set(di64, std::int64_t{4} * tp.W)));
  }
  const auto alpha = hn::Set(du64, 0xFF000000FF000000ull);
  const MD opaque = hn::RebindMask(dd, hn::Eq(hn::And(hn::And(p0, p1), alpha), alpha));
  acc.good = hn::AndNot(hn::AndNot(opaque, use), acc.good);
  VF2 left[3], right[3];
  decode_footprints(dec, p0, p1, left, right);
  const VF one = hn::Set(df, 1.f);
  const VF usef = hn::DemoteTo(df, hn::IfThenElseZero(use, hn::Set(dd, 1.0)));
  const auto usem = hn::Gt(usef, hn::Zero(df));
  const VF ax = hn::DemoteTo(df, hn::Sub(qxu, ix)), ay = hn::DemoteTo(df, hn::Sub(qyu, iy));
  const VF b00 = hn::IfThenElseZero(usem, hn::Mul(hn::Mul(wk, hn::Sub(one, ax)), hn::Sub(one, ay)));
  const VF b01 = hn::IfThenElseZero(usem, hn::Mul(hn::Mul(wk, ax), hn::Sub(one, ay)));
  const VF b10 = hn::IfThenElseZero(usem, hn::Mul(hn::Mul(wk, hn::Sub(one, ax)), ay));
  const VF b11 = hn::IfThenElseZero(usem, hn::Mul(hn::Mul(wk, ax), ay));
  const auto channel = [&](int ch) {
    const VF2 l = left[ch], r = right[ch];
    const VF s = hn::Add(hn::Mul(b00, hn::LowerHalf(df, l)), hn::Mul(b01, hn::LowerHalf(df, r)));
    return hn::Add(hn::Add(s, hn::Mul(b10, hn::UpperHalf(df, l))), hn::Mul(b11, hn::UpperHalf(df, r)));
  };
  acc.r = hn::Add(acc.r, channel(0));
  acc.g = hn::Add(acc.g, channel(1));
  acc.b = hn::Add(acc.b, channel(2));
  acc.wsum = hn::Add(acc.wsum, hn::IfThenElseZero(usem, wk));
}

// The grid column (or row) of each lane: how many interior lines lie at or below it.
HWY_INLINE VD grid_index(const std::vector<double>& lines, VD v) {
  const DD dd;
  VD n = hn::Zero(dd);
  for (std::size_t j = 1; j + 1 < lines.size(); ++j)
    n = hn::Add(n, hn::IfThenElseZero(hn::Ge(v, hn::Set(dd, lines[j])), hn::Set(dd, 1.0)));
  return n;
}

void QuadrilinearRow(const QuadRow& row, float* HWY_RESTRICT rgb, std::uint8_t* HWY_RESTRICT status) {
  const DD dd;
  const DF df;
  const int N = static_cast<int>(hn::Lanes(dd));
  const formats::SlabGrid& g = *row.grid;
  const std::vector<double>& gs = g.s;
  const std::vector<double>& gt = g.t;
  const VD zero = hn::Zero(dd);
  const VD s_lo = hn::Set(dd, gs.front()), s_hi = hn::Set(dd, gs.back());
  const VD t_lo = hn::Set(dd, gt.front()), t_hi = hn::Set(dd, gt.back());
#if HWY_TARGET == HWY_AVX3_DL
  static const Decoder dec;
#else
  const Decoder dec;
#endif
  RowTap taps[4];
  int cell = -1;
  bool cell_ok = false;
  int x = 0;
  for (; x + N <= row.width; x += N) {
    const VD xv = hn::Iota(dd, static_cast<double>(x));
    const VD w = hn::Add(hn::Set(dd, row.w0), hn::Mul(hn::Set(dd, row.wx), xv));
    const VD iw = hn::Div(hn::Set(dd, 1.0), w);
    const VD st_s = hn::Mul(hn::Add(hn::Set(dd, row.s0), hn::Mul(hn::Set(dd, row.sx), xv)), iw);
    const VD st_t = hn::Mul(hn::Add(hn::Set(dd, row.t0), hn::Mul(hn::Set(dd, row.tx), xv)), iw);
    const MD in_grid = hn::And(hn::And(hn::Ge(st_s, s_lo), hn::Le(st_s, s_hi)), hn::And(hn::Ge(st_t, t_lo), hn::Le(st_t, t_hi)));
    const MD ok = hn::And(hn::Gt(hn::Mul(w, hn::Set(dd, row.Dh)), zero), in_grid);
    const VD cv = grid_index(gs, st_s), rv = grid_index(gt, st_t);
    const double c0 = hn::GetLane(cv), r0 = hn::GetLane(rv);
    if (!hn::AllTrue(dd, hn::And(ok, hn::And(hn::Eq(cv, hn::Set(dd, c0)), hn::Eq(rv, hn::Set(dd, r0)))))) {
      std::fill(status + x, status + x + N, kRowScalar);
      continue;
    }
    const int c = static_cast<int>(c0), r = static_cast<int>(r0);
    if (r * g.columns + c != cell) {
      cell = r * g.columns + c;
      cell_ok = cell_taps(row, r, c, taps);
    }
    if (!cell_ok) {
      std::fill(status + x, status + x + N, kRowNotServed);
      continue;
    }
    const VF as = hn::DemoteTo(df, hn::Mul(hn::Sub(st_s, hn::Set(dd, gs[c])), hn::Set(dd, 1 / (gs[c + 1] - gs[c]))));
    const VF at = hn::DemoteTo(df, hn::Mul(hn::Sub(st_t, hn::Set(dd, gt[r])), hn::Set(dd, 1 / (gt[r + 1] - gt[r]))));
    const VF one = hn::Set(df, 1.f);
    const VF wk[4] = {hn::Mul(hn::Sub(one, as), hn::Sub(one, at)), hn::Mul(as, hn::Sub(one, at)),
                      hn::Mul(hn::Sub(one, as), at), hn::Mul(as, at)};
    Accum acc{hn::Zero(df), hn::Zero(df), hn::Zero(df), hn::Zero(df), ok};
    for (int k = 0; k < 4; ++k) add_view(taps[k], dec, xv, w, wk[k], acc);
    const MD served = hn::And(acc.good, hn::Gt(hn::PromoteTo(dd, acc.wsum), zero));
    const VF inv = hn::Div(one, acc.wsum);
    const VF r_out = hn::Mul(acc.r, inv), g_out = hn::Mul(acc.g, inv), b_out = hn::Mul(acc.b, inv);
    if (hn::AllTrue(dd, served)) {
      hn::StoreInterleaved3(r_out, g_out, b_out, df, rgb + 3 * x);
      std::fill(status + x, status + x + N, kRowServed);
      continue;
    }
    HWY_ALIGN float out[3][hn::MaxLanes(df)];
    hn::Store(r_out, df, out[0]);
    hn::Store(g_out, df, out[1]);
    hn::Store(b_out, df, out[2]);
    HWY_ALIGN double lane_served[hn::MaxLanes(dd)];
    hn::Store(hn::IfThenElseZero(served, hn::Set(dd, 1.0)), dd, lane_served);
    for (int i = 0; i < N; ++i) {
      status[x + i] = lane_served[i] != 0 ? kRowServed : kRowNotServed;
      if (lane_served[i] != 0)
        for (int ch = 0; ch < 3; ++ch) rgb[3 * (x + i) + ch] = out[ch][i];
    }
  }
  std::fill(status + x, status + row.width, kRowScalar);
}

// Nearest on the grid, as shade_pinhole<true> (render.cpp) does it per
// pixel: the cell's view of largest bilinear weight (the first of equal
// ones), its homography chosen per lane by a lane permute, the pixel
// nearest to q; the pixels' fetch and decode stay scalar (one tap each).
void NearestRow(const QuadRow& row, float* HWY_RESTRICT rgb, std::uint8_t* HWY_RESTRICT status) {
  const DD dd;
  const DF df;
  const DI64 di64;
  constexpr int N = static_cast<int>(hn::MaxLanes(DD()));
  static_assert(N >= 4, "a lane per view of the cell");
  const formats::SlabGrid& g = *row.grid;
  const std::vector<double>& gs = g.s;
  const std::vector<double>& gt = g.t;
  const std::vector<ViewData>& views = *row.views;
  const float* lut = srgb_decode_table().data();
  const VD zero = hn::Zero(dd), one = hn::Set(dd, 1.0);
  // Per view of the cell (lanes 0-3): H00, H01 y, H02, H10, H11 y, H12, H20, H21 y, H22, W, H.
  HWY_ALIGN double coef[11][N] = {};
  const ViewData* cell_views[4] = {};
  int cell = -1;
  bool cell_ok = false;
  std::fill(status, status + row.width, kRowNotServed);
  for (int x = 0; x + N <= row.width; x += N) {
    const VD xv = hn::Iota(dd, static_cast<double>(x));
    const VD w = hn::Add(hn::Set(dd, row.w0), hn::Mul(hn::Set(dd, row.wx), xv));
    const VD iw = hn::Div(one, w);
    const VD st_s = hn::Mul(hn::Add(hn::Set(dd, row.s0), hn::Mul(hn::Set(dd, row.sx), xv)), iw);
    const VD st_t = hn::Mul(hn::Add(hn::Set(dd, row.t0), hn::Mul(hn::Set(dd, row.tx), xv)), iw);
    const MD in_grid = hn::And(hn::And(hn::Ge(st_s, hn::Set(dd, gs.front())), hn::Le(st_s, hn::Set(dd, gs.back()))),
                               hn::And(hn::Ge(st_t, hn::Set(dd, gt.front())), hn::Le(st_t, hn::Set(dd, gt.back()))));
    const MD ok = hn::And(hn::Gt(hn::Mul(w, hn::Set(dd, row.Dh)), zero), in_grid);
    const VD cv = grid_index(gs, st_s), rv = grid_index(gt, st_t);
    const double c0 = hn::GetLane(cv), r0 = hn::GetLane(rv);
    if (!hn::AllTrue(dd, hn::And(ok, hn::And(hn::Eq(cv, hn::Set(dd, c0)), hn::Eq(rv, hn::Set(dd, r0)))))) continue;
    const int c = static_cast<int>(c0), r = static_cast<int>(r0);
    if (r * g.columns + c != cell) {
      cell = r * g.columns + c;
      const int n = g.columns;
      const int vs[4] = {g.index[r * n + c], g.index[r * n + c + 1], g.index[(r + 1) * n + c], g.index[(r + 1) * n + c + 1]};
      cell_ok = vs[0] >= 0 && vs[1] >= 0 && vs[2] >= 0 && vs[3] >= 0;  // a hole: the per-pixel paths
      for (int k = 0; k < 4 && cell_ok; ++k) {
        const ViewData& v = views[vs[k]];
        cell_ok = cell_ok && !v.distorted;
        cell_views[k] = &v;
        const Mat3& H = (*row.H)[vs[k]];
        const double y = row.y;
        const double c11[11] = {H(0, 0), H(0, 1) * y, H(0, 2), H(1, 0), H(1, 1) * y, H(1, 2),
                                H(2, 0), H(2, 1) * y, H(2, 2), double(v.camera.width), double(v.camera.height)};
        for (int j = 0; j < 11; ++j) coef[j][k] = c11[j];
      }
    }
    if (!cell_ok) continue;
    // The bilinear weights as grid_weights gives them (double, then float).
    const VD as = hn::Div(hn::Sub(st_s, hn::Set(dd, gs[c])), hn::Set(dd, gs[c + 1] - gs[c]));
    const VD at = hn::Div(hn::Sub(st_t, hn::Set(dd, gt[r])), hn::Set(dd, gt[r + 1] - gt[r]));
    const auto to_float = [&](VD v) { return hn::PromoteTo(dd, hn::DemoteTo(df, v)); };
    const VD gw[4] = {to_float(hn::Mul(hn::Sub(one, as), hn::Sub(one, at))), to_float(hn::Mul(as, hn::Sub(one, at))),
                      to_float(hn::Mul(hn::Sub(one, as), at)), to_float(hn::Mul(as, at))};
    VD best = gw[0], sel = zero;
    for (int k = 1; k < 4; ++k) {
      const MD m = hn::Gt(gw[k], best);
      best = hn::IfThenElse(m, gw[k], best);
      sel = hn::IfThenElse(m, hn::Set(dd, double(k)), sel);
    }
    const auto idx = hn::IndicesFromVec(dd, hn::ConvertTo(di64, sel));
    const auto pick = [&](int j) { return hn::TableLookupLanes(hn::Load(dd, coef[j]), idx); };
    const VD hz = hn::Add(hn::Add(hn::Mul(pick(6), xv), pick(7)), pick(8));
    const VD qx = hn::Div(hn::Add(hn::Add(hn::Mul(pick(0), xv), pick(1)), pick(2)), hz);
    const VD qy = hn::Div(hn::Add(hn::Add(hn::Mul(pick(3), xv), pick(4)), pick(5)), hz);
    const VD rx = hn::Floor(hn::Add(qx, hn::Set(dd, 0.5))), ry = hn::Floor(hn::Add(qy, hn::Set(dd, 0.5)));
    const VD W = pick(9);
    const MD good = hn::And(hn::Gt(hn::Mul(hz, w), zero),
                            hn::And(hn::And(hn::Ge(rx, zero), hn::Ge(ry, zero)), hn::And(hn::Lt(rx, W), hn::Lt(ry, pick(10)))));
    HWY_ALIGN double pixel[N], view[N];
    hn::Store(hn::IfThenElse(good, hn::Add(hn::Mul(ry, W), rx), hn::Set(dd, -1.0)), dd, pixel);
    hn::Store(sel, dd, view);
    for (int i = 0; i < N; ++i) {
      if (pixel[i] < 0) continue;
      const std::uint8_t* p = cell_views[static_cast<int>(view[i])]->rgba + static_cast<std::size_t>(pixel[i]) * 4;
      if (p[3] == 0) continue;
      float* out = rgb + 3 * (x + i);
      out[0] = lut[p[0]];
      out[1] = lut[p[1]];
      out[2] = lut[p[2]];
      status[x + i] = kRowServed;
    }
  }
}

#endif  // below AVX-512

}  // namespace HWY_NAMESPACE
}  // namespace lfsim::lightfield::detail
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace lfsim::lightfield::detail {

HWY_EXPORT(QuadrilinearRow);
HWY_EXPORT(NearestRow);

void nearest_row_simd(const QuadRow& row, float* rgb, std::uint8_t* status) {
  HWY_DYNAMIC_DISPATCH(NearestRow)(row, rgb, status);
}

void quadrilinear_row_simd(const QuadRow& row, float* rgb, std::uint8_t* status) {
  HWY_DYNAMIC_DISPATCH(QuadrilinearRow)(row, rgb, status);
}

const char* simd_target_name() {
  const std::int64_t targets = hwy::SupportedTargets() & HWY_TARGETS;
  return hwy::TargetName(targets & -targets);
}

}  // namespace lfsim::lightfield::detail
#endif
