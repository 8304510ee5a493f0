#include "engine/checkpoint.hpp"

#include <fcntl.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <array>
#include <bit>
#include <cmath>
#include <fstream>
#include <span>
#include <stdexcept>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "engine/checkpoint_attributes.hpp"
#include "engine/checkpoint_checksum.hpp"
#include "engine/communicator.hpp"
#include "engine/errors.hpp"
#include "engine/hdf5_io.hpp"
#include "engine/particle_fields.hpp"

namespace grainflow {

namespace {

namespace fs = std::filesystem;
using namespace hdf5;  // NOLINT: the checkpoint format is written in its HDF5 layer
using namespace checkpoint_detail;

constexpr char kParticles[] = "particles";
constexpr char kContacts[] = "contacts";

static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 arrays are written as N x 3 doubles");

// ---------------------------------------------------------------------------------------------
// Failures. Work that may fail runs inside attempt_together(), and the ranks agree on the first
// failure (engine/communicator.hpp), so that every rank throws the same error or none does. A
// rank that failed half-way must not leave the others waiting in a collective call: MPI's stay
// outside it, and a failed collective HDF5 write is deferred until the file is closed (defer()).

// Collective: the lowest failing rank's reason on every rank; empty when no rank failed.
std::string agree(const std::string& local_error, MPI_Comm comm) {
  return comm::first_failure(
             local_error.empty() ? comm::Failure{} : comm::Failure{kExitRunFailure, local_error},
             comm)
      .message;
}

// Collective: runs `work` on every rank; the lowest failing rank's reason, as agree().
template <class F>
std::string attempt_together(F&& work, MPI_Comm comm) {
  return comm::first_failure(comm::attempt(work), comm).message;
}

std::uint64_t sum_all(std::uint64_t v, MPI_Comm comm) {
  return comm::sum(v, comm);
}

std::uint64_t offset_of(std::uint64_t v, MPI_Comm comm) {
  return comm::exclusive_sum(v, comm);
}

// Calls f(name, array) for every per-particle array a checkpoint holds, in file order: the
// field table's kCheckpoint fields (engine/particle_fields). A store that does not keep Gear's
// derivatives (velocity Verlet) writes zeros for them, and reads none (the checksum then
// covers them as the zeros they must be).
template <class Store, class F>
void for_each_array(Store& s, F&& f) {
  for_each_field(kCheckpoint, [&](const auto& field) {
    using T = typename std::decay_t<decltype(field)>::value_type;
    if (s.holds(field.use)) {
      f(field.name, s.*(field.member));
    } else if constexpr (std::is_const_v<Store>) {
      if (!field.carried_by(kGearOnly)) return;
      const std::vector<T> zeros(s.n_local(), zero_value<T>());
      f(field.name, zeros);
    }
  });
}

// ---------------------------------------------------------------------------------------------
// Reading.

// Rank 0's look at the file before HDF5 opens it, so that the common cases get a plain reason.
std::string probe(const fs::path& path) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) return "cannot open: no such file";
  if (!fs::is_regular_file(status)) return "cannot open: not a regular file";
  std::ifstream in(path, std::ios::binary);
  if (!in) return "cannot open: not readable";
  std::array<char, 8> signature{};
  in.read(signature.data(), signature.size());
  const auto got = in.gcount();
  if (got == 0) return "not a grainflow checkpoint (empty file)";
  constexpr std::array<char, 8> kHdf5 = {'\x89', 'H', 'D', 'F', '\r', '\n', '\x1a', '\n'};
  if (got != 8 || signature != kHdf5) return "not a grainflow checkpoint (not an HDF5 file)";
  return {};
}

// Particles [N r / P, N (r + 1) / P) go to rank r: contiguous, in file order, shares within one.
Rows share_of(hsize_t total, MPI_Comm comm) {
  const auto r = static_cast<hsize_t>(rank_of(comm));
  const auto p = static_cast<hsize_t>(size_of(comm));
  // N r / P without forming N r: N = q P + m gives q r + m r / P, and m r < P^2.
  const auto start = [&](hsize_t k) { return total / p * k + total % p * k / p; };
  return Rows{total, start(r), start(r + 1) - start(r)};
}

