// The mesh file readers behind the obj, ply and serialized shape plugins,
// on bytes already in memory (the plugins read the file; the fuzz harnesses
// in fuzz/ call these directly). `path` names the input in errors. Each
// throws InputError for anything malformed.
#pragma once

#include <istream>
#include <string>

#include "lfsim/render/shapes.h"

namespace lfsim::render {

MeshData parse_obj(const std::string& path, std::istream& in, bool flip_tex);
MeshData parse_ply(const std::string& path, const std::string& data, bool flip_tex);
// Mesh `shape_index` of a Mitsuba .serialized file; *file_face_normals is the
// file's face-normals flag.
MeshData parse_serialized(const std::string& path, const std::string& bytes, long long shape_index,
                          bool* file_face_normals);

}  // namespace lfsim::render
