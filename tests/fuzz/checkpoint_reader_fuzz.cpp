// libFuzzer target: any bytes as a checkpoint, read on one rank. read_checkpoint's contract is
// to fill the store or throw InputError naming the file; anything else is a finding.
#include <mpi.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "engine/checkpoint.hpp"
#include "engine/errors.hpp"
#include "engine/particle_store.hpp"
#include "tests/fuzz/fuzz_input_file.hpp"

extern "C" int LLVMFuzzerInitialize(int* argc, char*** argv) {
  MPI_Init(argc, argv);
  std::atexit([] { MPI_Finalize(); });
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path path = grainflow::fuzz::write_input("checkpoint.h5", data, size);
  grainflow::ParticleStore store;
  try {
    (void)grainflow::read_checkpoint(path, store, MPI_COMM_SELF);
  } catch (const grainflow::InputError&) {
  }
  return 0;
}