// The size of a checkpoint file of n particles and m springs: the arrays, with room for HDF5's
// metadata.
std::uint64_t estimated_bytes(std::uint64_t n, std::uint64_t m, int width) {
  std::uint64_t per_particle = sizeof(std::uint8_t);  // contacts/count
  for_each_field(kCheckpoint, [&](const auto& field) {
    per_particle += sizeof(typename std::decay_t<decltype(field)>::value_type);
  });
  const std::uint64_t data =
      n * per_particle +
      m * (sizeof(std::uint64_t) + static_cast<std::uint64_t>(width) * sizeof(Vec3));
  return data + data / 50 + (std::uint64_t{1} << 18);
}

// Why `bytes` will not fit in `dir`'s file system, or empty. A write that fails half-way cannot
// be undone alike on every rank (parallel HDF5 then waits in its flush for the rank that failed),
// so a full disk is caught before the file is opened.
std::string space_shortfall(const fs::path& dir, std::uint64_t bytes) {
  struct statvfs fs_info {};
  if (statvfs(dir.c_str(), &fs_info) != 0) return {};  // cannot tell: let the write say
  const std::uint64_t free = static_cast<std::uint64_t>(fs_info.f_bavail) * fs_info.f_frsize;
  if (free >= bytes) return {};
  return "not enough space on the disk of " + dir.string() + ": about " +
         std::to_string(bytes / 1024) + " KiB needed, " + std::to_string(free / 1024) + " KiB free";
}

std::string particles_path(const char* name) {
  return std::string(kParticles) + "/" + name;
}

// A velocity Verlet run writes zeros for Gear's derivatives and reads none back; they are still
// checked, one at a time, so that damage there is refused as anywhere else. Returns what is
// wrong, or nothing: the reads are collective, so no rank may stop before the others are done.
std::string nonzero_dataset(const std::vector<std::pair<std::string, Hid>>& sets, const Rows& rows,
                            hid_t dxpl) {
  std::string error;
  std::vector<Vec3> values(rows.count);
  for (const auto& [name, set] : sets) {
    read_rows(set.get(), particles_path(name.c_str()), values.data(), rows, dxpl);
    for (const Vec3& v : values)
      if (error.empty() &&
          (std::bit_cast<std::uint64_t>(v.x()) | std::bit_cast<std::uint64_t>(v.y()) |
           std::bit_cast<std::uint64_t>(v.z())))
        error = std::string(kReading) + "checksum mismatch (" + particles_path(name.c_str()) +
                " of a velocity Verlet checkpoint is not zero)";
  }
  return error;
}

// The partners of the entries assign_counts laid out, from the keys as stored (64 bits), and
// the ids: both must fit the partner keys. Called once every collective read is done, since it
// may throw on one rank alone.
void set_partners(ParticleStore& loaded, std::span<const std::uint64_t> stored) {
  for (const std::uint64_t id : loaded.id)
    if (id > kMaxKeyedId)
      throw Refusal(std::string(kReading) + "particles/id holds " + std::to_string(id) +
                    ", past the largest id a run holds (" + std::to_string(kMaxKeyedId) + ")");
  const std::span<PartnerKey> keys = loaded.history.all_partners_to_fill();
  for (std::size_t k = 0; k < stored.size(); ++k)
    if (!key_of_stored(stored[k], keys[k]))
      throw Refusal(std::string(kReading) + "contacts/partner holds " + std::to_string(stored[k]) +
                    ", neither a particle id up to " + std::to_string(kMaxKeyedId) + " nor a wall");
}

// The springs of the entries assign_counts laid out, straight into the history: with rolling
// resistance each entry holds its tangential and its rolling spring side by side, which the
// file keeps as two datasets (read through one buffer, one at a time).
void read_springs(ContactHistory& history, hid_t spring_set, hid_t rolling_set, const Rows& rows,
                  hid_t dxpl) {
  const std::span<Vec3> all = history.all_springs_to_fill();
  if (history.width() == 1) {
    read_rows(spring_set, "contacts/spring", all.data(), rows, dxpl);
    return;
  }
  std::vector<Vec3> values(rows.count);
  const std::pair<hid_t, const char*> sets[] = {{spring_set, "contacts/spring"},
                                                {rolling_set, "contacts/rolling"}};
  for (std::size_t s = 0; s < 2; ++s) {
    read_rows(sets[s].first, sets[s].second, values.data(), rows, dxpl);
    for (std::size_t k = 0; k < rows.count; ++k) all[2 * k + s] = values[k];
  }
}

