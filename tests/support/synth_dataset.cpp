#include "synth_dataset.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgcodecs.hpp>

#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"

namespace lfsim::calib::test {

namespace fs = std::filesystem;

namespace {

// A square facet of side 0.3 m centred on the plane's closest point to the
// origin, as the synthetic mirror arrays place them.
formats::FacetNominal nominal_facet(const Plane& p, int id) {
  formats::FacetNominal f;
  f.id = id;
  f.plane = p;
  const Vec3 c = p.n * p.d, a = p.n.unitOrthogonal(), b = p.n.cross(a);
  for (int k = 0; k < 4; ++k) f.corners_world[k] = c + 0.15 * ((k == 1 || k == 2) ? a : -a) + 0.15 * (k >= 2 ? b : -b);
  return f;
}

void write_image(const fs::path& file, const SynthResult& r, int bits) {
  cv::Mat img;
  if (bits == 8) {
    img = cv::Mat(r.image.height, r.image.width, CV_8UC1, const_cast<std::uint8_t*>(r.image.encoded.data())).clone();
  } else {
    img = cv::Mat(r.image.height, r.image.width, CV_16UC1);
    for (int y = 0; y < r.image.height; ++y)
      for (int x = 0; x < r.image.width; ++x)
        img.at<std::uint16_t>(y, x) =
            static_cast<std::uint16_t>(std::lround(65535.0 * std::clamp<double>(r.image.at(x, y), 0.0, 1.0)));
  }
  cv::imwrite(file.string(), img);
}

}  // namespace

// dataset.json and truth.json through lfsim_formats, as simulate writes them.
void write_synth_dataset(const fs::path& folder, const CameraModel& camera, const std::vector<SynthView>& views,
                         const std::vector<SynthTag>& tags, const SynthDatasetOptions& o) {
  fs::remove_all(folder);
  fs::create_directories(folder / "images");
  formats::Dataset ds;
  formats::Truth truth;
  if (o.write_camera) ds.camera = camera;
  truth.camera = camera;
  ds.images.encoding = o.bits == 8 ? "srgb" : "linear";
  ds.images.bits = o.bits;
  ds.default_family = tags.empty() ? "tag36h11" : tags.front().family;
  for (const SynthTag& t : tags) {
    formats::MarkerInfo m{t.id, t.family, t.size, std::nullopt};
    if (o.write_marker_map) m.T_world_tag = t.T_world_tag;
    ds.markers.push_back(m);
    formats::TruthTag tt;
    tt.id = t.id;
    tt.family = t.family;
    tt.size = t.size;
    tt.T_world_tag = t.T_world_tag;
    truth.tags.push_back(tt);
  }
  ds.facet_count = o.facet_count;
  for (std::size_t f = 0; f < o.nominal_layout.size(); ++f)
    ds.facet_layout.push_back(nominal_facet(o.nominal_layout[f], static_cast<int>(f)));

  for (std::size_t v = 0; v < views.size(); ++v) {
    SynthOptions so = o.image;
    so.seed = o.image.seed * 1000003u + v;
    so.occluders = views[v].occluders;
    const SynthResult r = synthesize(camera, views[v].T_world_cam, tags, so);
    const std::string image = "images/" + views[v].name + ".png";
    write_image(folder / image, r, o.bits);
    formats::ViewInfo vi;
    vi.name = views[v].name;
    vi.file = image;
    ds.views.push_back(vi);
    formats::TruthView tv;
    tv.name = views[v].name;
    tv.T_world_cam = views[v].T_world_cam;
    truth.views.push_back(tv);
    for (const SynthTruth& t : r.truth) {
      if (!t.projected) continue;
      formats::TruthObservation ob;
      ob.view = views[v].name;
      ob.tag = t.id;
      ob.facet = t.mirror;
      bool any = false;
      for (int k = 0; k < 4; ++k) {
        ob.corners_px[k] = t.corners_px[k];
        ob.visible[k] = t.corners_px[k].x() >= -0.5 && t.corners_px[k].x() <= camera.width - 0.5 &&
                        t.corners_px[k].y() >= -0.5 && t.corners_px[k].y() <= camera.height - 0.5;
        any = any || ob.visible[k];
      }
      if (!any) continue;
      ob.shortest_side_px = t.shortest_side_px;
      truth.observations.push_back(ob);
    }
  }
  formats::write_dataset(folder, ds);
  if (!o.write_truth) return;
  for (std::size_t f = 0; f < o.image.mirrors.size(); ++f) {
    formats::TruthFacet tf;
    static_cast<formats::FacetNominal&>(tf) = nominal_facet(o.image.mirrors[f], static_cast<int>(f));
    truth.facets.push_back(tf);
  }
  formats::write_truth(folder, truth);
}

Rigid3 mirror_camera_pose() {
  // Looking along +z with world y up: OpenCV x right = world -x, y down = world -y.
  Rigid3 T = Rigid3::Identity();
  T.linear() << -1, 0, 0, 0, -1, 0, 0, 0, 1;
  T.translation() = Vec3(0, 1.3, 0.1);
  return T;
}

std::vector<Plane> aimed_facets(const Vec3& target, std::vector<Vec3>* centres) {
  const Vec3 eye = mirror_camera_pose().translation();
  std::vector<Plane> planes;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      // Image top-left is world +x, +y for this camera.
      const Vec3 centre(0.31 * (1 - c), 1.3 + 0.31 * (1 - r), 1.1);
      Plane p;
      p.n = ((eye - centre).normalized() + (target - centre).normalized()).normalized();
      p.d = p.n.dot(centre);
      planes.push_back(p);
      if (centres) centres->push_back(centre);
    }
  return planes;
}

