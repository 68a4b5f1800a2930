// orthographic: Mitsuba's orthographic camera. Parallel rays along the
// camera's +z from the plane z = near_clip of to_world's frame, over the
// region x in [-1, 1], y in [-H/W, H/W] of that frame (square pixels, 2/W
// wide); to_world's scale sets the region's size in the world. Mitsuba's
// frame is x left, y up, so film column 0 is at x = +1 and row 0 at
// y = +H/W. With OpenCV pixel centres (docs/design.md) pixel (x, y) looks from
// X = 1 - (2x + 1)/W, Y = (H - 2y - 1)/W.
static const char* kDoc = R"(orthographic  (sensor)
  to_world                 transform  camera-to-world in Mitsuba axes (x left, y up, z forward):
                                      rotation, translation and a positive scale along each axis;
                                      the film spans x in [-1, 1], y in [-H/W, H/W] before it   default identity
  near_clip, far_clip      float      rays start at z = near_clip and run far_clip - near_clip, m   default 0.01, 10000
  (nested)                 film (hdrfilm), sampler
Has no pinhole camera model: simulation ground truth and the integrator study refuse it.
Example: <sensor type="orthographic"><transform name="to_world"><scale x="2" y="2"/>
           <lookat origin="0,0,5" target="0,0,0" up="0,1,0"/></transform></sensor>)";

#include <cmath>

#include "lfsim/core/error.h"
#include "sensors.h"

namespace lfsim::render {
namespace {

class OrthographicSensor final : public Sensor {
 public:
  OrthographicSensor(const Mat4& to_world, double near_z, double far_z, int W, int H)
      : to_world_(to_world), near_(near_z), far_(far_z), W_(W), H_(H) {
    dir_ = (to_world_.block<3, 3>(0, 0) * Vec3::UnitZ()).normalized();
    Mat3 R;
    for (int k = 0; k < 3; ++k) R.col(k) = to_world_.block<3, 1>(0, k).normalized();
    R.col(0) = -R.col(0);  // Mitsuba's x left, y up -> OpenCV's x right, y down
    R.col(1) = -R.col(1);
    T_world_cam_.linear() = R;
    T_world_cam_.translation() = to_world_.block<3, 1>(0, 3);
  }
  std::optional<Ray> ray_for_pixel(const Vec2& pixel) const override {
    const double X = 1.0 - (2.0 * pixel.x() + 1.0) / W_;
    const double Y = (H_ - 2.0 * pixel.y() - 1.0) / W_;
    Ray r;
    r.o = (to_world_ * Eigen::Vector4d(X, Y, near_, 1.0)).head<3>();
    r.d = dir_;
    r.tmin = 0;
    r.tmax = far_ - near_;
    return r;
  }
  Rigid3 T_world_cam() const override { return T_world_cam_; }

 private:
  Mat4 to_world_;
  double near_, far_;
  int W_, H_;
  Vec3 dir_;
  Rigid3 T_world_cam_ = Rigid3::Identity();
};

// Rotation, translation and positive scale along the frame's own axes: the
// linear part's columns are orthogonal and it keeps handedness.
bool is_scaled_rigid(const Mat4& m) {
  if (std::abs(m(3, 3) - 1.0) > 1e-12 || m.block<1, 3>(3, 0).cwiseAbs().maxCoeff() > 1e-12) return false;
  const Mat3 L = m.block<3, 3>(0, 0);
  for (int i = 0; i < 3; ++i) {
    if (!(L.col(i).norm() > 1e-12)) return false;
    for (int j = i + 1; j < 3; ++j)
      if (std::abs(L.col(i).dot(L.col(j))) > 1e-6 * L.col(i).norm() * L.col(j).norm()) return false;
  }
  return L.determinant() > 0;
}

}  // namespace

LFSIM_EXPORT_PLUGIN(Sensor, "sensor", "orthographic", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  auto tmp = std::make_shared<CameraSensor>(CameraModel::pinhole(1, 1, 1, 1), Rigid3::Identity());
  read_film_and_sampler(n, b, *tmp);
  const Mat4 to_world = n.get_transform("to_world", Mat4::Identity());
  if (!is_scaled_rigid(to_world))
    n.fail(*n.find("to_world"), "the orthographic sensor's to_world must be a rotation, a translation and a "
                                "positive scale along the camera's axes (no shear, no mirroring)");
  const double near_z = n.get_float("near_clip", 0.01), far_z = n.get_float("far_clip", 10000.0);
  if (!(near_z >= 0 && far_z > near_z)) n.fail("need 0 <= near_clip < far_clip");
  auto s = std::make_shared<OrthographicSensor>(to_world, near_z, far_z, tmp->film.width, tmp->film.height);
  s->film = tmp->film;
  s->sampler = tmp->sampler;
  s->plugin = n.type;
  return std::static_pointer_cast<Sensor>(s);
});

}  // namespace lfsim::render
