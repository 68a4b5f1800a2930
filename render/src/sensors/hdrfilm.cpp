// hdrfilm: the film's resolution, crop window, pixel format and
// reconstruction filter. Rays are those of the full film; the image written
// is the crop window, pixel for pixel equal to that window of the full image.
static const char* kDoc = R"(hdrfilm  (film)
  width, height   integer   resolution of the full film, pixels             default 768, 576
  crop_offset_x, crop_offset_y  integer  top-left pixel of the crop window  default 0, 0
  crop_width, crop_height       integer  size of the crop window, pixels    default to the film's edge
  pixel_format    string    rgb | rgba | luminance | luminance_alpha | xyz | xyza   default rgb
                            (A = share of a pixel's camera rays that hit a surface; Y = luminance
                            0.2126 R + 0.7152 G + 0.0722 B of linear sRGB; X, Y, Z: CIE 1931, D65)
  component_format string   float16 | float32: EXR sample type (float16 clamps to +-65504)  default float32
  file_format     string    openexr (lfsim picks EXR or PNG from -o)        default openexr
  (nested)        rfilter (box, tent, gaussian, blackmanharris)                       default gaussian
Example: <film type="hdrfilm"><integer name="width" value="1280"/><integer name="height" value="960"/>
           <string name="pixel_format" value="rgba"/><rfilter type="box"/></film>)";

#include "lfsim/core/error.h"
#include "lfsim/core/limits.h"
#include "sensors.h"

namespace lfsim::render {

LFSIM_EXPORT_PLUGIN(FilmSpec, "film", "hdrfilm", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  auto f = std::make_shared<FilmSpec>();
  const long long w = n.get_integer("width", 768), h = n.get_integer("height", 576);
  if (w <= 0 || h <= 0 || w > 65536 || h > 65536)
    n.fail("film width and height must lie in 1..65536, got " + std::to_string(w) + "x" + std::to_string(h));
  f->width = static_cast<int>(w);
  f->height = static_cast<int>(h);

  // Crop window, checked parameter by parameter so that the error points
  // at the value that leaves the film.
  const long long cx = n.get_integer("crop_offset_x", 0), cy = n.get_integer("crop_offset_y", 0);
  if (cx < 0 || cx >= w)
    n.fail(*n.find("crop_offset_x"), "crop_offset_x must lie in 0.." + std::to_string(w - 1) +
                                         " (inside the film's width " + std::to_string(w) + "), got " +
                                         std::to_string(cx));
  if (cy < 0 || cy >= h)
    n.fail(*n.find("crop_offset_y"), "crop_offset_y must lie in 0.." + std::to_string(h - 1) +
                                         " (inside the film's height " + std::to_string(h) + "), got " +
                                         std::to_string(cy));
  const long long cw = n.get_integer("crop_width", w - cx), ch = n.get_integer("crop_height", h - cy);
  if (cw < 1 || cx + cw > w)
    n.fail(*n.find("crop_width"),  // the default, to the film's edge, always fits
           "the crop window's columns " + std::to_string(cx) + " + crop_width " + std::to_string(cw) +
               " must lie inside the film's width " + std::to_string(w) + " (crop_width 1.." +
               std::to_string(w - cx) + ")");
  if (ch < 1 || cy + ch > h)
    n.fail(*n.find("crop_height"),
           "the crop window's rows " + std::to_string(cy) + " + crop_height " + std::to_string(ch) +
               " must lie inside the film's height " + std::to_string(h) + " (crop_height 1.." +
               std::to_string(h - cy) + ")");
  if (cx != 0 || cy != 0 || cw != w || ch != h) {
    f->crop_x = static_cast<int>(cx);
    f->crop_y = static_cast<int>(cy);
    f->crop_width = static_cast<int>(cw);
    f->crop_height = static_cast<int>(ch);
  }

  const std::string pf = n.get_string("pixel_format", "rgb");
  if (pf == "rgb") f->pixel_format = PixelFormat::Rgb;
  else if (pf == "rgba") f->pixel_format = PixelFormat::Rgba;
  else if (pf == "luminance") f->pixel_format = PixelFormat::Luminance;
  else if (pf == "luminance_alpha") f->pixel_format = PixelFormat::LuminanceAlpha;
  else if (pf == "xyz") f->pixel_format = PixelFormat::Xyz;
  else if (pf == "xyza") f->pixel_format = PixelFormat::Xyza;
  else
    n.fail(*n.find("pixel_format"), "pixel_format '" + pf +
                                        "' is not supported; expected rgb, rgba, luminance, luminance_alpha, "
                                        "xyz or xyza");
  if (const scenes::Param* p = n.find("pixel_format")) f->pixel_format_where = p->where;
  // The crop window is rendered into memory as R, G, B (and A) in double:
  // refused before anything is allocated (core/limits.h).
  if (const std::string why = image_size_problem(cw, ch, has_alpha(f->pixel_format) ? 4 : 3, 8); !why.empty()) {
    const scenes::Param* at = n.find(cw != w ? "crop_width" : "width");
    const std::string msg = "the film" + std::string(cw != w || ch != h ? "'s crop window" : "") + " has " + why;
    if (at) n.fail(*at, msg);
    n.fail(msg);
  }
  const std::string cf = n.get_string("component_format", "float32");
  if (cf == "float16") f->exr_half = true;
  else if (cf != "float32")
    n.fail(*n.find("component_format"), "component_format '" + cf +
                                            "' cannot be honoured: lfsim writes EXR as float16 or float32 (PNG "
                                            "as 8-bit sRGB, chosen by the output name); expected float16 or "
                                            "float32");
  const std::string ff = n.get_string("file_format", "openexr");
  if (ff != "openexr")
    n.fail(*n.find("file_format"), "file_format '" + ff +
                                       "' is not supported; expected openexr (the output extension picks EXR "
                                       "or PNG)");
  if (auto rf = n.child_of("rfilter")) f->filter = b.create<Filter>(rf);
  else f->filter = b.default_filter();
  return f;
});

}  // namespace lfsim::render
