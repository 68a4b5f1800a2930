// hdrfilm: the film's resolution and reconstruction filter.
static const char* kDoc = R"(hdrfilm  (film)
  width, height   integer   resolution, pixels                          default 768, 576
  pixel_format    string    rgb (the only one written)                  default rgb
  file_format     string    openexr (lfsim picks EXR or PNG from -o)    default openexr
  (nested)        rfilter (box, tent, gaussian)                         default gaussian
Example: <film type="hdrfilm"><integer name="width" value="1280"/><integer name="height" value="960"/>
           <rfilter type="box"/></film>)";

#include "lfsim/core/error.h"
#include "sensors.h"

namespace lfsim::render {

void register_film_hdrfilm() {
  register_plugin<FilmSpec>("film", "hdrfilm", kDoc, [](const scenes::SceneNode& n, Builder& b) {
    auto f = std::make_shared<FilmSpec>();
    const long long w = n.get_integer("width", 768), h = n.get_integer("height", 576);
    if (w <= 0 || h <= 0 || w > 65536 || h > 65536)
      n.fail("film width and height must lie in 1..65536, got " + std::to_string(w) + "x" + std::to_string(h));
    f->width = static_cast<int>(w);
    f->height = static_cast<int>(h);
    const std::string pf = n.get_string("pixel_format", "rgb");
    if (pf != "rgb") n.fail(*n.find("pixel_format"), "pixel_format '" + pf + "' is not supported; expected rgb");
    const std::string ff = n.get_string("file_format", "openexr");
    if (ff != "openexr") n.fail(*n.find("file_format"), "file_format must be openexr (the output extension picks EXR or PNG)");
    if (auto rf = n.child_of("rfilter")) f->filter = b.create<Filter>(rf);
    else f->filter = default_filter();
    return f;
  });
}

}  // namespace lfsim::render
