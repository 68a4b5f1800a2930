// Internal to the light-field renderer: the quadrilinear kernel's output row
// (the linear forms of a pinhole output camera along it) and its SIMD version
// (render_simd.cpp, Highway with runtime dispatch).
#pragma once

#include <cstdint>
#include <vector>

#include "lfsim/lightfield/lightfield.h"

namespace lfsim::lightfield::detail {

// One view of a grid cell along output row y: its homography applied to
// p = (x, y, 1) is (x0 + xx x, y0 + yx x, z0 + zx x).
struct RowTap {
  const std::uint8_t* rgba = nullptr;
  int W = 0, H = 0;
  double x0 = 0, xx = 0, y0 = 0, yx = 0, z0 = 0, zx = 0;
};

// An output row y of a pinhole output camera: w = w0 + wx x (w = n . d, the
// ray's direction along the planes' normal), the camera-plane crossing
// (s0 + sx x, t0 + tx x) / w, Dh = focal depth - the origin's height; the
// grid and the views' plane homographies H (PinholeKernel, render.cpp).
struct QuadRow {
  int y = 0, width = 0;
  double w0 = 0, wx = 0, s0 = 0, sx = 0, t0 = 0, tx = 0, Dh = 0;
  const formats::SlabGrid* grid = nullptr;
  const std::vector<ViewData>* views = nullptr;
  const std::vector<Mat3>* H = nullptr;
};

// The four views of grid cell (r, c) (row-major corners: (r, c), (r, c + 1),
// (r + 1, c), (r + 1, c + 1)) along the row; false when one is distorted or
// missing (a hole of the grid): those pixels are left to the per-pixel paths.
inline bool cell_taps(const QuadRow& row, int r, int c, RowTap taps[4]) {
  const formats::SlabGrid& g = *row.grid;
  const int n = g.columns;
  const int vs[4] = {g.index[r * n + c], g.index[r * n + c + 1], g.index[(r + 1) * n + c],
                     g.index[(r + 1) * n + c + 1]};
  for (int k = 0; k < 4; ++k)
    if (vs[k] < 0) return false;
  bool ok = true;
  for (int k = 0; k < 4; ++k) {
    const ViewData& v = (*row.views)[vs[k]];
    if (v.distorted) ok = false;
    const Mat3& Hm = (*row.H)[vs[k]];
    const double y = row.y;
    taps[k] = {v.rgba,   v.camera.width,       v.camera.height, Hm(0, 1) * y + Hm(0, 2), Hm(0, 0),
               Hm(1, 1) * y + Hm(1, 2), Hm(1, 0), Hm(2, 1) * y + Hm(2, 2), Hm(2, 0)};
  }
  return ok;
}

// Pixel status written by the SIMD row kernel.
enum : std::uint8_t { kRowNotServed = 0, kRowServed = 1, kRowScalar = 2 };

// The quadrilinear row kernel vectorised across the output pixels of a
// vector that share one grid cell: status[x] = kRowServed (rgb written) or
// kRowNotServed exactly as the scalar row kernel decides them, and
// kRowScalar for the pixels it leaves to the scalar row kernel (vectors
// that straddle a cell boundary or the grid's edge, the row's tail; every
// pixel on CPUs without AVX-512). The arithmetic is the scalar kernel's,
// operation for operation (double geometry, float weights, no fused
// multiply-add): the results equal the scalar kernel's bit for bit.
void quadrilinear_row_simd(const QuadRow& row, float* rgb, std::uint8_t* status);

// Nearest on the grid for the row's pixels whose vector lies in one cell of
// undistorted views: status[x] = kRowServed (rgb written) where the per-pixel
// nearest path (shade_pinhole<true>) would serve the pixel, with the same
// value; kRowNotServed elsewhere (left to the per-pixel paths). With
// AVX-512 only; elsewhere nothing is served.
void nearest_row_simd(const QuadRow& row, float* rgb, std::uint8_t* status);

// The instruction set the SIMD kernel dispatches to on this CPU (Highway's
// target name: "AVX3", "AVX2", "SSE4", "SSSE3", "EMU128").
const char* simd_target_name();

}  // namespace lfsim::lightfield::detail
