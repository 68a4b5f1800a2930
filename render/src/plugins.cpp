#include "plugins.h"

#include "lfsim/render/registry.h"

namespace lfsim::render {

void register_builtin_plugins() {
  register_shape_rectangle();
  register_shape_cube();
  register_shape_sphere();
  register_shape_disk();
  register_shape_obj();
  register_shape_ply();
  register_shape_serialized();
  register_shape_cylinder();
  register_shape_apriltag();
  register_shape_shapegroup();
  register_shape_instance();
  register_bsdf_diffuse();
  register_bsdf_conductor();
  register_bsdf_dielectric();
  register_bsdf_twosided();
  register_bsdf_roughconductor();
  register_bsdf_roughdielectric();
  register_bsdf_plastic();
  register_bsdf_thindielectric();
  register_bsdf_blendbsdf();
  register_bsdf_mask();
  register_bsdf_roughplastic();
  register_texture_bitmap();
  register_texture_checkerboard();
  register_emitter_area();
  register_emitter_point();
  register_emitter_constant();
  register_emitter_spot();
  register_emitter_directional();
  register_emitter_envmap();
  register_sensor_perspective();
  register_sensor_opencv();
  register_sensor_thinlens();
  register_sensor_orthographic();
  register_film_hdrfilm();
  register_rfilter_box();
  register_rfilter_tent();
  register_rfilter_gaussian();
  register_samplers();
  register_integrator_direct();
  register_integrator_path();
  register_integrator_aov();
  register_integrator_auto();
}

}  // namespace lfsim::render