// ---------------------------------------------------------------------------------------------
// Reading, once probe() let the file through.

// A checkpoint open on every rank: its attributes, this rank's share of the particles, and
// every dataset opened with the type and shape the layout gives it.
struct OpenCheckpoint {
  Hid h5;  // first, so that it closes after its datasets
  CheckpointMeta meta;
  std::uint64_t stored_checksum = 0;
  Rows particles;
  hsize_t spring_total = 0;
  std::vector<std::pair<std::string, Hid>> arrays;       // for_each_array's, in its order
  std::vector<std::pair<std::string, Hid>> zero_arrays;  // Gear's, of a velocity Verlet run
  Hid counts_set, partner_set, spring_set, rolling_set;
  Hid order_key_set;  // files of older reproducible runs only (kDroppedOrderKeys)
};

// Opens every per-particle dataset of n rows, and the contacts' datasets. `loaded` is not const
// so that for_each_array visits the arrays it will read (over a const store, those a writer
// writes: zeros for Gear's arrays that a velocity Verlet store does not hold).
void open_datasets(OpenCheckpoint& f, ParticleStore& loaded, hsize_t n) {
  const hid_t h5 = f.h5.get();
  for_each_array(loaded, [&](const char* name, const auto& array) {
    using T = typename std::decay_t<decltype(array)>::value_type;
    f.arrays.emplace_back(name, open_dataset<T>(h5, particles_path(name), n));
  });
  if (!loaded.holds_gear_derivatives())
    for_each_field(kCheckpoint, [&](const auto& field) {
      if (field.carried_by(kGearOnly))
        f.zero_arrays.emplace_back(field.name,
                                   open_dataset<Vec3>(h5, particles_path(field.name), n));
    });
  if (H5Lexists(h5, particles_path(kDroppedOrderKeys).c_str(), H5P_DEFAULT) > 0)
    f.order_key_set = open_dataset<std::uint32_t>(h5, particles_path(kDroppedOrderKeys), n);
  f.counts_set = open_dataset<std::uint8_t>(h5, "contacts/count", n);
  const hsize_t m = rows_of(h5, "contacts/partner");
  f.partner_set = open_dataset<std::uint64_t>(h5, "contacts/partner", m);
  f.spring_set = open_dataset<Vec3>(h5, "contacts/spring", m);
  // The rolling springs are there exactly when the file says a rolling model ran.
  if (f.meta.parameters.rolling != RollingModel::kNone)
    f.rolling_set = open_dataset<Vec3>(h5, "contacts/rolling", m);
  f.spring_total = m;
}

// Collective: opens `source` and reads its attributes; sets up `loaded` (empty) for what the
// file holds (density, Gear's arrays, the history's width). Throws Refusal.
void open_checkpoint(OpenCheckpoint& f, const fs::path& source, ParticleStore& loaded,
                     MPI_Comm comm) {
  Hid fapl = file_access(comm, kReading);
  f.h5 = checked(H5Fopen(source.c_str(), H5F_ACC_RDONLY, fapl.get()), H5Fclose, kReading,
                 "HDF5 cannot open it");
  Hid root_group = checked(H5Gopen2(f.h5.get(), "/", H5P_DEFAULT), H5Gclose, kReading,
                           "the root group (which holds the attributes)");
  const AttributeReader attributes(root_group.get());
  const std::int64_t version = readable_version(attributes);
  f.meta = read_meta(attributes, version);
  f.meta.version = static_cast<int>(version);
  f.stored_checksum = attributes.uint64("checksum");
  loaded.set_density_kg_m3(f.meta.parameters.particle_material.density_kg_m3);
  // A velocity Verlet run's Gear derivatives are zeros: not read, not allocated.
  loaded.set_gear_derivatives(f.meta.parameters.integrator == IntegratorKind::kGear5);
  loaded.history.set_width(f.meta.parameters.rolling != RollingModel::kNone ? 2 : 1);

  const hsize_t n = rows_of(f.h5.get(), particles_path("id"));
  if (f.meta.particle_count < 0 || static_cast<hsize_t>(f.meta.particle_count) != n)
    throw Refusal(std::string(kReading) + "particles/id holds " + std::to_string(n) +
                  " particles, the particle_count attribute says " +
                  std::to_string(f.meta.particle_count));
  open_datasets(f, loaded, n);
  f.particles = share_of(n, comm);
}