std::vector<SynthTag> room_tags(int count, double size) {
  // Walls: back z = -1.5 (facing +z), left x = -1.6 (facing +x), right x = +1.6 (facing -x).
  // The printed face looks along the tag's -z, so the tag's +z points into the wall.
  std::vector<SynthTag> tags;
  for (int i = 0; i < count; ++i) {
    SynthTag t;
    t.id = i;
    t.size = size * (i % 3 == 2 ? 0.65 : 1.0);
    const int wall = i % 3;
    // Distinct places for up to 45 tags: 5 columns x 3 rows per wall.
    const int k = i / 3;
    const double u = -1.0 + 0.5 * (k % 5), h = 0.75 + 0.45 * ((k / 5) % 3) + 0.15 * (k % 2);
    Mat3 R;  // columns: tag x, y, z in world
    Vec3 p;
    if (wall == 0) {
      p = Vec3(u, h, -1.5);
      R.col(2) = Vec3(0, 0, -1);
    } else if (wall == 1) {
      p = Vec3(-1.6, h, -1.2 + 0.5 * u);
      R.col(2) = Vec3(-1, 0, 0);
    } else {
      p = Vec3(1.6, h, -1.2 - 0.5 * u);
      R.col(2) = Vec3(1, 0, 0);
    }
    R.col(1) = Vec3(0, -1, 0);  // printed "down" is world -y
    R.col(0) = R.col(1).cross(R.col(2));
    const double roll = 0.3 * (i % 5 - 2);  // in-plane rotations
    R = R * Eigen::AngleAxisd(roll, Vec3::UnitZ()).toRotationMatrix();
    t.T_world_tag = Rigid3::Identity();
    t.T_world_tag.linear() = R;
    t.T_world_tag.translation() = p;
    tags.push_back(t);
  }
  return tags;
}

std::vector<SynthView> room_views(int count, double spread_m) {
  std::vector<SynthView> views;
  for (int i = 0; i < count; ++i) {
    const double a = count > 1 ? -0.5 + static_cast<double>(i) / (count - 1) : 0;
    const Vec3 eye(spread_m * a, 1.3 + 0.1 * std::sin(3.0 * i), 1.0 + 0.2 * std::cos(2.0 * i));
    const Vec3 target(-0.6 * a, 1.0 + 0.3 * std::cos(1.3 * i), -1.5);
    const Vec3 z = (target - eye).normalized();
    const Vec3 x = z.cross(Vec3(0, 1, 0)).normalized();  // OpenCV: x right, y down
    const Vec3 y = z.cross(x);
    SynthView v;
    char name[32];
    std::snprintf(name, sizeof name, "view_%03d", i);
    v.name = name;
    v.T_world_cam = Rigid3::Identity();
    v.T_world_cam.linear().col(0) = x;
    v.T_world_cam.linear().col(1) = y;
    v.T_world_cam.linear().col(2) = z;
    v.T_world_cam.translation() = eye;
    // Roll about the optical axis (up to +-17 deg) so that no two views share
    // an orientation: the principal point is then separable from rotation.
    v.T_world_cam.linear() = v.T_world_cam.linear() * Eigen::AngleAxisd(0.3 * std::sin(1.7 * i + 0.4), Vec3::UnitZ()).toRotationMatrix();
    views.push_back(v);
  }
  return views;
}

}  // namespace lfsim::calib::test
