#pragma once
// What the checkpoint tests share under mpirun: a directory every rank sees, the written states
// (every writer rank's particles from a generator seeded by its rank), reading them back bit for
// bit, and the tools for damaged files (refusals, flipped bits, edited copies).
#include <gtest/gtest.h>
#include <hdf5.h>
#include <mpi.h>
#include <stdlib.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "checkpoint_test_config.hpp"
#include "engine/case_reader.hpp"
#include "engine/checkpoint.hpp"
#include "engine/communicator.hpp"
#include "engine/contact_history.hpp"
#include "engine/errors.hpp"
#include "engine/particle_store.hpp"
#include "support/mpi_checks.hpp"
#include "support/test_case.hpp"

namespace grainflow::checkpoint_testing {

namespace fs = std::filesystem;

inline int world_rank() {
  return rank_of(MPI_COMM_WORLD);
}
inline int world_size() {
  return size_of(MPI_COMM_WORLD);
}

inline std::string broadcast(std::string s, MPI_Comm comm = MPI_COMM_WORLD) {
  return comm::broadcast(std::move(s), 0, comm);
}
inline bool broadcast(bool b) {
  return comm::broadcast(b ? 1 : 0, 0, MPI_COMM_WORLD) != 0;
}

using testing::Checks;

/// A fresh directory under /tmp, the same on every rank; removed with its content at the end.
class TempDir {
 public:
  TempDir() {
    std::string name;
    if (world_rank() == 0) {
      std::string pattern = "/tmp/ckpt-test-" + std::to_string(::getpid()) + "-XXXXXX";
      if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
      name = pattern;
    }
    path_ = broadcast(name);
  }
  ~TempDir() {
    MPI_Barrier(MPI_COMM_WORLD);
    std::error_code ec;
    if (world_rank() == 0) fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  fs::path operator/(const std::string& name) const { return path_ / name; }

 private:
  fs::path path_;
};

// ---------------------------------------------------------------------------------------------
// The written states.

/// What the writers hold: particles on writer rank r (none on rank 1 when empty_rank and there
/// are 2 or more writers), and whether any have contact springs.
struct Layout {
  std::size_t base = 40;
  bool empty_rank = true;
  bool springs = true;
};

inline std::size_t count_on(int rank, int ranks, const Layout& layout) {
  if (layout.base == 0) return 0;
  if (layout.empty_rank && ranks >= 2 && rank == 1) return 0;
  return layout.base + 5 * static_cast<std::size_t>(rank);
}

/// Random, valid state of writer `rank` of `ranks`: every field, every Gear derivative non-zero
/// (a few signed zeros and subnormals for the bit-exactness), histories of 0 to kSlots entries
/// mixing particle partners and wall keys.
inline ParticleStore random_store(int rank, int ranks, std::uint64_t seed, const Layout& layout) {
  std::mt19937_64 rng(seed * 7919 + static_cast<std::uint64_t>(rank));
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const auto vec = [&](double scale) -> Vec3 {
    return Vec3(unit(rng), unit(rng), unit(rng)) * scale;
  };

  ParticleStore s;
  // Gear's derivatives only where the recorded integrator is Gear's, as a run stores them.
  const bool gear = testing::checkpoint_test_config(seed).integrator == IntegratorKind::kGear5;
  s.set_gear_derivatives(gear);
  const std::size_t n = count_on(rank, ranks, layout);
  s.append_locals(n);
  for (std::size_t i = 0; i < n; ++i) {
    s.id[i] = rng() & kMaxKeyedId;  // as the partner keys hold them
    s.radius[i] = 1.0e-3 + 1.0e-4 * unit(rng);
    s.layer[i] = static_cast<std::int32_t>(static_cast<std::uint32_t>(rng()));
    s.x[i] = vec(0.1);
    s.v[i] = vec(1.0);
    s.a[i] = vec(10.0);
    s.w[i] = vec(100.0);
    s.dw[i] = vec(1.0e4);
    if (gear) {
      s.x3[i] = vec(1.0e3);
      s.x4[i] = vec(1.0e6);
      s.x5[i] = vec(1.0e9);
      s.w3[i] = vec(1.0e7);
      s.w4[i] = vec(1.0e10);
      s.w5[i] = vec(1.0e13);
    }
    if (!layout.springs) continue;
    // Counts 0..kSlots, with particle 1 full and every 5th without contacts.
    const int count = i % 5 == 0 ? 0 : i == 1 ? 16 : static_cast<int>(rng() % (16 + 1));
    std::vector<PartnerKey> partners;
    std::vector<Vec3> springs;
    for (int k = 0; k < count; ++k) {
      partners.push_back(k % 3 == 2 ? wall_key(rng() % 12) : particle_key(rng() & kMaxKeyedId));
      springs.push_back(vec(1.0e-5));
    }
    s.history.set(i, partners, springs);
  }
  if (n > 0 && gear) {
    s.x3[0].x() = -0.0;
    s.x5[0].y() = std::numeric_limits<double>::denorm_min();
  }
  if (n > 0) s.a[0].z() = gear ? s.a[0].z() : -0.0;
  return s;
}

/// The particles of every writer rank, in file order.
struct Written {
  std::vector<ParticleStore> stores;
  std::vector<std::pair<int, std::size_t>> order;  // (writer rank, index) of each file row
};
inline Written written_by(int ranks, std::uint64_t seed, const Layout& layout) {
  Written w;
  for (int r = 0; r < ranks; ++r) {
    w.stores.push_back(random_store(r, ranks, seed, layout));
    for (std::size_t i = 0; i < w.stores.back().n_local(); ++i) w.order.emplace_back(r, i);
  }
  return w;
}

inline CheckpointMeta test_meta(std::uint64_t seed) {
  CheckpointMeta m;
  m.case_name = "hopper \xc3\xbc " + std::to_string(seed);
  m.step = 1234567890123 + static_cast<std::int64_t>(seed);
  m.time_s = 0.1 + 1.0e-17 * static_cast<double>(seed);
  if (seed % 2) m.settled_time_s = 0.0625 + static_cast<double>(seed);
  m.max_radius_m = 1.1e-3 + 1.0e-7 * static_cast<double>(seed);
  m.parameters = parameters_of(testing::checkpoint_test_config(seed));
  return m;
}

/// Collective over comm: writer rank r writes random_store(r).
inline void write_random(const fs::path& file, std::uint64_t seed, const Layout& layout,
                         MPI_Comm comm = MPI_COMM_WORLD) {
  const ParticleStore s = random_store(rank_of(comm), size_of(comm), seed, layout);
  write_checkpoint(file, test_meta(seed), s, comm);
}

inline bool same_bytes(const void* a, const void* b, std::size_t n) {
  return std::memcmp(a, b, n) == 0;
}

// Empty when particle i of a equals particle j of b in every stored field, bit for bit.
inline std::string difference(const ParticleStore& a, std::size_t i, const ParticleStore& b,
                              std::size_t j) {
  std::string d;
  const auto field = [&](const char* name, const auto& fa, const auto& fb) {
    if (!same_bytes(&fa[i], &fb[j], sizeof(fa[i]))) d += std::string(" ") + name;
  };
  field("id", a.id, b.id);
  field("radius", a.radius, b.radius);
  field("layer", a.layer, b.layer);
  field("x", a.x, b.x);
  field("v", a.v, b.v);
  field("a", a.a, b.a);
  field("w", a.w, b.w);
  field("dw", a.dw, b.dw);
  if (a.holds_gear_derivatives() != b.holds_gear_derivatives()) {
    d += " Gear arrays held";
  } else if (a.holds_gear_derivatives()) {
    field("x3", a.x3, b.x3);
    field("x4", a.x4, b.x4);
    field("x5", a.x5, b.x5);
    field("w3", a.w3, b.w3);
    field("w4", a.w4, b.w4);
    field("w5", a.w5, b.w5);
  }
  const int n = a.history.count(i);
  if (n != b.history.count(j)) {
    d += " history count";
  } else {
    const auto n_bytes = static_cast<std::size_t>(n);
    if (!same_bytes(a.history.partners(i).data(), b.history.partners(j).data(),
                    sizeof(PartnerKey) * n_bytes))
      d += " partners";
    if (!same_bytes(a.history.springs(i).data(), b.history.springs(j).data(), 24 * n_bytes))
      d += " springs";
  }
  return d;
}

inline std::string meta_difference(const CheckpointMeta& got, const CheckpointMeta& want) {
  std::string d;
  const auto bits = [](double x) {
    std::uint64_t u;
    std::memcpy(&u, &x, 8);
    return u;
  };
  const auto num = [&](const char* name, double a, double b) {
    if (bits(a) != bits(b)) d += std::string(" ") + name;
  };
  const auto vec = [&](const char* name, const Vec3& a, const Vec3& b) {
    if (!same_bytes(a.data(), b.data(), 24)) d += std::string(" ") + name;
  };
  if (got.version != kCheckpointVersion) d += " version";
  if (got.case_name != want.case_name) d += " case_name";
  if (got.step != want.step) d += " step";
  num("time_s", got.time_s, want.time_s);
  if (got.particle_count != want.particle_count) d += " particle_count";
  if (got.ranks != want.ranks) d += " ranks";
  if (got.settled_time_s.has_value() != want.settled_time_s.has_value())
    d += " settled_time_s presence";
  else if (got.settled_time_s)
    num("settled_time_s", *got.settled_time_s, *want.settled_time_s);
  if (got.max_radius_m.has_value() != want.max_radius_m.has_value())
    d += " max_radius_m presence";
  else if (got.max_radius_m)
    num("max_radius_m", *got.max_radius_m, *want.max_radius_m);
  const CheckpointParameters& p = got.parameters;
  const CheckpointParameters& q = want.parameters;
  num("time_step_s", p.time_step_s, q.time_step_s);
  if (p.integrator != q.integrator) d += " integrator";
  for (int k = 0; k < 2; ++k) {
    const MaterialConfig& a = k ? p.wall_material : p.particle_material;
    const MaterialConfig& b = k ? q.wall_material : q.particle_material;
    num("youngs_modulus", a.youngs_modulus_pa, b.youngs_modulus_pa);
    num("poisson_ratio", a.poisson_ratio, b.poisson_ratio);
    num("density", a.density_kg_m3, b.density_kg_m3);
    num("restitution", a.restitution, b.restitution);
    num("friction", a.friction, b.friction);
  }
  vec("gravity", p.gravity, q.gravity);
  vec("domain_min", p.domain_min, q.domain_min);
  vec("domain_max", p.domain_max, q.domain_max);
  return d;
}

/// Collective over `comm` (the readers): each reader must hold rows [N r / P, N (r + 1) / P)
/// of what `writers` ranks wrote, bit for bit, and the meta data as written.
inline void expect_read_back(Checks& checks, const fs::path& file, int writers, std::uint64_t seed,
                             const Layout& layout, MPI_Comm comm) {
  const Written w = written_by(writers, seed, layout);
  const std::size_t total = w.order.size();
  const auto r = static_cast<std::size_t>(rank_of(comm));
  const auto p = static_cast<std::size_t>(size_of(comm));
  const std::size_t begin = total * r / p, end = total * (r + 1) / p;

  ParticleStore store;
  CheckpointMeta meta;
  try {
    meta = read_checkpoint(file, store, comm);
  } catch (const std::exception& e) {
    checks.expect(false, [&] { return std::string("read failed: ") + e.what(); });
    return;
  }
  checks.expect(store.n_local() == end - begin && store.n_ghost() == 0, [&] {
    return "holds " + std::to_string(store.n_local()) + " locals and " +
           std::to_string(store.n_ghost()) + " ghosts, expected " + std::to_string(end - begin) +
           " locals";
  });
  for (std::size_t k = 0; k < store.n_local() && begin + k < end; ++k) {
    const auto [writer, index] = w.order[begin + k];
    const std::string d = difference(store, k, w.stores[writer], index);
    checks.expect(d.empty(), [&] {
      return "particle " + std::to_string(begin + k) + " (writer " + std::to_string(writer) +
             ", index " + std::to_string(index) + ") differs in" + d;
    });
  }
  CheckpointMeta want = test_meta(seed);
  want.particle_count = static_cast<std::int64_t>(total);
  want.ranks = writers;
  const std::string d = meta_difference(meta, want);
  checks.expect(d.empty(), [&] { return "meta data differ in" + d; });
  checks.expect(
      [&] {
        try {
          require_compatible(file, meta, testing::checkpoint_test_config(seed));
          return true;
        } catch (const InputError&) {
          return false;
        }
      }(),
      [] { return std::string("the read parameters are not compatible with the case"); });
}

// A communicator of rank 0 alone (MPI_COMM_NULL elsewhere).
inline MPI_Comm rank0_comm() {
  MPI_Comm c = MPI_COMM_NULL;
  MPI_Comm_split(MPI_COMM_WORLD, world_rank() == 0 ? 0 : MPI_UNDEFINED, 0, &c);
  return c;
}

// ---------------------------------------------------------------------------------------------
// Round trips.

/// Collective: reading `file` throws InputError on every rank, with the same message, naming
/// the file and containing `reason`, and leaves the store empty.
inline void expect_refused(const fs::path& file, const std::string& reason) {
  Checks checks;
  ParticleStore store;
  std::string message;
  bool input_error = false;
  try {
    read_checkpoint(file, store, MPI_COMM_WORLD);
    message = "no exception";
  } catch (const InputError& e) {
    input_error = true;
    message = e.what();
  } catch (const std::exception& e) {
    message = std::string("not an InputError: ") + e.what();
  }
  checks.expect(input_error, [&] { return message; });
  checks.expect(message.rfind(file.string() + ": ", 0) == 0,
                [&] { return "message does not start with the file name: " + message; });
  checks.expect(message.find(reason) != std::string::npos,
                [&] { return "message lacks \"" + reason + "\": " + message; });
  checks.expect(store.size() == 0, [&] { return std::string("store not empty"); });
  const std::string first = broadcast(message);
  checks.expect(message == first,
                [&] { return "rank 0 said \"" + first + "\", this: " + message; });
  checks.finish(file.filename().string() + " refused");
}

inline std::vector<char> slurp(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return std::vector<char>(std::istreambuf_iterator<char>(in), {});
}
inline void spill(const fs::path& file, const std::vector<char>& bytes) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

/// Rank 0 copies `from` to `to` with one bit flipped in the middle of the one place where
/// `value`'s bytes occur; true on every rank if they occur exactly once.
template <class T>
bool flip_in_value(const fs::path& from, const fs::path& to, const T& value) {
  bool unique = false;
  if (world_rank() == 0) {
    std::vector<char> bytes = slurp(from);
    char pattern[sizeof(T)];
    std::memcpy(pattern, &value, sizeof(T));
    std::vector<std::size_t> at;
    for (std::size_t k = 0; k + sizeof(T) <= bytes.size(); ++k)
      if (std::memcmp(&bytes[k], pattern, sizeof(T)) == 0) at.push_back(k);
    unique = at.size() == 1;
    if (unique) bytes[at[0] + sizeof(T) / 2] ^= 0x10;
    spill(to, bytes);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  return broadcast(unique);
}

// Rank 0 edits a copy of a checkpoint through HDF5 (serial access); the others wait.
template <class Edit>
void edit_copy(const fs::path& from, const fs::path& to, Edit&& edit) {
  if (world_rank() == 0) {
    fs::copy_file(from, to, fs::copy_options::overwrite_existing);
    const hid_t f = H5Fopen(to.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    edit(f);
    ASSERT_GE(H5Fclose(f), 0);
  }
  MPI_Barrier(MPI_COMM_WORLD);
}

// Overwrites the root attribute `name` with `value`, stored as HDF5 `type`, through HDF5 itself
// (so that its own metadata checksums still hold).
template <class T>
void rewrite_attribute(hid_t file, const char* name, hid_t type, const T& value) {
  const hid_t a = H5Aopen(file, name, H5P_DEFAULT);
  ASSERT_GE(a, 0) << name;
  EXPECT_GE(H5Awrite(a, type, &value), 0) << name;
  H5Aclose(a);
}

// Replaces a dataset by one of `rows` x `columns` values of `type` (zeros).
inline void replace_dataset(hid_t file, const char* path, hid_t type, hsize_t rows,
                            hsize_t columns) {
  ASSERT_GE(H5Ldelete(file, path, H5P_DEFAULT), 0);
  const hsize_t dims[2] = {rows, columns};
  const hid_t space = H5Screate_simple(columns == 1 ? 1 : 2, dims, nullptr);
  const hid_t d = H5Dcreate2(file, path, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(d, 0);
  H5Dclose(d);
  H5Sclose(space);
}

inline hsize_t rows_of(hid_t file, const char* path) {
  const hid_t d = H5Dopen2(file, path, H5P_DEFAULT);
  const hid_t space = H5Dget_space(d);
  hsize_t dims[2] = {0, 0};
  H5Sget_simple_extent_dims(space, dims, nullptr);
  H5Sclose(space);
  H5Dclose(d);
  return dims[0];
}

}  // namespace grainflow::checkpoint_testing
