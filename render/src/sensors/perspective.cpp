// perspective: Mitsuba's pinhole camera. Converted to the shared camera model
// (DESIGN.md "Mitsuba sensors"): Mitsuba's camera frame is x left, y up,
// z forward with pixel centres at +0.5, so T_world_cam = to_world *
// diag(-1, -1, 1, 1) and the centred principal point is cx = W/2 - 0.5.
static const char* kDoc = R"(perspective  (sensor)
  fov                      float      field of view, degrees, along fov_axis             default 39.3077
  fov_axis                 string     x | y | diagonal | smaller | larger                default x
  to_world                 transform  camera-to-world in Mitsuba axes (x left, y up, z forward); rigid
  near_clip, far_clip      float      clip distances along z, m                          default 0.01, 10000
  (nested)                 film (hdrfilm), sampler
Example: <sensor type="perspective"><float name="fov" value="45"/>
           <transform name="to_world"><lookat origin="0,0,5" target="0,0,0" up="0,1,0"/></transform></sensor>)";

#include <cmath>

#include "lfsim/core/error.h"
#include "sensors.h"

namespace lfsim::render {
namespace {

class ClippedSensor final : public Sensor {
 public:
  ClippedSensor(CameraSensor inner, double near_z, double far_z)
      : inner_(std::move(inner)), near_(near_z), far_(far_z) {}
  std::optional<Ray> ray_for_pixel(const Vec2& pixel) const override {
    return clip(inner_.ray_for_pixel(pixel));
  }
  std::optional<Ray> ray_for_pixel_centre(int x, int y) const override {
    return clip(inner_.ray_for_pixel_centre(x, y));
  }
  const CameraModel* camera_model() const override { return inner_.camera_model(); }
  Rigid3 T_world_cam() const override { return inner_.T_world_cam(); }

 private:
  std::optional<Ray> clip(std::optional<Ray> r) const {
    if (!r) return r;
    const double dz = (inner_.T_world_cam().linear().transpose() * r->d).z();
    r->tmin = near_ / dz;
    r->tmax = far_ / dz;
    return r;
  }
  CameraSensor inner_;
  double near_, far_;
};

}  // namespace

void register_sensor_perspective() {
  register_plugin<Sensor>("sensor", "perspective", kDoc, [](const scenes::SceneNode& n, Builder& b) {
    auto tmp = std::make_shared<CameraSensor>(CameraModel::pinhole(1, 1, 1, 1), Rigid3::Identity());
    read_film_and_sampler(n, b, *tmp);
    const int W = tmp->film.width, H = tmp->film.height;
    const double fov = n.get_float("fov", 39.3077);
    if (!(fov > 0 && fov < 180)) n.fail(*n.find("fov"), "fov must lie in (0, 180) degrees");
    std::string axis = n.get_string("fov_axis", "x");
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
    auto s = std::make_shared<ClippedSensor>(CameraSensor(cam, T_world_cam), near_z, far_z);
    s->film = tmp->film;
    s->sampler = tmp->sampler;
    return s;
  });
}

}  // namespace lfsim::render
