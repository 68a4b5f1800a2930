// thinlens: Mitsuba's perspective camera with a thin lens (depth of field).
// The pinhole part is perspective's (docs/design.md "Mitsuba sensors"); each
// camera ray starts at a point of the aperture disk and passes through the
// point where the pixel's pinhole ray meets the focus plane.
static const char* kDoc = R"(thinlens  (sensor)
  fov, fov_axis, focal_length  as perspective (default focal_length 50mm: 46.8 deg diagonal)
  to_world                 transform  camera-to-world in Mitsuba axes (x left, y up, z forward); rigid
  near_clip, far_clip      float      clip distances along z, m                          default 0.01, 10000
  aperture_radius          float      radius of the lens aperture, m; 0 is the pinhole   required
  focus_distance           float      distance of the focus plane along z, m             default far_clip
  (nested)                 film (hdrfilm), sampler
A point at depth z is blurred into a disk of radius f * aperture_radius * |1/z - 1/focus_distance|
  pixels (f the focal length in pixels); the focus plane is sharp. Ground truth (camera_model) is
  the pinhole, and so are AOVs (the ray through the lens centre); pixel footprints for exact
  marker edges are off for a non-zero aperture.
Example: <sensor type="thinlens"><float name="fov" value="40"/><float name="aperture_radius" value="0.02"/>
           <float name="focus_distance" value="3"/>
           <transform name="to_world"><lookat origin="0,0,5" target="0,0,0" up="0,1,0"/></transform></sensor>)";

#include <cmath>

#include "lfsim/core/error.h"
#include "sensors.h"

namespace lfsim::render {

LFSIM_EXPORT_PLUGIN(Sensor, "sensor", "thinlens", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  if (!n.has("aperture_radius")) n.fail("missing 'aperture_radius' (the lens aperture's radius in metres)");
  const double aperture = n.get_float("aperture_radius");
  if (!(aperture >= 0))
    n.fail(*n.find("aperture_radius"), "aperture_radius must be >= 0 m (0 is a pinhole), got " +
                                            std::to_string(aperture));
  // Without focus_distance the focus is at far_clip; read_projective checks both.
  const double focus = n.get_float("focus_distance", n.get_float("far_clip", 10000.0));
  return std::static_pointer_cast<Sensor>(read_projective(n, b, aperture, focus));
});

}  // namespace lfsim::render
