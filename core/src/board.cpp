#include "lfsim/core/board.h"
#include "lfsim/core/opencv_dictionary.h"

#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>

#include <opencv2/aruco/dictionary.hpp>

#include "lfsim/core/error.h"

namespace lfsim {
namespace {

// OpenCV's predefined dictionaries, in the order of cv::aruco::PREDEFINED_DICTIONARY_NAME.
struct DictionaryName {
  const char* name;
  cv::aruco::PREDEFINED_DICTIONARY_NAME id;
};
const DictionaryName kDictionaries[] = {
    {"DICT_4X4_50", cv::aruco::DICT_4X4_50},
    {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
    {"DICT_4X4_250", cv::aruco::DICT_4X4_250},
    {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000},
    {"DICT_5X5_50", cv::aruco::DICT_5X5_50},
    {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
    {"DICT_5X5_250", cv::aruco::DICT_5X5_250},
    {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000},
    {"DICT_6X6_50", cv::aruco::DICT_6X6_50},
    {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
    {"DICT_6X6_250", cv::aruco::DICT_6X6_250},
    {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000},
    {"DICT_7X7_50", cv::aruco::DICT_7X7_50},
    {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
    {"DICT_7X7_250", cv::aruco::DICT_7X7_250},
    {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000},
    {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL},
    {"DICT_APRILTAG_16h5", cv::aruco::DICT_APRILTAG_16h5},
    {"DICT_APRILTAG_25h9", cv::aruco::DICT_APRILTAG_25h9},
    {"DICT_APRILTAG_36h10", cv::aruco::DICT_APRILTAG_36h10},
    {"DICT_APRILTAG_36h11", cv::aruco::DICT_APRILTAG_36h11},
};

std::string known_dictionaries() {
  std::string known;
  for (const DictionaryName& d : kDictionaries) known += std::string(known.empty() ? "" : ", ") + d.name;
  return known;
}

// Every marker's bits, decoded once from OpenCV's byte list (rotation 0).
std::unique_ptr<ArucoDictionary> load_dictionary(const DictionaryName& d) {
  const cv::Ptr<cv::aruco::Dictionary> cv_dict = cv::aruco::getPredefinedDictionary(d.id);
  auto out = std::make_unique<ArucoDictionary>();
  out->name = d.name;
  out->bits = cv_dict->markerSize;
  out->count = cv_dict->bytesList.rows;
  out->max_correction = cv_dict->maxCorrectionBits;
  const int n = out->bits;
  out->table.resize(static_cast<std::size_t>(out->count) * n * n);
  for (int id = 0; id < out->count; ++id) {
    const cv::Mat bits = cv::aruco::Dictionary::getBitsFromByteList(cv_dict->bytesList.rowRange(id, id + 1), n);
    LFSIM_CHECK_EQ(bits.rows, n);
    LFSIM_CHECK_EQ(bits.cols, n);
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c)
        out->table[(static_cast<std::size_t>(id) * n + r) * n + c] = bits.at<std::uint8_t>(r, c) ? 1 : 0;
  }
  return out;
}

std::string num(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

}  // namespace

std::vector<std::uint8_t> ArucoDictionary::marker_bits(int id) const {
  if (id < 0 || id >= count)
    throw InputError("ArUco marker id " + std::to_string(id) + " is out of range for " + name + " (0.." +
                     std::to_string(count - 1) + ")");
  const std::size_t cells = static_cast<std::size_t>(bits) * bits;
  LFSIM_CHECK_EQ(table.size(), cells * count);
  return std::vector<std::uint8_t>(table.begin() + id * cells, table.begin() + (id + 1) * cells);
}

const ArucoDictionary& aruco_dictionary(const std::string& name) {
  static std::mutex mutex;
  static std::map<std::string, std::unique_ptr<ArucoDictionary>> loaded;
  std::lock_guard<std::mutex> lock(mutex);
  auto it = loaded.find(name);
  if (it != loaded.end()) return *it->second;
  for (const DictionaryName& d : kDictionaries)
    if (name == d.name) return *loaded.emplace(name, load_dictionary(d)).first->second;
  throw InputError("unknown ArUco dictionary '" + name + "'; expected one of: " + known_dictionaries());
}

int opencv_dictionary_id(const std::string& name) {
  for (const DictionaryName& d : kDictionaries)
    if (name == d.name) return static_cast<int>(d.id);
  throw InputError("unknown ArUco dictionary '" + name + "'; expected one of: " + known_dictionaries());
}

std::vector<std::string> aruco_dictionary_names() {
  std::vector<std::string> names;
  for (const DictionaryName& d : kDictionaries) names.emplace_back(d.name);
  return names;
}

void BoardLayout::Check() const {
  if (type != "charuco" && type != "checkerboard")
    throw InputError("board type '" + type + "': expected \"charuco\" or \"checkerboard\"");
  const int min_squares = is_charuco() ? 3 : 2;
  const int max_squares = 1000;
  for (auto [key, v] : {std::pair<const char*, int>{"squares_x", squares_x}, {"squares_y", squares_y}})
    if (v < min_squares || v > max_squares)
      throw InputError(std::string("board ") + key + " = " + std::to_string(v) + ": expected an integer in " +
                       std::to_string(min_squares) + ".." + std::to_string(max_squares) + " for a " + type);
  if (!std::isfinite(square) || square <= 0)
    throw InputError("board square = " + num(square) + ": expected a positive side in metres");
  if (!is_charuco()) return;
  if (!std::isfinite(marker) || marker <= 0 || marker >= square)
    throw InputError("board marker = " + num(marker) + ": expected a positive side in metres below square (" +
                     num(square) + ")");
  const ArucoDictionary& dict = aruco_dictionary(dictionary);  // throws for unknown names
  if (marker_count() > dict.count)
    throw InputError("board dictionary " + dictionary + " has " + std::to_string(dict.count) + " markers; a " +
                     std::to_string(squares_x) + " x " + std::to_string(squares_y) + " ChArUco board needs " +
                     std::to_string(marker_count()));
}

Vec3 BoardLayout::inner_corner(int k) const {
  LFSIM_CHECK(k >= 0 && k < inner_corner_count());
  const int r = k / (squares_x - 1);
  const int c = k % (squares_x - 1);
  return Vec3((c + 1) * square, (r + 1) * square, 0);
}

bool BoardLayout::black_square(int i, int j) const {
  LFSIM_CHECK(i >= 0 && i < squares_y && j >= 0 && j < squares_x);
  const bool swapped = is_charuco() && legacy && squares_y % 2 == 0;
  return ((i + j) % 2 == 0) != swapped;
}

int BoardLayout::marker_count() const {
  if (!is_charuco()) return 0;
  int n = 0;
  for (int i = 0; i < squares_y; ++i)
    for (int j = 0; j < squares_x; ++j) n += black_square(i, j) ? 0 : 1;
  return n;
}

std::array<int, 2> BoardLayout::marker_square(int m) const {
  LFSIM_CHECK(is_charuco());
  LFSIM_CHECK(m >= 0);
  // White squares per row: those j with black_square(i, j) false.
  int seen = 0;
  for (int i = 0; i < squares_y; ++i) {
    const int first = black_square(i, 0) ? 1 : 0;
    const int in_row = (squares_x - first + 1) / 2;
    if (m < seen + in_row) return {i, first + 2 * (m - seen)};
    seen += in_row;
  }
  LFSIM_CHECK(m < marker_count());
  return {-1, -1};
}

std::array<Vec3, 4> BoardLayout::marker_corners(int m) const {
  const auto [i, j] = marker_square(m);
  const double x0 = j * square + 0.5 * (square - marker);
  const double y0 = i * square + 0.5 * (square - marker);
  return {Vec3(x0, y0, 0), Vec3(x0 + marker, y0, 0), Vec3(x0 + marker, y0 + marker, 0),
          Vec3(x0, y0 + marker, 0)};
}

}  // namespace lfsim
