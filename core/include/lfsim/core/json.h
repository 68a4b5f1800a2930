// JSON helpers shared by datasets, rigs and reports (nlohmann-json).
// Matrices are 4x4 row-major nested arrays (docs/design.md).
#pragma once

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "lfsim/core/camera.h"
#include "lfsim/core/transform.h"

namespace lfsim {

using Json = nlohmann::json;

Json to_json(const Mat4& m);
// Throws InputError naming `what` (file and key) unless `j` is a 4x4 array of numbers.
Mat4 mat4_from_json(const Json& j, const std::string& what);

Json to_json(const CameraModel& camera);
CameraModel camera_from_json(const Json& j, const std::string& what);

// Reads and parses a JSON file; errors name the file, line and column.
Json read_json_file(const std::filesystem::path& path);
// Writes to a temporary name in the same folder, then renames: readers never
// see a half-written file.
void write_json_file_atomic(const std::filesystem::path& path, const Json& j);
// Same for arbitrary bytes.
void write_file_atomic(const std::filesystem::path& path, const std::string& bytes);

}  // namespace lfsim
