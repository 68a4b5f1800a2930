#include "lfsim/core/apriltag.h"

#include <cstdlib>
#include <map>
#include <memory>
#include <mutex>

#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagCircle21h7.h>
#include <apriltag/tagCircle49h12.h>
#include <apriltag/tagCustom48h12.h>
#include <apriltag/tagStandard41h12.h>
#include <apriltag/tagStandard52h13.h>

#include "lfsim/core/board.h"
#include "lfsim/core/error.h"

namespace lfsim {
namespace {

struct FamilyEntry {
  const char* name;
  apriltag_family_t* (*create)();
  void (*destroy)(apriltag_family_t*);
};

// tag36h11 with the 2-bit black border Kalibr prints on its AprilGrid
// (kalibr_create_target_pdf, borderBits = 2, and its detector's blackBorder):
// the same codes, the quad 10 cells across, the data bits one cell further in,
// one white cell around the black square (total_width 12).
apriltag_family_t* tag36h11b2_create() {
  apriltag_family_t* f = tag36h11_create();
  if (!f) return nullptr;
  f->width_at_border = 10;
  f->total_width = 12;
  for (uint32_t i = 0; i < f->nbits; ++i) ++f->bit_x[i], ++f->bit_y[i];
  return f;
}

void tag36h11b2_destroy(apriltag_family_t* f) {
  // tag36h11_destroy frees the same members tag36h11_create allocated; the
  // name string is the library's own.
  tag36h11_destroy(f);
}

const FamilyEntry kFamilies[] = {
    {"tag36h11", tag36h11_create, tag36h11_destroy},
    {"tag36h11b2", tag36h11b2_create, tag36h11b2_destroy},
    {"tag25h9", tag25h9_create, tag25h9_destroy},
    {"tag16h5", tag16h5_create, tag16h5_destroy},
    {"tagStandard41h12", tagStandard41h12_create, tagStandard41h12_destroy},
    {"tagStandard52h13", tagStandard52h13_create, tagStandard52h13_destroy},
    {"tagCircle21h7", tagCircle21h7_create, tagCircle21h7_destroy},
    {"tagCircle49h12", tagCircle49h12_create, tagCircle49h12_destroy},
    {"tagCustom48h12", tagCustom48h12_create, tagCustom48h12_destroy},
};

const FamilyEntry* find_entry(const std::string& name) {
  for (const FamilyEntry& e : kFamilies)
    if (name == e.name) return &e;
  return nullptr;
}

[[noreturn]] void unknown_family(const std::string& name) {
  std::string known;
  for (const FamilyEntry& e : kFamilies) known += std::string(known.empty() ? "" : ", ") + e.name;
  throw InputError("unknown AprilTag family '" + name + "'; expected one of: " + known);
}

// OpenCV's ArUco dictionaries by name (core/board.h): a marker is its
// 1-cell black border around the dictionary's bits, the quad its outer edge.
bool is_aruco_name(const std::string& name) {
  for (const std::string& n : aruco_dictionary_names())
    if (n == name) return true;
  return false;
}

struct Family {
  std::shared_ptr<apriltag_family_t> fam;  // null for an ArUco dictionary
  TagFamilyInfo info;
  std::map<int, std::vector<std::uint8_t>> patterns;
};

std::mutex g_mutex;
std::map<std::string, std::unique_ptr<Family>>& families() {
  static std::map<std::string, std::unique_ptr<Family>> m;
  return m;
}

Family& family_locked(const std::string& name) {
  auto& m = families();
  auto it = m.find(name);
  if (it != m.end()) return *it->second;
  auto f = std::make_unique<Family>();
  f->info.name = name;
  if (is_aruco_name(name)) {
    const ArucoDictionary& d = aruco_dictionary(name);
    f->info.width_at_border = f->info.total_width = d.bits + 2;
    f->info.ncodes = d.count;
    return *m.emplace(name, std::move(f)).first->second;
  }
  f->fam = make_apriltag_family(name);  // throws InputError for unknown names
  f->info.width_at_border = f->fam->width_at_border;
  f->info.total_width = f->fam->total_width;
  f->info.ncodes = static_cast<int>(f->fam->ncodes);
  f->info.reversed_border = f->fam->reversed_border;
  return *m.emplace(name, std::move(f)).first->second;
}

}  // namespace

std::shared_ptr<apriltag_family> make_apriltag_family(const std::string& name) {
  const FamilyEntry* e = find_entry(name);
  if (!e && is_aruco_name(name))
    throw InputError("tag family " + name + " is an OpenCV ArUco dictionary, which the AprilTag detector does not decode; "
                     "AprilTag families: " + [] {
                       std::string known;
                       for (const FamilyEntry& f : kFamilies) known += std::string(known.empty() ? "" : ", ") + f.name;
                       return known;
                     }());
  if (!e) unknown_family(name);
  apriltag_family_t* f = e->create();
  if (!f) throw InternalError("AprilTag: could not create family " + name);
  return std::shared_ptr<apriltag_family>(f, e->destroy);
}

std::vector<std::string> tag_family_names() {
  std::vector<std::string> names;
  for (const FamilyEntry& e : kFamilies) names.emplace_back(e.name);
  return names;
}

const TagFamilyInfo& tag_family(const std::string& name) {
  std::lock_guard<std::mutex> lock(g_mutex);
  return family_locked(name).info;
}

const std::vector<std::uint8_t>& tag_pattern(const std::string& family_name, int id) {
  std::lock_guard<std::mutex> lock(g_mutex);
  Family& f = family_locked(family_name);
  if (id < 0 || id >= f.info.ncodes)
    throw InputError("AprilTag id " + std::to_string(id) + " is out of range for family " +
                     family_name + " (0.." + std::to_string(f.info.ncodes - 1) + ")");
  auto it = f.patterns.find(id);
  if (it != f.patterns.end()) return it->second;
  if (!f.fam) {  // an ArUco marker: black border, the dictionary's bits inside
    const ArucoDictionary& d = aruco_dictionary(family_name);
    const std::vector<std::uint8_t> bits = d.marker_bits(id);
    const int n = f.info.total_width;
    std::vector<std::uint8_t> cells(static_cast<std::size_t>(n) * n, 0);
    for (int r = 1; r + 1 < n; ++r)
      for (int c = 1; c + 1 < n; ++c) cells[r * n + c] = bits[(r - 1) * d.bits + (c - 1)];
    return f.patterns.emplace(id, std::move(cells)).first->second;
  }
  // The library's own rendering of the code: one pixel per cell.
  image_u8_t* im = apriltag_to_image(f.fam.get(), id);
  const int n = f.info.total_width;
  LFSIM_CHECK_EQ(im->width, n);
  LFSIM_CHECK_EQ(im->height, n);
  std::vector<std::uint8_t> cells(static_cast<std::size_t>(n) * n);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) cells[r * n + c] = im->buf[r * im->stride + c] > 127 ? 1 : 0;
  // Debian's libapriltag does not export image_u8_destroy; the image and its
  // buffer come from calloc (image_u8_create_stride), so free both.
  std::free(im->buf);
  std::free(im);
  return f.patterns.emplace(id, std::move(cells)).first->second;
}

std::array<Vec3, 4> tag_corners(double size) {
  const double h = 0.5 * size;
  return {Vec3(-h, +h, 0), Vec3(+h, +h, 0), Vec3(+h, -h, 0), Vec3(-h, -h, 0)};
}

double tag_printed_side(const TagFamilyInfo& family, double size) {
  return size * family.total_width / family.width_at_border;
}

}  // namespace lfsim
