// calibration.json (formats::read_calibration; the input is written to
// <scratch>/calibration.json first), and the writer's output of what was
// accepted read back (a refusal of our own output is a finding).
#include <stdexcept>

#include "harness.h"
#include "lfsim/formats/calibration.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace lfsim;
  const std::filesystem::path file = fuzz::write_input("calibration.json", data, size);
  formats::Calibration c;
  if (fuzz::refused([&] { c = formats::read_calibration(file); })) return 0;
  formats::write_calibration(file, c);
  try {
    formats::read_calibration(file);
  } catch (const InputError& e) {
    throw std::logic_error(std::string("calibration.json: the reader refuses what the writer wrote: ") + e.what());
  }
  return 0;
}
