#include "synth.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <random>

#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"
#include "lfsim/scenes/apriltag_marker.h"

namespace lfsim::calib::test {
namespace {

// Pixel -> normalised undistorted coordinates, with the Jacobian d(normalised)/d(pixel)
// (for the Gaussian filter's sub-pixel samples: the distortion is smooth on
// the scale of a pixel, so its local linearisation is exact to second order).
std::optional<Vec2> pixel_to_normalized(const CameraModel& cam, const Vec2& px, Mat2* dn_dpx) {
  std::optional<Vec2> n = cam.has_distortion() ? cam.unproject_normalized(px)
                                               : std::optional<Vec2>(Vec2((px.x() - cam.cx) / cam.fx,
                                                                          (px.y() - cam.cy) / cam.fy));
  if (!n || !dn_dpx) return n;
  Mat2 dd_dn = Mat2::Identity();
  if (cam.has_distortion()) cam.distort(*n, &dd_dn);
  const Mat2 inv_k = Vec2(1.0 / cam.fx, 1.0 / cam.fy).asDiagonal();
  *dn_dpx = dd_dn.inverse() * inv_k;
  return n;
}

// The map from normalised camera coordinates to the tag plane of one layer.
struct Layer {
  Affine3 cam_from_tag;  // possibly improper (through a mirror)
  Vec3 origin_tag;       // camera centre in tag coordinates
  Mat3 dir_to_tag;       // camera direction -> tag direction
  // Tag-plane point hit by the ray through normalised (x, y); false when the
  // ray misses the plane (parallel or behind the camera).
  bool hit(const Vec2& n, Vec2* p) const {
    const Vec3 d = dir_to_tag * Vec3(n.x(), n.y(), 1.0);
    if (!(std::abs(d.z()) > 1e-15)) return false;
    const double t = -origin_tag.z() / d.z();
    if (!(t > 0)) return false;
    *p = (origin_tag + t * d).head<2>();
    return true;
  }
};

double polygon_area(const std::vector<Vec2>& p) {
  double a = 0;
  for (std::size_t i = 0, n = p.size(); i < n; ++i)
    a += p[i].x() * p[(i + 1) % n].y() - p[i].y() * p[(i + 1) % n].x();
  return 0.5 * std::abs(a);
}

void clip(const std::vector<Vec2>& in, int axis, double bound, double sign, std::vector<Vec2>& out) {
  out.clear();
  for (std::size_t i = 0, n = in.size(); i < n; ++i) {
    const Vec2& a = in[i];
    const Vec2& b = in[(i + 1) % n];
    const double da = sign * (a[axis] - bound), db = sign * (b[axis] - bound);
    if (da <= 0) out.push_back(a);
    if ((da < 0 && db > 0) || (da > 0 && db < 0)) out.push_back(a + (b - a) * (da / (da - db)));
  }
}

// Bilinear texture of a marker: texels_per_cell per cell over the printed
// pattern, the margin white, clamp to edge.
struct Texture {
  int n = 0;
  double half = 0, texel = 0;
  std::vector<double> v;
  Texture(const scenes::TagMarker& m, int per_cell) {
    const TagFamilyInfo& f = tag_family(m.family);
    const double printed = tag_printed_side(f, m.size);
    n = f.total_width * per_cell;
    half = 0.5 * printed;
    texel = printed / n;
    v.resize(static_cast<std::size_t>(n) * n);
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c)
        v[static_cast<std::size_t>(r) * n + c] = m.reflectance(-half + (c + 0.5) * texel, -half + (r + 0.5) * texel);
  }
  double lookup(const Vec2& p, double margin_value) const {
    if (std::abs(p.x()) > half || std::abs(p.y()) > half) return margin_value;
    const double u = (p.x() + half) / texel - 0.5, w = (p.y() + half) / texel - 0.5;
    const int c0 = static_cast<int>(std::floor(u)), r0 = static_cast<int>(std::floor(w));
    const double fu = u - c0, fw = w - r0;
    auto at = [&](int r, int c) {
      r = std::clamp(r, 0, n - 1), c = std::clamp(c, 0, n - 1);
      return v[static_cast<std::size_t>(r) * n + c];
    };
    return (1 - fw) * ((1 - fu) * at(r0, c0) + fu * at(r0, c0 + 1)) + fw * ((1 - fu) * at(r0 + 1, c0) + fu * at(r0 + 1, c0 + 1));
  }
};

void paint_layer(const CameraModel& cam, const Layer& layer, const scenes::TagMarker& marker,
                 const SynthOptions& o, std::vector<double>& img) {
  const int W = cam.width, H = cam.height;
  const double h = marker.half_extent();
  // Projected bounding box from points along the marker outline (distortion bends the sides).
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  bool whole = false;
  for (int e = 0; e < 4 && !whole; ++e)
    for (int i = 0; i <= 16; ++i) {
      const double t = -h + 2 * h * i / 16.0;
      const Vec2 q = e == 0 ? Vec2(t, -h) : e == 1 ? Vec2(h, t) : e == 2 ? Vec2(-t, h) : Vec2(-h, -t);
      const Vec3 pc = layer.cam_from_tag * Vec3(q.x(), q.y(), 0);
      const std::optional<Vec2> px = cam.project(pc);
      if (!px) {
        whole = true;
        break;
      }
      x0 = std::min(x0, px->x()), x1 = std::max(x1, px->x());
      y0 = std::min(y0, px->y()), y1 = std::max(y1, px->y());
    }
  const double pad = 2.0 + (o.filter == PixelFilter::kGaussian ? 3 * o.gaussian_sigma_px : 0.0);
  const int i0 = whole ? 0 : std::max(0, static_cast<int>(std::floor(x0 - pad)));
  const int i1 = whole ? W - 1 : std::min(W - 1, static_cast<int>(std::ceil(x1 + pad)));
  const int j0 = whole ? 0 : std::max(0, static_cast<int>(std::floor(y0 - pad)));
  const int j1 = whole ? H - 1 : std::min(H - 1, static_cast<int>(std::ceil(y1 + pad)));
  if (i0 > i1 || j0 > j1) return;

  if (o.filter == PixelFilter::kBox) {
    // Tag-plane points of the pixel corners (x +- 0.5, y +- 0.5), shared between pixels.
    const int gw = i1 - i0 + 2, gh = j1 - j0 + 2;
    std::vector<Vec2> grid(static_cast<std::size_t>(gw) * gh);
    std::vector<char> ok(grid.size(), 0);
    for (int j = 0; j < gh; ++j)
      for (int i = 0; i < gw; ++i) {
        const std::optional<Vec2> n = pixel_to_normalized(cam, Vec2(i0 + i - 0.5, j0 + j - 0.5), nullptr);
        const std::size_t k = static_cast<std::size_t>(j) * gw + i;
        if (n) ok[k] = layer.hit(*n, &grid[k]);
      }
    std::vector<Vec2> poly(4), a, b;
    for (int y = j0; y <= j1; ++y)
      for (int x = i0; x <= i1; ++x) {
        const int i = x - i0, j = y - j0;
        const std::size_t k00 = static_cast<std::size_t>(j) * gw + i;
        const std::size_t ks[4] = {k00, k00 + 1, k00 + 1 + gw, k00 + gw};
        bool all = true;
        for (int c = 0; c < 4; ++c) {
          all = all && ok[ks[c]];
          poly[c] = grid[ks[c]];
        }
        if (!all) continue;
        const double total = polygon_area(poly);
        if (!(total > 0)) continue;
        clip(poly, 0, -h, -1, a);
        clip(a, 0, h, 1, b);
        clip(b, 1, -h, -1, a);
        clip(a, 1, h, 1, b);
        if (b.size() < 3) continue;
        const double cov = std::clamp(polygon_area(b) / total, 0.0, 1.0);
        if (cov <= 0) continue;
        const double v = marker.average_reflectance(b);
        double& px = img[static_cast<std::size_t>(y) * W + x];
        px = cov * v + (1 - cov) * px;
      }
    return;
  }

  // Supersampled filters: offsets and weights within the pixel footprint.
  const int n = std::max(1, o.samples);
  std::vector<Vec2> offs;
  std::vector<double> wts;
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) {
      if (o.filter == PixelFilter::kGaussian) {
        const double r = 3 * o.gaussian_sigma_px;
        const Vec2 d(-r + 2 * r * (a + 0.5) / n, -r + 2 * r * (b + 0.5) / n);
        offs.push_back(d);
        wts.push_back(std::exp(-0.5 * d.squaredNorm() / (o.gaussian_sigma_px * o.gaussian_sigma_px)));
      } else {
        offs.emplace_back(-0.5 + (a + 0.5) / n, -0.5 + (b + 0.5) / n);
        wts.push_back(1.0);
      }
    }
  double wsum = 0;
  for (double w : wts) wsum += w;
  for (double& w : wts) w /= wsum;
  std::optional<Texture> tex;
  if (o.filter == PixelFilter::kBilinear) tex.emplace(marker, std::max(1, o.texels_per_cell));
  for (int y = j0; y <= j1; ++y)
    for (int x = i0; x <= i1; ++x) {
      Mat2 J;
      const std::optional<Vec2> n0 = pixel_to_normalized(cam, Vec2(x, y), &J);
      if (!n0) continue;
      double cov = 0, acc = 0;
      for (std::size_t s = 0; s < offs.size(); ++s) {
        Vec2 p;
        if (!layer.hit(*n0 + J * offs[s], &p)) continue;
        if (std::abs(p.x()) > h || std::abs(p.y()) > h) continue;
        cov += wts[s];
        acc += wts[s] * (tex ? tex->lookup(p, marker.white) : marker.reflectance(p.x(), p.y()));
      }
      if (cov <= 0) continue;
      double& px = img[static_cast<std::size_t>(y) * W + x];
      px = acc + (1 - cov) * px;
    }
}

}  // namespace

