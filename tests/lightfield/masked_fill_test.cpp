// Every pixel of a novel view is filled (render.h): where no captured ray
// covers it, with the nearest data, also when the views are masked (a mirror
// facet's view holds data inside its facet only). One view, masked outside a
// box, seen by a wider camera at its own centre: an uncovered pixel's point
// projects into the view at q, and its colour must be the view's unmasked
// pixel nearest to q, which for a box is q clamped into it (to the
// distance transform's approximation of the Euclidean metric: within 2 px).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "lf_fixture.h"
#include "lfsim/lightfield/render.h"
#include "scratch_dir.h"

namespace lfsim::lightfield {
namespace {

constexpr int kX0 = 16, kX1 = 48, kY0 = 12, kY1 = 36;  // the unmasked box [x0, x1) x [y0, y1)

TEST(MaskedFill, UncoveredPixelsTakeTheNearestUnmaskedPixel) {
  test::ScratchDir dir("masked_fill");
  const CameraModel cam = CameraModel::pinhole(64, 48, 60, 60);
  test::Scene scene;
  scene.planes.push_back(test::fronto_plane(2.0, 60, 6, 3));
  test::Image8 im = test::render_truth(scene, cam, Rigid3::Identity());
  // No code value 0: a black pixel below is one left unfilled.
  for (std::uint8_t& c : im.rgb) c = std::max<std::uint8_t>(c, 1);
  formats::SlabHeader h;
  h.planes.focal_depth = 2.0;
  h.planes.focal_depth_source = "option";
  formats::SlabView sv;
  sv.name = "view_0";
  sv.camera = cam;
  h.views.push_back(sv);
  h.provenance.input = "synthetic";
  h.provenance.input_type = "lfsim-mirror-dataset";
  h.provenance.poses = "truth";
  const auto in_box = [](int x, int y) { return x >= kX0 && x < kX1 && y >= kY0 && y < kY1; };
  formats::write_slab(dir.path() / "m.slab", h, {false}, [&](std::size_t, std::uint8_t* rgba, float*) {
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x) {
        const std::size_t p = std::size_t(y) * cam.width + x;
        for (int k = 0; k < 3; ++k) rgba[p * 4 + k] = im.rgb[p * 3 + k];
        rgba[p * 4 + 3] = in_box(x, y) ? 255 : 0;
      }
  });
  const LightField lf = LightField::open(dir.path() / "m.slab");

  // Same centre, wider: pixel (x, y) sees what the view has at (x - 16, y - 12).
  const CameraModel wide = CameraModel::pinhole(96, 72, 60, 60);
  for (const Method m : {Method::kNearest, Method::kQuadrilinear, Method::kBlend, Method::kRefocus}) {
    RenderOptions o;
    o.method = m;
    const NovelView v = render_view(lf, wide, Rigid3::Identity(), o);
    int uncovered = 0, wrong = 0;
    for (int y = 0; y < wide.height; ++y)
      for (int x = 0; x < wide.width; ++x) {
        const std::size_t i = std::size_t(y) * wide.width + x;
        if (v.coverage[i]) continue;
        ++uncovered;
        const int qx = std::clamp(x - 16, kX0, kX1 - 1), qy = std::clamp(y - 12, kY0, kY1 - 1);
        bool found = false;
        for (int dy = -2; dy <= 2 && !found; ++dy)
          for (int dx = -2; dx <= 2 && !found; ++dx) {
            const int px = qx + dx, py = qy + dy;
            if (!in_box(px, py)) continue;
            const std::uint8_t* c = &im.rgb[(std::size_t(py) * cam.width + px) * 3];
            found = true;
            for (int k = 0; k < 3; ++k) found = found && srgb_encode(v.rgb[i * 3 + k]) == c[k];
          }
        wrong += !found;
      }
    EXPECT_GT(uncovered, wide.width * wide.height / 2) << method_name(m);
    EXPECT_EQ(wrong, 0) << method_name(m) << ": of " << uncovered << " uncovered pixels";
  }
}

}  // namespace
}  // namespace lfsim::lightfield
