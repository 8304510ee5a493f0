// Checkpoints under mpirun. Every writer rank's particles come from a generator seeded by its
// rank, so every rank can rebuild the whole written set in file order (writer rank order) and
// check, bit for bit, the share any reader got, on any number of readers. Damaged, foreign and
// mismatched files must be refused with InputError, the same on every rank, leaving the store
// empty; a failed write must leave no temporary file and must not touch an existing checkpoint.
#include "engine/checkpoint.hpp"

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
#include "engine/communicator.hpp"
#include "engine/contact_history.hpp"
#include "engine/errors.hpp"
#include "engine/particle_store.hpp"
#include "support/mpi_checks.hpp"
#include "support/test_case.hpp"

namespace grainflow {
namespace {

namespace fs = std::filesystem;

int world_rank() {
  return rank_of(MPI_COMM_WORLD);
}
int world_size() {
  return size_of(MPI_COMM_WORLD);
}

std::string broadcast(std::string s, MPI_Comm comm = MPI_COMM_WORLD) {
  return comm::broadcast(std::move(s), 0, comm);
}
bool broadcast(bool b) {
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

std::size_t count_on(int rank, int ranks, const Layout& layout) {
  if (layout.base == 0) return 0;
  if (layout.empty_rank && ranks >= 2 && rank == 1) return 0;
  return layout.base + 5 * static_cast<std::size_t>(rank);
}

/// Random, valid state of writer `rank` of `ranks`: every field, every Gear derivative non-zero
/// (a few signed zeros and subnormals for the bit-exactness), histories of 0 to kSlots entries
/// mixing particle partners and wall keys.
ParticleStore random_store(int rank, int ranks, std::uint64_t seed, const Layout& layout) {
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
Written written_by(int ranks, std::uint64_t seed, const Layout& layout) {
  Written w;
  for (int r = 0; r < ranks; ++r) {
    w.stores.push_back(random_store(r, ranks, seed, layout));
    for (std::size_t i = 0; i < w.stores.back().n_local(); ++i) w.order.emplace_back(r, i);
  }
  return w;
}

CheckpointMeta test_meta(std::uint64_t seed) {
  CheckpointMeta m;
  m.case_name = "hopper \xc3\xbc " + std::to_string(seed);
  m.step = 1234567890123 + static_cast<std::int64_t>(seed);
  m.time_s = 0.1 + 1.0e-17 * static_cast<double>(seed);
  if (seed % 2) m.settled_time_s = 0.0625 + static_cast<double>(seed);
  m.parameters = parameters_of(testing::checkpoint_test_config(seed));
  return m;
}

/// Collective over comm: writer rank r writes random_store(r).
void write_random(const fs::path& file, std::uint64_t seed, const Layout& layout,
                  MPI_Comm comm = MPI_COMM_WORLD) {
  const ParticleStore s = random_store(rank_of(comm), size_of(comm), seed, layout);
  write_checkpoint(file, test_meta(seed), s, comm);
}

bool same_bytes(const void* a, const void* b, std::size_t n) {
  return std::memcmp(a, b, n) == 0;
}

// Empty when particle i of a equals particle j of b in every stored field, bit for bit.
std::string difference(const ParticleStore& a, std::size_t i, const ParticleStore& b,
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

std::string meta_difference(const CheckpointMeta& got, const CheckpointMeta& want) {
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
void expect_read_back(Checks& checks, const fs::path& file, int writers, std::uint64_t seed,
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
MPI_Comm rank0_comm() {
  MPI_Comm c = MPI_COMM_NULL;
  MPI_Comm_split(MPI_COMM_WORLD, world_rank() == 0 ? 0 : MPI_UNDEFINED, 0, &c);
  return c;
}

// ---------------------------------------------------------------------------------------------
// Round trips.

TEST(Checkpoint, RoundTripOnTheSameRanks) {
  TempDir dir;
  const fs::path file = dir / "same.h5";
  for (const std::uint64_t seed : {1, 2}) {
    write_random(file, seed, Layout{});
    Checks checks;
    expect_read_back(checks, file, world_size(), seed, Layout{}, MPI_COMM_WORLD);
    checks.expect(!fs::exists(file.string() + ".tmp"), [] { return std::string("temp left"); });
    checks.finish("same ranks, seed " + std::to_string(seed));
  }
}

TEST(Checkpoint, ReadOnOtherRankCounts) {
  TempDir dir;
  const fs::path file = dir / "other.h5";
  write_random(file, 3, Layout{});
  Checks checks;
  {
    MPI_Comm one = rank0_comm();
    if (one != MPI_COMM_NULL) {
      expect_read_back(checks, file, world_size(), 3, Layout{}, one);
      MPI_Comm_free(&one);
    }
    checks.finish("read on 1 rank");
  }
  {
    // Both halves read at the same time, each with its own communicator.
    MPI_Comm half = MPI_COMM_NULL;
    MPI_Comm_split(MPI_COMM_WORLD, world_rank() % 2, world_rank(), &half);
    expect_read_back(checks, file, world_size(), 3, Layout{}, half);
    MPI_Comm_free(&half);
    checks.finish("read on even/odd halves");
  }
  {
    // Written by one rank, read by all.
    const fs::path single = dir / "single.h5";
    MPI_Comm one = rank0_comm();
    if (one != MPI_COMM_NULL) {
      write_random(single, 4, Layout{}, one);
      MPI_Comm_free(&one);
    }
    expect_read_back(checks, single, 1, 4, Layout{}, MPI_COMM_WORLD);
    checks.finish("written on 1 rank, read on all");
  }
}

TEST(Checkpoint, NoParticlesAndNoSprings) {
  TempDir dir;
  Checks checks;
  const Layout nothing{.base = 0, .empty_rank = false, .springs = true};
  write_random(dir / "empty.h5", 5, nothing);
  expect_read_back(checks, dir / "empty.h5", world_size(), 5, nothing, MPI_COMM_WORLD);
  checks.finish("no particles");

  const Layout springless{.base = 7, .empty_rank = true, .springs = false};
  write_random(dir / "springless.h5", 6, springless);
  expect_read_back(checks, dir / "springless.h5", world_size(), 6, springless, MPI_COMM_WORLD);
  checks.finish("no springs");

  // More readers than particles: some readers get none.
  const Layout few{.base = 1, .empty_rank = false, .springs = true};
  MPI_Comm one = rank0_comm();
  if (one != MPI_COMM_NULL) {
    write_random(dir / "few.h5", 7, few, one);
    MPI_Comm_free(&one);
  }
  expect_read_back(checks, dir / "few.h5", 1, 7, few, MPI_COMM_WORLD);
  checks.finish("one particle");
}

TEST(Checkpoint, WallKeysSurvive) {
  TempDir dir;
  const fs::path file = dir / "walls.h5";
  write_random(file, 8, Layout{});
  ParticleStore store;
  read_checkpoint(file, store, MPI_COMM_WORLD);
  long walls = 0;
  for (std::size_t i = 0; i < store.n_local(); ++i)
    for (const PartnerKey key : store.history.partners(i)) walls += (key & kWallKeyBit) != 0;
  MPI_Allreduce(MPI_IN_PLACE, &walls, 1, MPI_LONG, MPI_SUM, MPI_COMM_WORLD);
  // The field-by-field comparison covers their bits; this makes sure there were some.
  EXPECT_GT(walls, 0);
}

// ---------------------------------------------------------------------------------------------
// Refusals.

/// Collective: reading `file` throws InputError on every rank, with the same message, naming
/// the file and containing `reason`, and leaves the store empty.
void expect_refused(const fs::path& file, const std::string& reason) {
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

std::vector<char> slurp(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return std::vector<char>(std::istreambuf_iterator<char>(in), {});
}
void spill(const fs::path& file, const std::vector<char>& bytes) {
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

// Replaces a dataset by one of `rows` x `columns` values of `type` (zeros).
void replace_dataset(hid_t file, const char* path, hid_t type, hsize_t rows, hsize_t columns) {
  ASSERT_GE(H5Ldelete(file, path, H5P_DEFAULT), 0);
  const hsize_t dims[2] = {rows, columns};
  const hid_t space = H5Screate_simple(columns == 1 ? 1 : 2, dims, nullptr);
  const hid_t d = H5Dcreate2(file, path, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(d, 0);
  H5Dclose(d);
  H5Sclose(space);
}

hsize_t rows_of(hid_t file, const char* path) {
  const hid_t d = H5Dopen2(file, path, H5P_DEFAULT);
  const hid_t space = H5Dget_space(d);
  hsize_t dims[2] = {0, 0};
  H5Sget_simple_extent_dims(space, dims, nullptr);
  H5Sclose(space);
  H5Dclose(d);
  return dims[0];
}

TEST(Checkpoint, RefusesMissingEmptyForeignAndTruncatedFiles) {
  TempDir dir;
  const fs::path good = dir / "good.h5";
  write_random(good, 9, Layout{});

  expect_refused(dir / "missing.h5", "cannot open: no such file");
  expect_refused(dir.operator/(""), "cannot open: not a regular file");

  if (world_rank() == 0) {
    std::ofstream(dir / "empty.h5").flush();
    std::ofstream(dir / "text.h5") << "step = 12\nthis is not a checkpoint\n";
    const hid_t f =
        H5Fcreate((dir / "foreign.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hsize_t n = 4;
    const hid_t space = H5Screate_simple(1, &n, nullptr);
    H5Dclose(H5Dcreate2(f, "data", H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    H5Sclose(space);
    H5Fclose(f);
    std::vector<char> bytes = slurp(good);
    bytes.resize(bytes.size() / 2);
    spill(dir / "half.h5", bytes);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  expect_refused(dir / "empty.h5", "not a grainflow checkpoint (empty file)");
  expect_refused(dir / "text.h5", "not a grainflow checkpoint (not an HDF5 file)");
  expect_refused(dir / "foreign.h5", "not a grainflow checkpoint");
  expect_refused(dir / "half.h5", "truncated or damaged");
}

TEST(Checkpoint, RefusesAFlippedBitInAnyDataset) {
  TempDir dir;
  const fs::path good = dir / "good.h5";
  const Layout layout{.base = 60, .empty_rank = true, .springs = true};
  write_random(good, 10, layout);
  // Values that occur once in the file: random doubles and the stored (64-bit) keys of writer
  // rank 0.
  const ParticleStore s = random_store(0, world_size(), 10, layout);
  std::size_t with_contacts = 2;
  while (s.history.count(with_contacts) == 0 ||
         (s.history.partners(with_contacts)[0] & kWallKeyBit))
    ++with_contacts;
  Checks checks;
  const auto check = [&](const char* what, bool unique) {
    checks.expect(unique, [&] { return std::string(what) + ": value not unique in the file"; });
    checks.finish(std::string("flipped bit in ") + what);
    expect_refused(dir / (std::string(what) + ".h5"), "truncated or damaged");
  };
  check("id", flip_in_value(good, dir / "id.h5", s.id[3]));
  check("radius", flip_in_value(good, dir / "radius.h5", s.radius[3]));
  check("layer", flip_in_value(good, dir / "layer.h5", s.layer[6]));
  check("x", flip_in_value(good, dir / "x.h5", s.x[7].y()));
  check("a", flip_in_value(good, dir / "a.h5", s.a[8].z()));
  check("x5", flip_in_value(good, dir / "x5.h5", s.x5[9].x()));
  check("w", flip_in_value(good, dir / "w.h5", s.w[10].z()));
  check("w5", flip_in_value(good, dir / "w5.h5", s.w5[11].y()));
  check("partner",
        flip_in_value(good, dir / "partner.h5", stored_key(s.history.partners(with_contacts)[0])));
  check("spring", flip_in_value(good, dir / "spring.h5", s.history.springs(with_contacts)[0].x()));
  check("step_attribute", flip_in_value(good, dir / "step_attribute.h5", test_meta(10).step));

  // In the middle of the positions' bytes (found by HDF5, not guessed: the layout of the file
  // moves with its datasets), and the file's end.
  if (world_rank() == 0) {
    const hid_t f = H5Fopen(good.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    const hid_t x = H5Dopen2(f, "particles/x", H5P_DEFAULT);
    ASSERT_GE(x, 0);
    const haddr_t x_offset = H5Dget_offset(x);
    const hsize_t x_bytes = H5Dget_storage_size(x);
    H5Dclose(x);
    H5Fclose(f);
    ASSERT_NE(x_offset, HADDR_UNDEF);
    ASSERT_GT(x_bytes, 0u);
    std::vector<char> bytes = slurp(good);
    bytes[static_cast<std::size_t>(x_offset + x_bytes / 2)] ^= 0x01;
    spill(dir / "middle.h5", bytes);
    bytes = slurp(good);
    bytes[bytes.size() - 3] ^= 0x01;
    spill(dir / "last.h5", bytes);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  expect_refused(dir / "middle.h5", "truncated or damaged");
  expect_refused(dir / "last.h5", "truncated or damaged");
}

TEST(Checkpoint, RefusesAnotherVersion) {
  TempDir dir;
  const fs::path good = dir / "good.h5";
  write_random(good, 11, Layout{});
  edit_copy(good, dir / "v5.h5", [](hid_t f) {
    const hid_t a = H5Aopen(f, "version", H5P_DEFAULT);
    ASSERT_GE(a, 0);
    const int version = 5;
    ASSERT_GE(H5Awrite(a, H5T_NATIVE_INT, &version), 0);
    H5Aclose(a);
  });
  expect_refused(dir / "v5.h5", "checkpoint version 5, this grainflow reads versions 1 to 4");
}

// A file of format version 1, written before checkpoints recorded the contact model and while
// they stored mass and inertia (its checksum covers them: read back only if the derived ones
// are the stored ones to the bit), still restarts: as the tangential "history" model with the wall
// pair at the mean of the materials, which is what the engine then ran, without rolling resistance;
// its own case is compatible, another tangential model or rolling resistance is refused.
TEST(Checkpoint, ReadsVersion1AsHistoryWithTheMeanWallPair) {
  const fs::path file = fs::path(GRAINFLOW_TEST_DATA) / "checkpoints" / "version1.h5";
  ParticleStore s;
  const CheckpointMeta meta = read_checkpoint(file, s, MPI_COMM_WORLD);
  EXPECT_EQ(meta.version, 1);
  EXPECT_EQ(meta.particle_count, 60);
  EXPECT_EQ(meta.parameters.tangential, TangentialModel::kHistory);
  EXPECT_DOUBLE_EQ(meta.parameters.wall_pair_restitution, 0.7);
  EXPECT_DOUBLE_EQ(meta.parameters.wall_pair_friction, 0.4);
  EXPECT_EQ(meta.parameters.rolling, RollingModel::kNone);
  EXPECT_EQ(s.history.width(), 1);
  EXPECT_EQ(s.density_kg_m3(), meta.parameters.particle_material.density_kg_m3);
  std::int64_t n = static_cast<std::int64_t>(s.n_local());
  MPI_Allreduce(MPI_IN_PLACE, &n, 1, MPI_INT64_T, MPI_SUM, MPI_COMM_WORLD);
  EXPECT_EQ(n, 60);
  for (std::size_t i = 0; i < s.n_local(); ++i) {
    EXPECT_TRUE(s.x[i].allFinite() && s.x[i].z() > 0 && s.x[i].z() < 0.11) << s.id[i];
  }
  CaseConfig config =
      read_case_file(fs::path(GRAINFLOW_TEST_DATA) / "checkpoints" / "version1_case.toml");
  EXPECT_NO_THROW(require_compatible(file, meta, config));
  CaseConfig rolling = config;
  rolling.contacts.rolling = RollingModel::kEpsd2;
  rolling.contacts.rolling_friction = 0.1;
  EXPECT_THROW(require_compatible(file, meta, rolling), InputError);
  config.contacts.tangential = TangentialModel::kMindlinForce;
  EXPECT_THROW(require_compatible(file, meta, config), InputError);
}

// A reproducible run's file from before its pair sums were exact holds particles/order_key: it
// still restarts, its keys checked by the checksum (without them the file is refused) and
// dropped.
TEST(Checkpoint, ReadsAndDropsTheOrderKeysOfOlderReproducibleRuns) {
  const fs::path file = fs::path(GRAINFLOW_TEST_DATA) / "checkpoints" / "order_keys.h5";
  ParticleStore s;
  const CheckpointMeta meta = read_checkpoint(file, s, MPI_COMM_WORLD);
  EXPECT_EQ(meta.particle_count, 60);
  std::int64_t n = static_cast<std::int64_t>(s.n_local());
  MPI_Allreduce(MPI_IN_PLACE, &n, 1, MPI_INT64_T, MPI_SUM, MPI_COMM_WORLD);
  EXPECT_EQ(n, 60);
  EXPECT_NO_THROW(require_compatible(
      file, meta,
      read_case_file(fs::path(GRAINFLOW_TEST_DATA) / "checkpoints" / "order_keys_case.toml")));
  TempDir dir;
  edit_copy(file, dir / "no_keys.h5",
            [](hid_t f) { ASSERT_GE(H5Ldelete(f, "particles/order_key", H5P_DEFAULT), 0); });
  expect_refused(dir / "no_keys.h5", "checksum mismatch");
}

TEST(Checkpoint, RefusesInconsistentDatasets) {
  TempDir dir;
  const fs::path good = dir / "good.h5";
  write_random(good, 12, Layout{});
  edit_copy(good, dir / "short_radius.h5", [](hid_t f) {
    replace_dataset(f, "particles/radius", H5T_IEEE_F64LE, rows_of(f, "particles/id") - 1, 1);
  });
  expect_refused(dir / "short_radius.h5", "particles/radius has shape");
  edit_copy(good, dir / "long_x.h5", [](hid_t f) {
    replace_dataset(f, "particles/x", H5T_IEEE_F64LE, rows_of(f, "particles/id") + 1, 3);
  });
  expect_refused(dir / "long_x.h5", "particles/x has shape");
  edit_copy(good, dir / "float_layer.h5", [](hid_t f) {
    replace_dataset(f, "particles/layer", H5T_IEEE_F64LE, rows_of(f, "particles/id"), 1);
  });
  expect_refused(dir / "float_layer.h5", "particles/layer is not int32");
  edit_copy(good, dir / "short_spring.h5", [](hid_t f) {
    replace_dataset(f, "contacts/spring", H5T_IEEE_F64LE, rows_of(f, "contacts/partner") - 1, 3);
  });
  expect_refused(dir / "short_spring.h5", "contacts/spring has shape");
  edit_copy(good, dir / "no_spring.h5",
            [](hid_t f) { ASSERT_GE(H5Ldelete(f, "contacts/spring", H5P_DEFAULT), 0); });
  expect_refused(dir / "no_spring.h5", "no dataset contacts/spring");
  edit_copy(good, dir / "no_step.h5", [](hid_t f) { ASSERT_GE(H5Adelete(f, "step"), 0); });
  expect_refused(dir / "no_step.h5", "no attribute 'step'");
  // One more contact counted than there are springs.
  edit_copy(good, dir / "count.h5", [](hid_t f) {
    const hid_t d = H5Dopen2(f, "contacts/count", H5P_DEFAULT);
    std::vector<std::uint8_t> counts(rows_of(f, "contacts/count"));
    H5Dread(d, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, counts.data());
    counts[0] += 1;  // particle 0 has no contacts (random_store)
    H5Dwrite(d, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, counts.data());
    H5Dclose(d);
  });
  expect_refused(dir / "count.h5", "contact counts add up to");
  // A particle_count attribute that disagrees with the datasets.
  edit_copy(good, dir / "particle_count.h5", [](hid_t f) {
    const hid_t a = H5Aopen(f, "particle_count", H5P_DEFAULT);
    const long long n = 3;
    H5Awrite(a, H5T_NATIVE_LLONG, &n);
    H5Aclose(a);
  });
  expect_refused(dir / "particle_count.h5", "particle_count");
  // Attributes rewritten through HDF5 (so its own metadata checksums hold): ours must notice.
  edit_copy(good, dir / "time.h5", [](hid_t f) {
    const hid_t a = H5Aopen(f, "time_s", H5P_DEFAULT);
    const double t = 0.5;
    H5Awrite(a, H5T_NATIVE_DOUBLE, &t);
    H5Aclose(a);
  });
  expect_refused(dir / "time.h5", "checksum mismatch");
  edit_copy(good, dir / "friction.h5", [](hid_t f) {
    const hid_t a = H5Aopen(f, "wall_friction", H5P_DEFAULT);
    const double mu = 0.5;
    H5Awrite(a, H5T_NATIVE_DOUBLE, &mu);
    H5Aclose(a);
  });
  expect_refused(dir / "friction.h5", "checksum mismatch");
}

// ---------------------------------------------------------------------------------------------
// Atomic writes.

/// Collective: writing to `file` throws RunError on every rank, naming the file.
void expect_write_fails(const fs::path& file, std::uint64_t seed) {
  Checks checks;
  std::string message;
  bool run_error = false;
  try {
    write_random(file, seed, Layout{});
    message = "no exception";
  } catch (const RunError& e) {
    run_error = true;
    message = e.what();
  } catch (const std::exception& e) {
    message = std::string("not a RunError: ") + e.what();
  }
  checks.expect(run_error, [&] { return message; });
  checks.expect(message.rfind(file.string() + ": ", 0) == 0,
                [&] { return "message does not start with the file name: " + message; });
  const std::string first = broadcast(message);
  checks.expect(message == first,
                [&] { return "rank 0 said \"" + first + "\", this: " + message; });
  checks.expect(!fs::exists(file.string() + ".tmp"), [] { return std::string("temp file left"); });
  checks.finish("writing " + file.string());
}

TEST(Checkpoint, FailedWritesLeaveNoTemporaryFile) {
  TempDir dir;
  expect_write_fails(dir / "no_such_dir" / "c.h5", 13);
  // The target is a directory: the temporary file is complete, but the rename must fail.
  if (world_rank() == 0) {
    fs::create_directory(dir / "taken.h5");
    std::ofstream(dir / "taken.h5" / "keep") << "x";
  }
  MPI_Barrier(MPI_COMM_WORLD);
  expect_write_fails(dir / "taken.h5", 13);
  EXPECT_TRUE(fs::exists(dir / "taken.h5" / "keep"));
}

TEST(Checkpoint, ReplacesAnExistingCheckpointOnlyWhenComplete) {
  TempDir dir;
  const fs::path file = dir / "latest.h5";
  write_random(file, 14, Layout{});
  // Block the temporary file's name (a non-empty directory): the second write cannot happen.
  const fs::path blocked = file.string() + ".tmp";
  if (world_rank() == 0) {
    fs::create_directory(blocked);
    std::ofstream(blocked / "keep") << "x";
  }
  MPI_Barrier(MPI_COMM_WORLD);
  {
    Checks checks;
    bool failed = false;
    try {
      write_random(file, 15, Layout{});
    } catch (const RunError&) {
      failed = true;
    }
    checks.expect(failed, [] { return std::string("write with a blocked temp did not fail"); });
    checks.expect(fs::exists(blocked / "keep"), [] { return std::string("blocker removed"); });
    checks.finish("blocked write");
  }
  Checks checks;
  expect_read_back(checks, file, world_size(), 14, Layout{}, MPI_COMM_WORLD);
  checks.finish("the old checkpoint after a failed write");
  MPI_Barrier(MPI_COMM_WORLD);
  if (world_rank() == 0) fs::remove_all(blocked);
  MPI_Barrier(MPI_COMM_WORLD);
  write_random(file, 15, Layout{});
  expect_read_back(checks, file, world_size(), 15, Layout{}, MPI_COMM_WORLD);
  checks.expect(!fs::exists(blocked), [] { return std::string("temp file left"); });
  checks.finish("the new checkpoint");
}

TEST(Checkpoint, RanksMustAgreeOnTheMetaData) {
  if (world_size() < 2) GTEST_SKIP() << "needs 2 ranks";
  TempDir dir;
  CheckpointMeta meta = test_meta(16);
  meta.step += world_rank();
  const ParticleStore s = random_store(world_rank(), world_size(), 16, Layout{});
  Checks checks;
  bool refused = false;
  try {
    write_checkpoint(dir / "disagree.h5", meta, s, MPI_COMM_WORLD);
  } catch (const std::logic_error&) {
    refused = true;
  }
  checks.expect(refused, [] { return std::string("different meta data were written"); });
  checks.finish("ranks disagree");
}

}  // namespace
}  // namespace grainflow
