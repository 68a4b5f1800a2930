// truth.json (formats::read_truth, which reads a folder: the input is written
// to <scratch>/truth.json first), and the writer's output of what was
// accepted read back (a refusal of our own output is a finding).
#include <stdexcept>

#include "harness.h"
#include "lfsim/formats/truth.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace lfsim;
  fuzz::write_input("truth.json", data, size);
  std::optional<formats::Truth> t;
  if (fuzz::refused([&] { t = formats::read_truth(fuzz::scratch_dir()); }) || !t) return 0;
  const std::string written = formats::truth_text(*t);
  fuzz::write_input("truth.json", reinterpret_cast<const std::uint8_t*>(written.data()), written.size());
  try {
    formats::read_truth(fuzz::scratch_dir());
  } catch (const InputError& e) {
    throw std::logic_error(std::string("truth.json: the reader refuses what the writer wrote: ") + e.what());
  }
  return 0;
}