// Collective: reads this rank's rows of every field and its springs into `loaded` (sized for
// them, with `counts` springs a particle); returns the rows' hash. Throws Refusal.
std::uint64_t read_particles(const OpenCheckpoint& f, ParticleStore& loaded,
                             const std::vector<std::uint8_t>& counts, const Rows& springs,
                             hid_t dxpl) {
  std::size_t k = 0;
  for_each_array(loaded, [&](const char* name, auto& array) {
    read_rows(f.arrays[k++].second.get(), particles_path(name), array.data(), f.particles, dxpl);
  });
  const std::string nonzero = nonzero_dataset(f.zero_arrays, f.particles, dxpl);
  const bool old_order_keys = f.order_key_set.get() >= 0;
  std::vector<std::uint32_t> order_keys(old_order_keys ? f.particles.count : 0);
  if (old_order_keys)
    read_rows(f.order_key_set.get(), particles_path(kDroppedOrderKeys), order_keys.data(),
              f.particles, dxpl);
  // Straight into the history's flat arrays: no second copy, no growing run by run.
  loaded.history.assign_counts(std::vector<std::uint32_t>(counts.begin(), counts.end()));
  std::vector<std::uint64_t> stored_partners(springs.count);
  read_rows(f.partner_set.get(), "contacts/partner", stored_partners.data(), springs, dxpl);
  read_springs(loaded.history, f.spring_set.get(), f.rolling_set.get(), springs, dxpl);
  // Every collective read is done: from here a rank may throw alone.
  if (!nonzero.empty()) throw Refusal(nonzero);
  set_partners(loaded, stored_partners);
  return local_particle_hash(loaded, f.meta.version, order_keys);
}

// ---------------------------------------------------------------------------------------------
// Writing.

// HDF5 takes one rank's attribute values: they must be everyone's.
void require_the_same_meta(const CheckpointMeta& meta, MPI_Comm comm) {
  std::array<std::uint64_t, 2> lo_hi = {meta_hash(meta), ~meta_hash(meta)};
  MPI_Allreduce(MPI_IN_PLACE, lo_hi.data(), 2, MPI_UINT64_T, MPI_MIN, comm);
  if (lo_hi[0] != ~lo_hi[1])
    throw std::logic_error("write_checkpoint: the ranks passed different CheckpointMeta");
}

// The locals' history, flattened in particle order; the rolling springs in a dataset of their
// own, so that the tangential one keeps the layout of files without rolling resistance.
struct FlatHistory {
  std::vector<std::uint8_t> counts;
  std::vector<std::uint64_t> partners;
  std::vector<Vec3> springs;
  std::vector<Vec3> rolling;
};

FlatHistory flatten_history(const ParticleStore& store, RollingModel model) {
  const bool rolling = store.history.width() == 2;
  if (rolling != (model != RollingModel::kNone))
    throw std::logic_error(
        "write_checkpoint: the history's width does not match the rolling model");
  std::size_t m = 0;
  for (std::size_t i = 0; i < store.n_local(); ++i)
    m += static_cast<std::size_t>(store.history.count(i));
  FlatHistory flat;
  flat.counts.resize(store.n_local());
  flat.partners.reserve(m);
  flat.springs.reserve(m);
  if (rolling) flat.rolling.reserve(m);
  for (std::size_t i = 0; i < store.n_local(); ++i) {
    flat.counts[i] = static_cast<std::uint8_t>(store.history.count(i));
    const auto keys = store.history.partners(i);
    const auto values = store.history.springs(i);
    for (const PartnerKey key : keys) flat.partners.push_back(stored_key(key));
    for (std::size_t k = 0; k < keys.size(); ++k) {
      flat.springs.push_back(values[k * (rolling ? 2 : 1)]);
      if (rolling) flat.rolling.push_back(values[2 * k + 1]);
    }
  }
  return flat;
}

fs::path directory_of(const fs::path& file) {
  return file.parent_path().empty() ? fs::path(".") : file.parent_path();
}

// Rank 0: why a checkpoint of `bytes` cannot go beside `target` (no directory, too little
// room), or empty.
std::string room_for(const fs::path& target, std::uint64_t bytes) {
  std::error_code ec;
  const fs::path dir = directory_of(target);
  if (!fs::is_directory(dir, ec)) return "no directory " + dir.string();
  return space_shortfall(dir, bytes);
}

