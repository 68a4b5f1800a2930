// OpenCV's number for a predefined ArUco dictionary (core/board.h names them
// as OpenCV's enum does, e.g. "DICT_4X4_50"): for the code that builds
// OpenCV's own objects (calibrate's board detector, tests), kept apart from
// core/board.h so that the geometry header does not change with it.
#pragma once

#include <string>

namespace lfsim {

// Its cv::aruco::PREDEFINED_DICTIONARY_NAME value. Throws InputError for an
// unknown name, listing the known ones.
int opencv_dictionary_id(const std::string& name);

}  // namespace lfsim
