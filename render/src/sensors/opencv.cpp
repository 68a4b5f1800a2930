// opencv: a camera in the shared OpenCV model (lfsim extension): pinhole
// intrinsics with Brown-Conrady distortion exactly as cv::projectPoints,
// OpenCV pixel centres, OpenCV camera axes (x right, y down, z forward).
static const char* kDoc = R"(opencv  (sensor, lfsim extension)
  fx, fy          float      focal lengths, pixels                          required
  cx, cy          float      principal point, pixels (OpenCV centres)       default W/2 - 0.5, H/2 - 0.5
  k1, k2, p1, p2, k3  float  Brown-Conrady distortion                       default 0
  to_world        transform  T_world_cam in OpenCV axes, rigid              default identity
  (nested)        film (hdrfilm: the resolution), sampler
Example: <sensor type="opencv"><float name="fx" value="1000"/><float name="fy" value="1000"/>
           <float name="k1" value="-0.1"/><film type="hdrfilm"><integer name="width" value="1280"/>
           <integer name="height" value="960"/></film></sensor>)";

#include "lfsim/core/error.h"
#include "sensors.h"

namespace lfsim::render {

LFSIM_EXPORT_PLUGIN(Sensor, "sensor", "opencv", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  auto tmp = std::make_shared<CameraSensor>(CameraModel::pinhole(1, 1, 1, 1), Rigid3::Identity());
  read_film_and_sampler(n, b, *tmp);
  CameraModel cam;
  cam.width = tmp->film.width;
  cam.height = tmp->film.height;
  if (!n.has("fx") || !n.has("fy")) n.fail("missing 'fx' or 'fy' (focal lengths in pixels)");
  cam.fx = n.get_float("fx");
  cam.fy = n.get_float("fy");
  cam.cx = n.get_float("cx", 0.5 * cam.width - 0.5);
  cam.cy = n.get_float("cy", 0.5 * cam.height - 0.5);
  const char* names[5] = {"k1", "k2", "p1", "p2", "k3"};
  for (int k = 0; k < 5; ++k) cam.dist[k] = n.get_float(names[k], 0.0);
  try {
    cam.Check();
  } catch (const InputError& e) {
    n.fail(e.detail());
  }
  Rigid3 T_world_cam;
  if (!to_rigid(n.get_transform("to_world", Mat4::Identity()), &T_world_cam, 1e-6))
    n.fail(*n.find("to_world"), "the sensor's to_world (T_world_cam) must be rigid");
  auto s = std::make_shared<CameraSensor>(cam, T_world_cam);
  s->film = tmp->film;
  s->sampler = tmp->sampler;
  s->plugin = n.type;
  return s;
});

}  // namespace lfsim::render
