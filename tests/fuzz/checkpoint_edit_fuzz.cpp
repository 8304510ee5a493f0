// libFuzzer target: valid checkpoints edited through HDF5 itself, then read on one rank. Bytes
// flipped in a file rarely get past HDF5's own metadata checksums (checkpoint_reader_fuzz), so
// here the input is a list of edits, made with HDF5's API so that the file stays well-formed:
// attributes rewritten (any value, another type) or deleted, datasets deleted, replaced by
// others of any type and shape (written or only declared), or overwritten in part. That reaches
// the reader's own checks. read_checkpoint's contract is to fill the store or throw InputError
// naming the file; anything else is a finding.
#include <hdf5.h>
#include <mpi.h>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "engine/checkpoint.hpp"
#include "engine/errors.hpp"
#include "engine/particle_store.hpp"
#include "tests/fuzz/fuzz_input_file.hpp"

namespace {

namespace fs = std::filesystem;

// The files the edits start from: two older versions as shipped, and the current version
// written at start-up from one of them.
std::vector<fs::path> bases;

constexpr std::array<const char*, 12> kDatasets = {
    "particles/id",   "particles/radius", "particles/layer", "particles/x",
    "particles/v",    "particles/w",      "particles/x3",    "particles/order_key",
    "contacts/count", "contacts/partner", "contacts/spring", "contacts/rolling"};
constexpr std::array<const char*, 14> kAttributes = {
    "format",        "version",        "case_name",  "step",
    "time_s",        "particle_count", "ranks",      "settled_time_s",
    "max_radius_m",  "time_step_s",    "integrator", "tangential_model",
    "rolling_model", "checksum"};

// Reads the input front to back; past its end every read is zero.
struct Input {
  const std::uint8_t* data;
  std::size_t size;
  std::size_t at = 0;
  bool done() const { return at >= size; }
  std::uint8_t byte() { return at < size ? data[at++] : 0; }
  template <class T>
  T value() {
    T v{};
    const std::size_t n = std::min(sizeof(T), size - std::min(at, size));
    if (n > 0) std::memcpy(&v, data + at, n);
    at += sizeof(T);
    return v;
  }
  std::string text() {
    std::string s(byte() % 24, '\0');
    for (char& c : s) c = static_cast<char>(byte());
    return s;
  }
};

hid_t type_of(std::uint8_t k) {
  const std::array<hid_t, 6> types = {H5T_STD_U64LE, H5T_IEEE_F64LE, H5T_STD_I32LE,
                                      H5T_STD_U8LE,  H5T_STD_U32LE,  H5T_IEEE_F32LE};
  return types[k % types.size()];
}

void rewrite_attribute(hid_t root, const char* name, Input& in) {
  if (H5Aexists(root, name) > 0) H5Adelete(root, name);
  const std::uint8_t kind = in.byte() % 4;
  const hid_t space = H5Screate(H5S_SCALAR);
  hid_t type = -1;
  std::array<std::uint8_t, 8> value{};
  std::string s;
  if (kind == 3) {
    s = in.text();
    type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, s.size() + 1);
  } else {
    type = H5Tcopy(kind == 0 ? H5T_NATIVE_DOUBLE : kind == 1 ? H5T_NATIVE_INT64 : H5T_NATIVE_INT);
    value = in.value<std::array<std::uint8_t, 8>>();
  }
  const hid_t a = H5Acreate2(root, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  if (a >= 0) {
    H5Awrite(a, type, kind == 3 ? static_cast<const void*>(s.c_str()) : value.data());
    H5Aclose(a);
  }
  H5Tclose(type);
  H5Sclose(space);
}

// A dataset in place of `path`: any type, 1 or 2 dimensions, small or huge, written from the
// input or only declared.
void replace_dataset(hid_t file, const char* path, Input& in) {
  if (H5Lexists(file, path, H5P_DEFAULT) > 0) H5Ldelete(file, path, H5P_DEFAULT);
  const hid_t type = type_of(in.byte());
  const std::uint8_t shape = in.byte();
  const hsize_t rows = shape & 0x80 ? hsize_t{1} << (20 + shape % 24) : shape % 70;
  const hsize_t dims[2] = {rows, static_cast<hsize_t>(1 + in.byte() % 4)};
  const hid_t space = H5Screate_simple(shape & 0x40 ? 2 : 1, dims, nullptr);
  const hid_t d = H5Dcreate2(file, path, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  const std::size_t bytes = rows * dims[1] * H5Tget_size(type);
  if (d >= 0 && (shape & 0x80) == 0 && bytes <= 1 << 16) {
    std::vector<std::uint8_t> fill(bytes);
    for (std::uint8_t& b : fill) b = in.byte();
    H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, fill.data());
  }
  if (d >= 0) H5Dclose(d);
  H5Sclose(space);
}

// Overwrites the start of a dataset's storage with input bytes, in its own type.
void overwrite_dataset(hid_t file, const char* path, Input& in) {
  if (H5Lexists(file, path, H5P_DEFAULT) <= 0) return;
  const hid_t d = H5Dopen2(file, path, H5P_DEFAULT);
  if (d < 0) return;
  const hid_t type = H5Dget_type(d);
  const hid_t space = H5Dget_space(d);
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  if (n > 0 && n <= 1 << 14) {
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(n) * H5Tget_size(type));
    H5Dread(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data());
    const std::size_t k = std::min<std::size_t>(bytes.size(), 1 + in.byte() % 64);
    for (std::size_t i = 0; i < k; ++i) bytes[i] = in.byte();
    H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data());
  }
  H5Sclose(space);
  H5Tclose(type);
  H5Dclose(d);
}

