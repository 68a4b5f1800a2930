// Image decoding, every way the project reads an image file (each takes a
// path: the input is written to a file first, named .exr for OpenEXR's magic
// number and .png otherwise, as textures and dataset images are):
//  - render::read_image (OpenImageIO; textures, environment maps), encoded and raw;
//  - calib::check_image_sizes (OpenImageIO, the header only);
//  - calib::load_grey (OpenCV; dataset images) as 8-bit sRGB and as 16-bit
//    linear sensor-model images with a black level.
#include <cstring>

#include <OpenImageIO/imageio.h>

#include "harness.h"
#include "lfsim/calib/dataset.h"
#include "lfsim/render/image_io.h"

// Fuzz-only setting: OpenImageIO tries only the reader the extension names
// (by default it tries every format it knows on a file its reader refuses,
// which is most of a fuzzer's inputs and costs about 0.1 s each); one thread.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  OIIO::attribute("try_all_readers", 0);
  OIIO::attribute("threads", 1);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace lfsim;
  const bool exr = size >= 4 && std::memcmp(data, "\x76\x2f\x31\x01", 4) == 0;
  const std::filesystem::path file = fuzz::write_input(exr ? "image.exr" : "image.png", data, size);
  fuzz::refused([&] { render::read_image(file, false /* raw */); });
  fuzz::refused([&] { render::read_image(file, true /* raw */); });

  calib::Dataset ds;
  ds.root = fuzz::scratch_dir();
  ds.views.push_back({"view", file.filename().string(), file, std::nullopt, std::nullopt});
  fuzz::refused([&] { calib::check_image_sizes(ds); });

  calib::ImageEncoding srgb8;
  fuzz::refused([&] { calib::load_grey(file, srgb8); });
  calib::ImageEncoding linear16;
  linear16.encoding = "linear";
  linear16.bits = 16;
  linear16.adc_bits = 12;
  linear16.black_level_dn = 64;
  fuzz::refused([&] { calib::load_grey(file, linear16); });
  return 0;
}
