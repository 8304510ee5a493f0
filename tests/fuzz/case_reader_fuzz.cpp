// libFuzzer target: any bytes as a case file. read_case_file's contract is to return a case or
// throw InputError; anything else (a crash, a sanitizer report, another exception) is a finding.
#include <cstddef>
#include <cstdint>

#include "engine/case_reader.hpp"
#include "engine/errors.hpp"
#include "tests/fuzz/fuzz_input_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path path = grainflow::fuzz::write_input("case.toml", data, size);
  try {
    (void)grainflow::read_case_file(path);
  } catch (const grainflow::InputError&) {
  }
  return 0;
}
