// perspective: Mitsuba's pinhole camera. Converted to the shared camera model
// (docs/design.md "Mitsuba sensors"): Mitsuba's camera frame is x left, y up,
// z forward with pixel centres at +0.5, so T_world_cam = to_world *
// diag(-1, -1, 1, 1) and the centred principal point is cx = W/2 - 0.5.
static const char* kDoc = R"(perspective  (sensor)
  fov                      float      field of view, degrees, along fov_axis             default: from focal_length
  fov_axis                 string     x | y | diagonal | smaller | larger                default x
  focal_length             string     35 mm equivalent ("50mm"): sets the diagonal fov   default 50mm (46.8 deg diagonal)
  focus_distance           float      accepted as in Mitsuba; a pinhole is sharp at all depths, m
  to_world                 transform  camera-to-world in Mitsuba axes (x left, y up, z forward); rigid
  near_clip, far_clip      float      clip distances along z, m                          default 0.01, 10000
  (nested)                 film (hdrfilm), sampler
Example: <sensor type="perspective"><float name="fov" value="45"/>
           <transform name="to_world"><lookat origin="0,0,5" target="0,0,0" up="0,1,0"/></transform></sensor>)";

#include <cmath>

#include "lfsim/core/error.h"
#include "lfsim/render/warp.h"
#include "sensors.h"

namespace lfsim::render {

std::optional<Ray> ProjectiveSensor::clip(std::optional<Ray> r) const {
  if (!r) return r;
  const double dz = (inner_.T_world_cam().linear().transpose() * r->d).z();
  r->tmin = near_ / dz;
  r->tmax = far_ / dz;
  return r;
}

// Thin lens (Mitsuba's thinlens): the ray from a point A of the aperture disk
// (lens plane z = 0) through the point where the pinhole ray of the pixel
// meets the focus plane z = focus. Every ray of a pixel meets there, so the
// focus plane is imaged as by the pinhole. The ray from A reaches depth z at
// A (1 - z / focus) + z u (u the pixel's normalised coordinates), so a point
// at depth z is seen by the pixels u = q - A (1/z - 1/focus): a disk of radius
// f * aperture * |1/z - 1/focus| pixels around its pinhole image q.
std::optional<Ray> ProjectiveSensor::ray_for_sample(const Vec2& pixel, const Vec2& lens) const {
  if (aperture_ == 0) return ray_for_pixel(pixel);
  const std::optional<Vec3> d_cam = inner_.camera_model()->unproject(pixel);
  if (!d_cam) return std::nullopt;
  const Vec3 focus_p = *d_cam * (focus_ / d_cam->z());
  // Mitsuba's lens frame is x left, y up: the same disk point in OpenCV axes.
  const Vec2 disk = aperture_ * square_to_disk_concentric(lens);
  const Vec3 a(-disk.x(), -disk.y(), 0.0);
  const Rigid3 T = inner_.T_world_cam();
  Ray r;
  r.o = T * a;
  r.d = (T.linear() * (focus_p - a)).normalized();
  return clip(r);
}

std::shared_ptr<ProjectiveSensor> read_projective(const scenes::SceneNode& n, Builder& b, double aperture,
                                                  double focus_distance) {
  auto tmp = std::make_shared<CameraSensor>(CameraModel::pinhole(1, 1, 1, 1), Rigid3::Identity());
  read_film_and_sampler(n, b, *tmp);
  const int W = tmp->film.width, H = tmp->film.height;
  // Mitsuba 3's parse_fov: `fov` along `fov_axis`, or a 35 mm equivalent
  // `focal_length` (default 50mm), which sets the diagonal field of view of
  // a 36 x 24 mm frame.
  double fov;
  std::string axis;
  if (n.has("fov") && n.has("focal_length"))
    n.fail(*n.find("focal_length"), "give either 'fov' or 'focal_length', not both");
  if (n.has("fov")) {
    fov = n.get_float("fov");
    if (!(fov > 0 && fov < 180)) n.fail(*n.find("fov"), "fov must lie in (0, 180) degrees");
    axis = n.get_string("fov_axis", "x");
  } else {
    const std::string text = n.get_string("focal_length", "50mm");
    std::string number = text;
    if (number.size() > 2 && number.compare(number.size() - 2, 2, "mm") == 0) number.resize(number.size() - 2);
    double mm = 0;
    std::size_t used = 0;
    try {
      mm = std::stod(number, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != number.size() || !(mm > 0) || !std::isfinite(mm))
      n.fail(*n.find("focal_length"), "focal_length must be a positive length in millimetres such as \"50mm\", got '" +
                                          text + "'");
    fov = 2.0 * std::atan(std::sqrt(36.0 * 36.0 + 24.0 * 24.0) / (2.0 * mm)) * 180.0 / kPi;
    if (n.has("fov_axis")) n.fail(*n.find("fov_axis"), "fov_axis applies to 'fov'; a focal_length sets the diagonal");
    axis = "diagonal";
  }
  // A pinhole is in focus at every depth: Mitsuba's projective cameras take
  // focus_distance all the same.
  if (n.has("focus_distance") && !(n.get_float("focus_distance") > 0))
    n.fail(*n.find("focus_distance"),
           "focus_distance must be > 0 m, got " + std::to_string(n.get_float("focus_distance")));
  if (axis == "smaller") axis = W <= H ? "x" : "y";
  if (axis == "larger") axis = W >= H ? "x" : "y";
  double half_extent;
  if (axis == "x") half_extent = 0.5 * W;
  else if (axis == "y") half_extent = 0.5 * H;
  else if (axis == "diagonal") half_extent = 0.5 * std::hypot(W, H);
  else n.fail(*n.find("fov_axis"), "fov_axis must be x, y, diagonal, smaller or larger, got '" + axis + "'");
  const double f = half_extent / std::tan(0.5 * fov * kPi / 180.0);
  CameraModel cam = CameraModel::pinhole(W, H, f, f);
  const Mat4 to_world = n.get_transform("to_world", Mat4::Identity());
  Rigid3 T_world_cam;
  if (!to_rigid(to_world * mitsuba_to_opencv(), &T_world_cam, 1e-6))
    n.fail(*n.find("to_world"), "the sensor's to_world must be rigid (rotation and translation only)");
  const double near_z = n.get_float("near_clip", 0.01), far_z = n.get_float("far_clip", 10000.0);
  if (!(near_z >= 0 && far_z > near_z)) n.fail("need 0 <= near_clip < far_clip");
  auto s = std::make_shared<ProjectiveSensor>(CameraSensor(cam, T_world_cam), near_z, far_z, aperture, focus_distance);
  s->film = tmp->film;
  s->sampler = tmp->sampler;
  s->plugin = n.type;
  return s;
}

LFSIM_EXPORT_PLUGIN(Sensor, "sensor", "perspective", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  return std::static_pointer_cast<Sensor>(read_projective(n, b, 0.0, 1.0));
});

}  // namespace lfsim::render