// Collective: creates `temporary` and writes the whole checkpoint into it; throws Refusal on
// any failure (those of collective writes once the file is closed: defer()).
void write_file(const fs::path& temporary, const CheckpointMeta& meta, std::uint64_t checksum,
                const ParticleStore& store, const FlatHistory& history, const Rows& particles,
                const Rows& springs, MPI_Comm comm) {
  Hid fapl = file_access(comm, kWriting);
  // The 1.8 format checksums its metadata (object headers, B-trees), so HDF5 itself notices
  // damage there; 1.8 and later libraries read it.
  check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_V18), kWriting,
        "format bounds");
  // All attributes in the root's object header, under its checksum.
  Hid fcpl = checked(H5Pcreate(H5P_FILE_CREATE), H5Pclose, kWriting, "fcpl");
  check(H5Pset_attr_phase_change(fcpl.get(), 64, 0), kWriting, "fcpl");
  Hid h5 = checked(H5Fcreate(temporary.c_str(), H5F_ACC_TRUNC, fcpl.get(), fapl.get()), H5Fclose,
                   kWriting, "cannot create " + temporary.string());
  Hid dcpl = checked(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, kWriting, "dcpl");
  // Every element is written; filling first would write the file twice.
  check(H5Pset_fill_time(dcpl.get(), H5D_FILL_TIME_NEVER), kWriting, "dcpl");
  Hid dxpl = collective_transfer(kWriting);
  std::string late;  // see defer()
  const auto write = [&](hid_t group, const std::string& path, const char* name, const auto* data,
                         const Rows& rows) {
    write_rows(group, path, name, data, rows, dcpl.get(), dxpl.get(), late);
  };
  {
    Hid root_group =
        checked(H5Gopen2(h5.get(), "/", H5P_DEFAULT), H5Gclose, kWriting, "root group");
    write_meta(root_group.get(), meta, checksum);
  }
  {
    Hid g = checked(H5Gcreate2(h5.get(), kParticles, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                    H5Gclose, kWriting, "cannot create group particles");
    for_each_array(store, [&](const char* name, const auto& array) {
      write(g.get(), particles_path(name), name, array.data(), particles);
    });
  }
  {
    Hid g = checked(H5Gcreate2(h5.get(), kContacts, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                    H5Gclose, kWriting, "cannot create group contacts");
    write(g.get(), "contacts/count", "count", history.counts.data(), particles);
    write(g.get(), "contacts/partner", "partner", history.partners.data(), springs);
    write(g.get(), "contacts/spring", "spring", history.springs.data(), springs);
    if (meta.parameters.rolling != RollingModel::kNone)
      write(g.get(), "contacts/rolling", "rolling", history.rolling.data(), springs);
  }
  // Onto the disk before the rename makes it the checkpoint.
  defer(H5Fflush(h5.get(), H5F_SCOPE_GLOBAL), late, "cannot flush " + temporary.string());
  defer(h5.reset() ? 0 : -1, late, "cannot close " + temporary.string());
  if (!late.empty()) throw Refusal(late);
}

// Rank 0, once every rank is done with the file: without an earlier `error`, renames the
// complete temporary file over the target, then makes the rename durable; otherwise (or when
// the rename fails) removes the temporary file. Returns what went wrong.
std::string publish(const fs::path& temporary, const fs::path& target, std::string error) {
  std::error_code ec;
  if (error.empty()) {
    fs::rename(temporary, target, ec);
    if (ec) error = "cannot rename " + temporary.string() + " over it: " + ec.message();
  }
  if (error.empty()) {
    // A file system that cannot sync a directory still renamed atomically, so a failure here
    // is not worth refusing the checkpoint.
    const int fd = ::open(directory_of(target).c_str(), O_RDONLY | O_DIRECTORY);
    if (fd >= 0) {
      ::fsync(fd);
      ::close(fd);
    }
  } else if (fs::is_regular_file(temporary, ec)) {
    fs::remove(temporary, ec);
  }
  return error;
}

}  // namespace

