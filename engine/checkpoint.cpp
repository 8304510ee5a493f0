#include "engine/checkpoint.hpp"

#include <fcntl.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <span>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "engine/communicator.hpp"
#include "engine/errors.hpp"
#include "engine/hdf5_io.hpp"
#include "engine/material.hpp"
#include "engine/particle_fields.hpp"

namespace grainflow {

namespace {

namespace fs = std::filesystem;
using namespace hdf5;  // NOLINT: the checkpoint format is written in its HDF5 layer

// Identifies a grainflow checkpoint among HDF5 files; the version says which layout it has.
constexpr char kFormat[] = "grainflow checkpoint";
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
// The checksum: every particle's fields and contact history are hashed word by word, and the
// hashes are summed (mod 2^64), so the sum does not depend on which rank holds which particle.
// Each step of the hash is a bijection of the running value, so changing any one word of a
// particle always changes its hash, and therefore the sum: a flipped bit cannot go unnoticed.

std::uint64_t mix(std::uint64_t h, std::uint64_t word) {
  // splitmix64's finaliser: bijective, with every input bit reaching every output bit.
  std::uint64_t z = (h ^ word) + 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
std::uint64_t mix(std::uint64_t h, double d) {
  return mix(h, std::bit_cast<std::uint64_t>(d));
}
std::uint64_t mix(std::uint64_t h, const Vec3& v) {
  return mix(mix(mix(h, v.x()), v.y()), v.z());
}
std::uint64_t mix(std::uint64_t h, const std::string& s) {
  h = mix(h, static_cast<std::uint64_t>(s.size()));
  for (std::size_t i = 0; i < s.size(); i += 8) {
    std::uint64_t word = 0;
    std::memcpy(&word, s.data() + i, std::min<std::size_t>(8, s.size() - i));
    h = mix(h, word);
  }
  return h;
}

std::uint64_t mix(std::uint64_t h, std::uint32_t v) {
  return mix(h, static_cast<std::uint64_t>(v));
}
std::uint64_t mix(std::uint64_t h, std::int32_t v) {
  return mix(h, static_cast<std::uint32_t>(v));
}

// Files of versions 1-3 also hold particles/mass and particles/inertia, after the radius.
// They are derived from the radius and the density now, and not read: the checksum covers
// them as derived, which are the values those versions stored, to the bit.
constexpr int kLastVersionWithStoredMass = 3;
// Files from version 5 on record the radius the run was sized for (max_radius_m).
constexpr int kFirstVersionWithMaxRadius = 5;

// Files of reproducible runs made before its pair sums were exact also hold particles/order_key
// (uint32), a field after all the others: checked with them, then dropped, as nothing needs it.
constexpr const char* kDroppedOrderKeys = "order_key";

std::uint64_t particle_hash(const ParticleStore& s, std::size_t i, int version,
                            std::span<const std::uint32_t> dropped_order_keys) {
  std::uint64_t h = 0x67726169'6e666c6full;  // "grainflo"
  for_each_field(kCheckpoint, [&](const auto& field) {
    using T = typename std::decay_t<decltype(field)>::value_type;
    if (s.holds(field.use))
      h = mix(h, (s.*(field.member))[i]);
    else if (field.carried_by(kGearOnly))
      h = mix(h, zero_value<T>());
    if (version <= kLastVersionWithStoredMass && std::string_view(field.name) == "radius")
      h = mix(mix(h, s.mass_kg(i)), s.inertia_kg_m2(i));
  });
  if (!dropped_order_keys.empty()) h = mix(h, dropped_order_keys[i]);
  h = mix(h, static_cast<std::uint64_t>(s.history.count(i)));
  for (const PartnerKey key : s.history.partners(i)) h = mix(h, stored_key(key));
  for (const Vec3& spring : s.history.springs(i)) h = mix(h, spring);
  return h;
}

// The attributes are covered too (all but the version, which is checked first, and the
// checksum itself), so that damage to the step or a parameter is noticed as well.
std::uint64_t meta_hash(const CheckpointMeta& m) {
  const CheckpointParameters& p = m.parameters;
  std::uint64_t h = 0x6d657461'64617461ull;  // "metadata"
  h = mix(h, m.case_name);
  h = mix(h, static_cast<std::uint64_t>(m.step));
  h = mix(h, m.time_s);
  h = mix(h, static_cast<std::uint64_t>(m.particle_count));
  h = mix(h, static_cast<std::uint64_t>(m.ranks));
  h = mix(h, std::uint64_t{m.settled_time_s.has_value()});
  if (m.settled_time_s) h = mix(h, *m.settled_time_s);
  h = mix(h, p.time_step_s);
  h = mix(h, std::uint64_t{p.integrator == IntegratorKind::kVelocityVerlet});
  for (const MaterialConfig* mat : {&p.particle_material, &p.wall_material}) {
    h = mix(h, mat->youngs_modulus_pa);
    h = mix(h, mat->poisson_ratio);
    h = mix(h, mat->density_kg_m3);
    h = mix(h, mat->restitution);
    h = mix(h, mat->friction);
  }
  h = mix(h, p.gravity);
  h = mix(h, p.domain_min);
  h = mix(h, p.domain_max);
  if (m.version >= 2) {
    h = mix(h, static_cast<std::uint64_t>(p.tangential));
    h = mix(h, p.wall_pair_restitution);
    h = mix(h, p.wall_pair_friction);
  }
  if (m.version >= 3) {
    h = mix(h, static_cast<std::uint64_t>(p.rolling));
    h = mix(h, p.rolling_friction);
    h = mix(h, p.wall_pair_rolling_friction);
  }
  if (m.version >= kFirstVersionWithMaxRadius) h = mix(h, m.max_radius_m.value_or(0.0));
  return h;
}

std::uint64_t local_particle_hash(const ParticleStore& s, int version,
                                  std::span<const std::uint32_t> dropped_order_keys = {}) {
  std::uint64_t sum = 0;
  for (std::size_t i = 0; i < s.n_local(); ++i)
    sum += particle_hash(s, i, version, dropped_order_keys);
  return sum;
}

// ---------------------------------------------------------------------------------------------
// Attribute names of the parameters, on the root group.

struct MaterialAttributes {
  const char* youngs_modulus;
  const char* poisson_ratio;
  const char* density;
  const char* restitution;
  const char* friction;
};
constexpr MaterialAttributes kParticleMaterial = {
    "particle_youngs_modulus_pa", "particle_poisson_ratio", "particle_density_kg_m3",
    "particle_restitution", "particle_friction"};
constexpr MaterialAttributes kWallMaterial = {"wall_youngs_modulus_pa", "wall_poisson_ratio",
                                              "wall_density_kg_m3", "wall_restitution",
                                              "wall_friction"};

void write_material(hid_t root, const MaterialAttributes& names, const MaterialConfig& m) {
  write_double(root, names.youngs_modulus, m.youngs_modulus_pa);
  write_double(root, names.poisson_ratio, m.poisson_ratio);
  write_double(root, names.density, m.density_kg_m3);
  write_double(root, names.restitution, m.restitution);
  write_double(root, names.friction, m.friction);
}
MaterialConfig read_material(const AttributeReader& r, const MaterialAttributes& names) {
  MaterialConfig m;
  m.youngs_modulus_pa = r.number(names.youngs_modulus);
  m.poisson_ratio = r.number(names.poisson_ratio);
  m.density_kg_m3 = r.number(names.density);
  m.restitution = r.number(names.restitution);
  m.friction = r.number(names.friction);
  return m;
}

void write_meta(hid_t root, const CheckpointMeta& m, std::uint64_t checksum) {
  write_string(root, "format", kFormat);
  write_int(root, "version", m.version, H5T_STD_I32LE);
  write_string(root, "case_name", m.case_name);
  write_int(root, "step", m.step, H5T_STD_I64LE);
  write_double(root, "time_s", m.time_s);
  write_int(root, "particle_count", m.particle_count, H5T_STD_I64LE);
  write_int(root, "ranks", m.ranks, H5T_STD_I32LE);
  if (m.settled_time_s) write_double(root, "settled_time_s", *m.settled_time_s);
  write_double(root, "max_radius_m", *m.max_radius_m);
  const CheckpointParameters& p = m.parameters;
  write_double(root, "time_step_s", p.time_step_s);
  write_string(root, "integrator", integrator_name(p.integrator));
  write_material(root, kParticleMaterial, p.particle_material);
  write_material(root, kWallMaterial, p.wall_material);
  write_vec3(root, "gravity_m_s2", p.gravity);
  write_vec3(root, "domain_min_m", p.domain_min);
  write_vec3(root, "domain_max_m", p.domain_max);
  write_string(root, "tangential_model", tangential_model_name(p.tangential));
  write_double(root, "wall_pair_restitution", p.wall_pair_restitution);
  write_double(root, "wall_pair_friction", p.wall_pair_friction);
  write_string(root, "rolling_model", rolling_model_name(p.rolling));
  write_double(root, "rolling_friction", p.rolling_friction);
  write_double(root, "wall_pair_rolling_friction", p.wall_pair_rolling_friction);
  write_uint64(root, "checksum", checksum);
}

// Everything but the format and version, which the caller has checked. settled_time_s may come
// back as NaN here: the checksum covers what is stored, the caller then reads NaN as "none".
TangentialModel read_tangential(const AttributeReader& r) {
  const std::string name = r.text("tangential_model");
  for (const TangentialModel m :
       {TangentialModel::kHistory, TangentialModel::kMindlinForce, TangentialModel::kMindlinRescale,
        TangentialModel::kMindlinRescaleForce})
    if (name == tangential_model_name(m)) return m;
  throw Refusal(std::string(kReading) + "attribute 'tangential_model' is '" + name +
                "', which names no tangential model");
}

RollingModel read_rolling(const AttributeReader& r) {
  const std::string name = r.text("rolling_model");
  for (const RollingModel m : {RollingModel::kNone, RollingModel::kEpsd2})
    if (name == rolling_model_name(m)) return m;
  throw Refusal(std::string(kReading) + "attribute 'rolling_model' is '" + name +
                "', which names no rolling model");
}

CheckpointMeta read_meta(const AttributeReader& r, std::int64_t version) {
  CheckpointMeta m;
  m.case_name = r.text("case_name");
  m.step = r.integer("step");
  m.time_s = r.number("time_s");
  m.particle_count = r.integer("particle_count");
  const std::int64_t ranks = r.integer("ranks");
  if (ranks < 1 || ranks > std::numeric_limits<int>::max())
    throw Refusal(std::string(kReading) + "attribute 'ranks' is " + std::to_string(ranks));
  m.ranks = static_cast<int>(ranks);
  if (r.exists("settled_time_s")) m.settled_time_s = r.number("settled_time_s");
  if (version >= kFirstVersionWithMaxRadius) {
    m.max_radius_m = r.number("max_radius_m");
    if (!(*m.max_radius_m > 0) || !std::isfinite(*m.max_radius_m))
      throw Refusal(std::string(kReading) + "attribute 'max_radius_m' is " +
                    std::to_string(*m.max_radius_m) + ", expected a positive radius in m");
  }
  CheckpointParameters& p = m.parameters;
  p.time_step_s = r.number("time_step_s");
  const std::string integrator = r.text("integrator");
  if (integrator == "gear5")
    p.integrator = IntegratorKind::kGear5;
  else if (integrator == "velocity_verlet")
    p.integrator = IntegratorKind::kVelocityVerlet;
  else
    throw Refusal(std::string(kReading) + "attribute 'integrator' is '" + integrator +
                  "', expected 'gear5' or 'velocity_verlet'");
  p.particle_material = read_material(r, kParticleMaterial);
  p.wall_material = read_material(r, kWallMaterial);
  p.gravity = r.vec3("gravity_m_s2");
  p.domain_min = r.vec3("domain_min_m");
  p.domain_max = r.vec3("domain_max_m");
  if (version >= 2) {
    p.tangential = read_tangential(r);
    p.wall_pair_restitution = r.number("wall_pair_restitution");
    p.wall_pair_friction = r.number("wall_pair_friction");
  } else {
    p.wall_pair_restitution = 0.5 * (p.particle_material.restitution + p.wall_material.restitution);
    p.wall_pair_friction = 0.5 * (p.particle_material.friction + p.wall_material.friction);
  }
  if (version >= 3) {
    p.rolling = read_rolling(r);
    p.rolling_friction = r.number("rolling_friction");
    p.wall_pair_rolling_friction = r.number("wall_pair_rolling_friction");
  }
  return m;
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

}  // namespace

void write_checkpoint(const std::filesystem::path& path, CheckpointMeta meta,
                      const ParticleStore& store, MPI_Comm comm) {
  const QuietHdf5 quiet;
  const bool root = rank_of(comm) == 0;
  // Rank 0's name, so that every rank creates, renames and reports the same file.
  const fs::path target = comm::broadcast(path.string(), 0, comm);
  const fs::path temporary = target.string() + ".tmp";
  const std::string file = target.string();

  const auto n_local = static_cast<std::uint64_t>(store.n_local());
  std::uint64_t m_local = 0;
  for (std::size_t i = 0; i < store.n_local(); ++i)
    m_local += static_cast<std::uint64_t>(store.history.count(i));
  const Rows particles{sum_all(n_local, comm), offset_of(n_local, comm), n_local};
  const Rows springs{sum_all(m_local, comm), offset_of(m_local, comm), m_local};

  meta.version = kCheckpointVersion;
  if (!(meta.max_radius_m.value_or(0) > 0))
    throw std::logic_error("write_checkpoint: CheckpointMeta without the run's max_radius_m");
  meta.particle_count = static_cast<std::int64_t>(particles.total);
  meta.ranks = size_of(comm);
  // HDF5 takes one rank's attribute values: they must be everyone's.
  std::array<std::uint64_t, 2> lo_hi = {meta_hash(meta), ~meta_hash(meta)};
  MPI_Allreduce(MPI_IN_PLACE, lo_hi.data(), 2, MPI_UINT64_T, MPI_MIN, comm);
  if (lo_hi[0] != ~lo_hi[1])
    throw std::logic_error("write_checkpoint: the ranks passed different CheckpointMeta");
  const std::uint64_t checksum =
      meta_hash(meta) + sum_all(local_particle_hash(store, meta.version), comm);

  // The history, flattened in particle order; the rolling springs in a dataset of their own,
  // so that the tangential one keeps the layout of files without rolling resistance.
  const bool rolling = store.history.width() == 2;
  if (rolling != (meta.parameters.rolling != RollingModel::kNone))
    throw std::logic_error(
        "write_checkpoint: the history's width does not match the rolling model");
  std::vector<std::uint8_t> counts(store.n_local());
  std::vector<std::uint64_t> partners;
  std::vector<Vec3> spring_values, rolling_values;
  partners.reserve(m_local);
  spring_values.reserve(m_local);
  if (rolling) rolling_values.reserve(m_local);
  for (std::size_t i = 0; i < store.n_local(); ++i) {
    counts[i] = static_cast<std::uint8_t>(store.history.count(i));
    const auto keys = store.history.partners(i);
    const auto values = store.history.springs(i);
    for (const PartnerKey key : keys) partners.push_back(stored_key(key));
    for (std::size_t k = 0; k < keys.size(); ++k) {
      spring_values.push_back(values[k * (rolling ? 2 : 1)]);
      if (rolling) rolling_values.push_back(values[2 * k + 1]);
    }
  }

  std::string error;
  if (root) {
    std::error_code ec;
    const fs::path parent = target.parent_path().empty() ? fs::path(".") : target.parent_path();
    if (!fs::is_directory(parent, ec))
      error = "no directory " + parent.string();
    else
      error = space_shortfall(
          parent, estimated_bytes(particles.total, springs.total, store.history.width()));
  }
  error = agree(error, comm);
  if (error.empty()) {
    error = attempt_together(
        [&] {
          Hid fapl = file_access(comm, kWriting);
          // The 1.8 format checksums its metadata (object headers, B-trees), so HDF5
          // itself notices damage there; 1.8 and later libraries read it.
          check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_V18), kWriting,
                "format bounds");
          // All attributes in the root's object header, under its checksum.
          Hid fcpl = checked(H5Pcreate(H5P_FILE_CREATE), H5Pclose, kWriting, "fcpl");
          check(H5Pset_attr_phase_change(fcpl.get(), 64, 0), kWriting, "fcpl");
          Hid h5 = checked(H5Fcreate(temporary.c_str(), H5F_ACC_TRUNC, fcpl.get(), fapl.get()),
                           H5Fclose, kWriting, "cannot create " + temporary.string());
          Hid dcpl = checked(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, kWriting, "dcpl");
          // Every element is written; filling first would write the file twice.
          check(H5Pset_fill_time(dcpl.get(), H5D_FILL_TIME_NEVER), kWriting, "dcpl");
          Hid dxpl = collective_transfer(kWriting);
          std::string late;  // see defer()
          {
            Hid root_group =
                checked(H5Gopen2(h5.get(), "/", H5P_DEFAULT), H5Gclose, kWriting, "root group");
            write_meta(root_group.get(), meta, checksum);
          }
          {
            Hid g = checked(H5Gcreate2(h5.get(), kParticles, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                            H5Gclose, kWriting, "cannot create group particles");
            for_each_array(store, [&](const char* name, const auto& array) {
              write_rows(g.get(), particles_path(name), name, array.data(), particles, dcpl.get(),
                         dxpl.get(), late);
            });
          }
          {
            Hid g = checked(H5Gcreate2(h5.get(), kContacts, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                            H5Gclose, kWriting, "cannot create group contacts");
            write_rows(g.get(), "contacts/count", "count", counts.data(), particles, dcpl.get(),
                       dxpl.get(), late);
            write_rows(g.get(), "contacts/partner", "partner", partners.data(), springs, dcpl.get(),
                       dxpl.get(), late);
            write_rows(g.get(), "contacts/spring", "spring", spring_values.data(), springs,
                       dcpl.get(), dxpl.get(), late);
            if (rolling)
              write_rows(g.get(), "contacts/rolling", "rolling", rolling_values.data(), springs,
                         dcpl.get(), dxpl.get(), late);
          }
          // Onto the disk before the rename makes it the checkpoint.
          defer(H5Fflush(h5.get(), H5F_SCOPE_GLOBAL), late, "cannot flush " + temporary.string());
          defer(h5.reset() ? 0 : -1, late, "cannot close " + temporary.string());
          if (!late.empty()) throw Refusal(late);
        },
        comm);
  }
  MPI_Barrier(comm);
  if (root) {
    std::error_code ec;
    if (error.empty()) {
      fs::rename(temporary, target, ec);
      if (ec) error = "cannot rename " + temporary.string() + " over it: " + ec.message();
    }
    if (error.empty()) {
      // The rename itself onto the disk; a file system that cannot sync a directory still
      // renamed atomically, so a failure here is not worth refusing the checkpoint.
      const fs::path parent = target.parent_path().empty() ? fs::path(".") : target.parent_path();
      const int fd = ::open(parent.c_str(), O_RDONLY | O_DIRECTORY);
      if (fd >= 0) {
        ::fsync(fd);
        ::close(fd);
      }
    } else if (fs::is_regular_file(temporary, ec)) {
      fs::remove(temporary, ec);
    }
  }
  error = agree(root ? error : std::string(), comm);
  if (!error.empty()) throw RunError(file + ": cannot write the checkpoint: " + error);
}

CheckpointMeta read_checkpoint(const std::filesystem::path& path, ParticleStore& store,
                               MPI_Comm comm) {
  QuietHdf5 quiet;
  const long failures_before = hdf5_failures;
  const fs::path source = comm::broadcast(path.string(), 0, comm);
  const std::string file = source.string();
  const auto refuse = [&](const std::string& error) {
    if (error.empty()) return;
    if (hdf5_failures != failures_before) quiet.stay_quiet();
    throw InputError(file + ": " + error);
  };

  int busy = store.size() != 0;
  MPI_Allreduce(MPI_IN_PLACE, &busy, 1, MPI_INT, MPI_MAX, comm);
  if (busy) throw std::logic_error("read_checkpoint needs an empty ParticleStore on every rank");

  refuse(agree(rank_of(comm) == 0 ? probe(source) : std::string(), comm));

  // Read into a store of our own: the caller's sees nothing until everything checked out.
  ParticleStore loaded;
  // Opened on every rank, or on none (the HDF5 metadata every rank reads is the same bytes).
  Hid h5;
  CheckpointMeta meta;
  std::uint64_t stored_checksum = 0;
  Rows particles, springs;
  std::vector<std::pair<std::string, Hid>> arrays;
  std::vector<std::pair<std::string, Hid>> zero_arrays;  // Gear's, of a velocity Verlet run
  Hid counts_set, partner_set, spring_set, rolling_set, order_key_set;
  refuse(attempt_together(
      [&] {
        Hid fapl = file_access(comm, kReading);
        h5 = checked(H5Fopen(source.c_str(), H5F_ACC_RDONLY, fapl.get()), H5Fclose, kReading,
                     "HDF5 cannot open it");
        Hid root_group = checked(H5Gopen2(h5.get(), "/", H5P_DEFAULT), H5Gclose, kReading,
                                 "the root group (which holds the attributes)");
        const AttributeReader attributes(root_group.get());
        if (!attributes.exists("format"))
          throw Refusal("not a grainflow checkpoint (no 'format' attribute)");
        std::string format;
        try {
          format = attributes.text("format");
        } catch (const Refusal&) {
          throw Refusal("not a grainflow checkpoint (its 'format' is not text)");
        }
        if (format != kFormat)
          throw Refusal("not a grainflow checkpoint (format '" + format + "')");
        const std::int64_t version = attributes.integer("version");
        if (version < kOldestReadableCheckpointVersion || version > kCheckpointVersion)
          throw Refusal("checkpoint version " + std::to_string(version) +
                        ", this grainflow reads versions " +
                        std::to_string(kOldestReadableCheckpointVersion) + " to " +
                        std::to_string(kCheckpointVersion));
        meta = read_meta(attributes, version);
        meta.version = static_cast<int>(version);
        loaded.set_density_kg_m3(meta.parameters.particle_material.density_kg_m3);
        // A velocity Verlet run's Gear derivatives are zeros: not read, not allocated.
        loaded.set_gear_derivatives(meta.parameters.integrator == IntegratorKind::kGear5);
        stored_checksum = attributes.uint64("checksum");

        const hsize_t n = rows_of(h5.get(), particles_path("id"));
        if (meta.particle_count < 0 || static_cast<hsize_t>(meta.particle_count) != n)
          throw Refusal(std::string(kReading) + "particles/id holds " + std::to_string(n) +
                        " particles, the particle_count attribute says " +
                        std::to_string(meta.particle_count));
        for_each_array(loaded, [&](const char* name, const auto& array) {
          using T = typename std::decay_t<decltype(array)>::value_type;
          arrays.emplace_back(name, open_dataset<T>(h5.get(), particles_path(name), n));
        });
        if (!loaded.holds_gear_derivatives())
          for_each_field(kCheckpoint, [&](const auto& field) {
            if (field.carried_by(kGearOnly))
              zero_arrays.emplace_back(field.name,
                                       open_dataset<Vec3>(h5.get(), particles_path(field.name), n));
          });
        if (H5Lexists(h5.get(), particles_path(kDroppedOrderKeys).c_str(), H5P_DEFAULT) > 0)
          order_key_set =
              open_dataset<std::uint32_t>(h5.get(), particles_path(kDroppedOrderKeys), n);
        counts_set = open_dataset<std::uint8_t>(h5.get(), "contacts/count", n);
        const hsize_t m = rows_of(h5.get(), "contacts/partner");
        partner_set = open_dataset<std::uint64_t>(h5.get(), "contacts/partner", m);
        spring_set = open_dataset<Vec3>(h5.get(), "contacts/spring", m);
        // The rolling springs are there exactly when the file says a rolling model ran.
        if (meta.parameters.rolling != RollingModel::kNone)
          rolling_set = open_dataset<Vec3>(h5.get(), "contacts/rolling", m);
        loaded.history.set_width(meta.parameters.rolling != RollingModel::kNone ? 2 : 1);
        particles = share_of(n, comm);
        springs.total = m;
      },
      comm));

  loaded.reserve(particles.count);  // exactly: one rank's share may be all it ever holds
  loaded.append_locals(particles.count);
  Hid dxpl;
  std::vector<std::uint8_t> counts(particles.count);
  std::uint64_t m_local = 0;
  refuse(attempt_together(
      [&] {
        dxpl = collective_transfer(kReading);
        read_rows(counts_set.get(), "contacts/count", counts.data(), particles, dxpl.get());
        for (const std::uint8_t count : counts) m_local += count;
      },
      comm));
  const std::uint64_t m_total = sum_all(m_local, comm);
  if (m_total != springs.total)
    refuse(std::string(kReading) + "the contact counts add up to " + std::to_string(m_total) +
           ", contacts/partner holds " + std::to_string(springs.total));
  springs.offset = offset_of(m_local, comm);
  springs.count = m_local;

  std::uint64_t local_hash = 0;
  refuse(attempt_together(
      [&] {
        std::size_t k = 0;
        for_each_array(loaded, [&](const char* name, auto& array) {
          read_rows(arrays[k++].second.get(), particles_path(name), array.data(), particles,
                    dxpl.get());
        });
        const std::string nonzero = nonzero_dataset(zero_arrays, particles, dxpl.get());
        const bool old_order_keys = order_key_set.get() >= 0;
        std::vector<std::uint32_t> order_keys(old_order_keys ? particles.count : 0);
        if (old_order_keys)
          read_rows(order_key_set.get(), particles_path(kDroppedOrderKeys), order_keys.data(),
                    particles, dxpl.get());
        // Straight into the history's flat arrays: no second copy, no growing run by run.
        loaded.history.assign_counts(std::vector<std::uint32_t>(counts.begin(), counts.end()));
        std::vector<std::uint64_t> stored_partners(springs.count);
        read_rows(partner_set.get(), "contacts/partner", stored_partners.data(), springs,
                  dxpl.get());
        read_springs(loaded.history, spring_set.get(), rolling_set.get(), springs, dxpl.get());
        if (!nonzero.empty()) throw Refusal(nonzero);
        set_partners(loaded, stored_partners);
        local_hash = local_particle_hash(loaded, meta.version, order_keys);
      },
      comm));
  // Hashed from what the store now holds, so the check covers the whole way from disk.
  if (meta_hash(meta) + sum_all(local_hash, comm) != stored_checksum)
    refuse(std::string(kReading) + "checksum mismatch (the data differ from what was written)");

  if (meta.settled_time_s && std::isnan(*meta.settled_time_s)) meta.settled_time_s.reset();
  arrays.clear();
  zero_arrays.clear();
  counts_set.reset();
  partner_set.reset();
  spring_set.reset();
  rolling_set.reset();
  order_key_set.reset();
  h5.reset();
  // HDF5 keeps the blocks a read freed on its own free lists (about 0.4 MB a rank for the 100k
  // hopper); they would stay resident for the whole run.
  H5garbage_collect();
  store = std::move(loaded);
  return meta;
}

}  // namespace grainflow
