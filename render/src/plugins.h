// Registration functions of the built-in plugins, one per plugin file.
#pragma once

namespace lfsim::render {
void register_shape_rectangle();
void register_shape_cube();
void register_shape_sphere();
void register_shape_disk();
void register_shape_obj();
void register_shape_ply();
void register_shape_serialized();
void register_shape_cylinder();
void register_shape_apriltag();
void register_shape_shapegroup();
void register_shape_instance();
void register_bsdf_diffuse();
void register_bsdf_conductor();
void register_bsdf_dielectric();
void register_bsdf_twosided();
void register_bsdf_roughconductor();
void register_bsdf_roughdielectric();
void register_bsdf_plastic();
void register_bsdf_thindielectric();
void register_bsdf_blendbsdf();
void register_bsdf_mask();
void register_bsdf_roughplastic();
void register_texture_bitmap();
void register_texture_checkerboard();
void register_emitter_area();
void register_emitter_point();
void register_emitter_constant();
void register_emitter_spot();
void register_emitter_directional();
void register_emitter_envmap();
void register_sensor_perspective();
void register_sensor_opencv();
void register_sensor_thinlens();
void register_sensor_orthographic();
void register_film_hdrfilm();
void register_rfilter_box();
void register_rfilter_tent();
void register_rfilter_gaussian();
void register_samplers();
void register_integrator_direct();
void register_integrator_path();
void register_integrator_aov();
void register_integrator_auto();
}  // namespace lfsim::render
