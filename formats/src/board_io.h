// A board's "layout" object in dataset.json and truth.json (docs/dataset.md
// "Boards"): {"type", "squares_x", "squares_y", "square"} and, for a ChArUco
// board, "marker", "dictionary", "legacy". One reader, one writer.
#pragma once

#include <string>

#include "json_reader.h"
#include "lfsim/core/board.h"
#include "lfsim/core/error.h"

namespace lfsim::formats::detail {

inline BoardLayout read_board_layout(const JsonReader& r, const Json& j, const std::string& p) {
  r.object(j, p);
  BoardLayout b;
  b.type = r.string_at(j, p, "type");
  if (b.type != "charuco" && b.type != "checkerboard")
    r.fail(JsonReader::at_key(p, "type"), "\"charuco\" or \"checkerboard\", got \"" + b.type + "\"");
  const int min_squares = b.is_charuco() ? 3 : 2;
  b.squares_x = r.integer_at(j, p, "squares_x", min_squares, 1000);
  b.squares_y = r.integer_at(j, p, "squares_y", min_squares, 1000);
  b.square = r.number_at(j, p, "square");
  if (!(b.square > 0)) r.fail(JsonReader::at_key(p, "square"), "a positive side in metres");
  if (b.is_charuco()) {
    b.marker = r.number_at(j, p, "marker");
    if (!(b.marker > 0 && b.marker < b.square))
      r.fail(JsonReader::at_key(p, "marker"), "a positive side in metres below square");
    b.dictionary = r.string_at(j, p, "dictionary");
    if (const Json* l = r.find(j, p, "legacy")) b.legacy = r.boolean(*l, JsonReader::at_key(p, "legacy"));
  }
  try {
    b.Check();  // the dictionary's name and size
  } catch (const InputError& e) {
    r.fail(b.is_charuco() ? JsonReader::at_key(p, "dictionary") : p, "a valid board (" + e.detail() + ")");
  }
  return b;
}

inline Json board_layout_json(const BoardLayout& b) {
  Json j{{"type", b.type}, {"squares_x", b.squares_x}, {"squares_y", b.squares_y}, {"square", b.square}};
  if (b.is_charuco()) {
    j["marker"] = b.marker;
    j["dictionary"] = b.dictionary;
    j["legacy"] = b.legacy;
  }
  return j;
}

}  // namespace lfsim::formats::detail