void write_checkpoint(const std::filesystem::path& path, CheckpointMeta meta,
                      const ParticleStore& store, MPI_Comm comm) {
  const QuietHdf5 quiet;
  const bool root = rank_of(comm) == 0;
  // Rank 0's name, so that every rank creates, renames and reports the same file.
  const fs::path target = comm::broadcast(path.string(), 0, comm);
  const fs::path temporary = target.string() + ".tmp";

  const FlatHistory history = flatten_history(store, meta.parameters.rolling);
  const auto n_local = static_cast<std::uint64_t>(store.n_local());
  const auto m_local = static_cast<std::uint64_t>(history.partners.size());
  const Rows particles{sum_all(n_local, comm), offset_of(n_local, comm), n_local};
  const Rows springs{sum_all(m_local, comm), offset_of(m_local, comm), m_local};

  meta.version = kCheckpointVersion;
  if (!(meta.max_radius_m.value_or(0) > 0))
    throw std::logic_error("write_checkpoint: CheckpointMeta without the run's max_radius_m");
  meta.particle_count = static_cast<std::int64_t>(particles.total);
  meta.ranks = size_of(comm);
  require_the_same_meta(meta, comm);
  const std::uint64_t checksum =
      meta_hash(meta) + sum_all(local_particle_hash(store, meta.version), comm);

  const std::uint64_t bytes =
      estimated_bytes(particles.total, springs.total, store.history.width());
  std::string error = agree(root ? room_for(target, bytes) : std::string(), comm);
  if (error.empty())
    error = attempt_together(
        [&] { write_file(temporary, meta, checksum, store, history, particles, springs, comm); },
        comm);
  MPI_Barrier(comm);
  error = agree(root ? publish(temporary, target, error) : std::string(), comm);
  if (!error.empty()) throw RunError(target.string() + ": cannot write the checkpoint: " + error);
}

CheckpointMeta read_checkpoint(const std::filesystem::path& path, ParticleStore& store,
                               MPI_Comm comm) {
  QuietHdf5 quiet;
  const long failures_before = hdf5_failures;
  const fs::path source = comm::broadcast(path.string(), 0, comm);
  const auto refuse = [&](const std::string& error) {
    if (error.empty()) return;
    if (hdf5_failures != failures_before) quiet.stay_quiet();
    throw InputError(source.string() + ": " + error);
  };

  int busy = store.size() != 0;
  MPI_Allreduce(MPI_IN_PLACE, &busy, 1, MPI_INT, MPI_MAX, comm);
  if (busy) throw std::logic_error("read_checkpoint needs an empty ParticleStore on every rank");

  refuse(agree(rank_of(comm) == 0 ? probe(source) : std::string(), comm));

  // Read into a store of our own: the caller's sees nothing until everything checked out.
  ParticleStore loaded;
  CheckpointMeta meta;
  {
    // Opened on every rank, or on none (the HDF5 metadata every rank reads is the same bytes).
    OpenCheckpoint file;
    refuse(attempt_together([&] { open_checkpoint(file, source, loaded, comm); }, comm));
    meta = file.meta;
    Hid dxpl;
    std::vector<std::uint8_t> counts;
    refuse(attempt_together(
        [&] {
          // Inside the agreed attempt: a share too large for memory is refused on every rank.
          loaded.reserve(file.particles.count);  // exactly: the share may be all it ever holds
          loaded.append_locals(file.particles.count);
          counts.resize(file.particles.count);
          dxpl = collective_transfer(kReading);
          read_rows(file.counts_set.get(), "contacts/count", counts.data(), file.particles,
                    dxpl.get());
        },
        comm));
    Rows springs;
    for (const std::uint8_t count : counts) springs.count += count;
    springs.total = sum_all(springs.count, comm);
    if (springs.total != file.spring_total)
      refuse(std::string(kReading) + "the contact counts add up to " +
             std::to_string(springs.total) + ", contacts/partner holds " +
             std::to_string(file.spring_total));
    springs.offset = offset_of(springs.count, comm);

    std::uint64_t local_hash = 0;
    refuse(attempt_together(
        [&] { local_hash = read_particles(file, loaded, counts, springs, dxpl.get()); }, comm));
    // Hashed from what the store now holds, so the check covers the whole way from disk.
    if (meta_hash(meta) + sum_all(local_hash, comm) != file.stored_checksum)
      refuse(std::string(kReading) + "checksum mismatch (the data differ from what was written)");
  }
  // HDF5 keeps the blocks a read freed on its own free lists (about 0.4 MB a rank for the 100k
  // hopper); they would stay resident for the whole run.
  H5garbage_collect();
  if (meta.settled_time_s && std::isnan(*meta.settled_time_s)) meta.settled_time_s.reset();
  store = std::move(loaded);
  return meta;
}

}  // namespace grainflow