std::uint8_t srgb_encode(double v) {
  v = std::clamp(v, 0.0, 1.0);
  const double s = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1 / 2.4) - 0.055;
  return static_cast<std::uint8_t>(std::lround(std::clamp(s, 0.0, 1.0) * 255.0));
}

double srgb_decode(std::uint8_t value) {
  const double s = value / 255.0;
  return s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4);
}

Rigid3 tag_pose_cam(const Vec3& p_cam, double yaw, double pitch, double roll) {
  Rigid3 T = Rigid3::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Vec3::UnitY()) * Eigen::AngleAxisd(pitch, Vec3::UnitX()) *
                Eigen::AngleAxisd(roll, Vec3::UnitZ()))
                   .toRotationMatrix();
  T.translation() = p_cam;
  return T;
}

SynthResult synthesize(const CameraModel& camera, const Rigid3& T_world_cam,
                       const std::vector<SynthTag>& tags, const SynthOptions& o) {
  camera.Check();
  const int W = camera.width, H = camera.height;
  std::vector<double> img(static_cast<std::size_t>(W) * H, o.background);
  SynthResult out;
  const Mat4 T_cam_world = T_world_cam.inverse().matrix();
  for (int m = -1; m < static_cast<int>(o.mirrors.size()); ++m) {
    const Mat4 M = m < 0 ? Mat4::Identity() : reflection(o.mirrors[static_cast<std::size_t>(m)]);
    for (std::size_t t = 0; t < tags.size(); ++t) {
      const SynthTag& tag = tags[t];
      scenes::TagMarker marker;
      marker.family = tag.family;
      marker.id = tag.id;
      marker.size = tag.size;
      marker.border = tag.border;
      marker.black = tag.black;
      marker.white = tag.white;
      marker.T_world_tag = tag.T_world_tag;
      marker.Check();
      Layer layer;
      layer.cam_from_tag.matrix() = T_cam_world * M * tag.T_world_tag.matrix();
      const Affine3 tag_from_cam = layer.cam_from_tag.inverse();
      layer.origin_tag = tag_from_cam.translation();
      layer.dir_to_tag = tag_from_cam.linear();
      if (!(layer.origin_tag.z() < 0)) continue;  // the printed face looks along -z
      paint_layer(camera, layer, marker, o, img);

      SynthTruth tr;
      tr.tag = static_cast<int>(t);
      tr.mirror = m;
      tr.id = tag.id;
      tr.family = tag.family;
      tr.projected = true;
      const std::array<Vec3, 4> corners = tag_corners(tag.size);
      for (int k = 0; k < 4; ++k) {
        const std::optional<Vec2> px = camera.project(layer.cam_from_tag * corners[k]);
        if (!px) {
          tr.projected = false;
          continue;
        }
        tr.corners_px[k] = *px;
      }
      tr.inside = tr.projected;
      tr.shortest_side_px = std::numeric_limits<double>::infinity();
      for (int k = 0; k < 4 && tr.projected; ++k) {
        const Vec2& c = tr.corners_px[k];
        tr.inside = tr.inside && c.x() >= -0.5 && c.y() >= -0.5 && c.x() <= W - 0.5 && c.y() <= H - 0.5;
        tr.shortest_side_px = std::min(tr.shortest_side_px, (c - tr.corners_px[(k + 1) % 4]).norm());
      }
      out.truth.push_back(tr);
    }
  }
  for (const Occluder& oc : o.occluders) {
    const int x0 = std::max(0, static_cast<int>(std::floor(oc.x0 + 0.5)));
    const int x1 = std::min(W - 1, static_cast<int>(std::ceil(oc.x1 - 0.5)));
    const int y0 = std::max(0, static_cast<int>(std::floor(oc.y0 + 0.5)));
    const int y1 = std::min(H - 1, static_cast<int>(std::ceil(oc.y1 - 0.5)));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double cx = std::max(0.0, std::min(x + 0.5, oc.x1) - std::max(x - 0.5, oc.x0));
        const double cy = std::max(0.0, std::min(y + 0.5, oc.y1) - std::max(y - 0.5, oc.y0));
        double& px = img[static_cast<std::size_t>(y) * W + x];
        px = cx * cy * oc.value + (1 - cx * cy) * px;
      }
  }
  if (o.illumination_gradient != Vec2::Zero())
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        img[static_cast<std::size_t>(y) * W + x] *=
            1.0 + o.illumination_gradient.dot(Vec2(x, y) - o.illumination_origin);
  if (o.noise_sigma > 0) {
    std::mt19937_64 rng(o.seed);
    std::normal_distribution<double> noise(0.0, o.noise_sigma);
    for (double& v : img) v += noise(rng);
  }
  GreyImage& g = out.image;
  g.width = W;
  g.height = H;
  g.linear.resize(img.size());
  g.encoded.resize(img.size());
  for (std::size_t i = 0; i < img.size(); ++i) {
    g.encoded[i] = srgb_encode(img[i]);
    g.linear[i] = static_cast<float>(o.linear_from_encoded ? srgb_decode(g.encoded[i]) : img[i]);
  }
  return out;
}

}  // namespace lfsim::calib::test
