// dataset.json (formats::read_dataset, which reads a folder: the input is
// written to <scratch>/dataset.json first). What the reader accepts, its
// writer must write in a form the reader accepts again: a refusal of our own
// output is a finding.
#include <stdexcept>

#include "harness.h"
#include "lfsim/formats/dataset.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace lfsim;
  fuzz::write_input("dataset.json", data, size);
  formats::Dataset ds;
  if (fuzz::refused([&] { ds = formats::read_dataset(fuzz::scratch_dir()); })) return 0;
  const std::string written = formats::dataset_text(ds);
  fuzz::write_input("dataset.json", reinterpret_cast<const std::uint8_t*>(written.data()), written.size());
  try {
    formats::read_dataset(fuzz::scratch_dir());
  } catch (const InputError& e) {
    throw std::logic_error(std::string("dataset.json: the reader refuses what the writer wrote: ") + e.what());
  }
  return 0;
}