void apply_edits(const fs::path& path, Input& in) {
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (file < 0) return;
  const hid_t root = H5Gopen2(file, "/", H5P_DEFAULT);
  for (int edits = 0; edits < 8 && !in.done(); ++edits) {
    const std::uint8_t op = in.byte();
    const char* attribute = kAttributes[in.byte() % kAttributes.size()];
    const char* dataset = kDatasets[in.byte() % kDatasets.size()];
    switch (op % 5) {
      case 0:
        rewrite_attribute(root, attribute, in);
        break;
      case 1:
        if (H5Aexists(root, attribute) > 0) H5Adelete(root, attribute);
        break;
      case 2:
        if (H5Lexists(file, dataset, H5P_DEFAULT) > 0) H5Ldelete(file, dataset, H5P_DEFAULT);
        break;
      case 3:
        replace_dataset(file, dataset, in);
        break;
      default:
        overwrite_dataset(file, dataset, in);
    }
  }
  H5Gclose(root);
  H5Fclose(file);
}

// The current version, written from the shipped version-4 file: the same particles and springs.
fs::path current_version_base(const fs::path& from, const fs::path& dir) {
  grainflow::ParticleStore store;
  grainflow::CheckpointMeta meta = grainflow::read_checkpoint(from, store, MPI_COMM_SELF);
  meta.max_radius_m = 1.2e-3;
  const fs::path to = dir / "current.h5";
  grainflow::write_checkpoint(to, meta, store, MPI_COMM_SELF);
  return to;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int* argc, char*** argv) {
  MPI_Init(argc, argv);
  std::atexit([] { MPI_Finalize(); });
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // the edits' own failures are expected
  const fs::path shipped = fs::path(GRAINFLOW_SOURCE_DIR) / "tests/data/checkpoints";
  const fs::path dir = grainflow::fuzz::write_input("base", nullptr, 0).parent_path();
  bases = {shipped / "version1.h5", shipped / "order_keys.h5",
           current_version_base(shipped / "order_keys.h5", dir)};
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Input in{data, size};
  const fs::path& base = bases[in.byte() % bases.size()];
  const fs::path path = grainflow::fuzz::write_input("edited.h5", nullptr, 0);
  fs::copy_file(base, path, fs::copy_options::overwrite_existing);
  apply_edits(path, in);
  grainflow::ParticleStore store;
  try {
    (void)grainflow::read_checkpoint(path, store, MPI_COMM_SELF);
  } catch (const grainflow::InputError&) {
  }
  return 0;
}
