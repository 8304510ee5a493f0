#include "engine/exchange.hpp"

#include <array>
#include <climits>
#include <cstring>
#include <stdexcept>
#include <string>

#include "engine/errors.hpp"

namespace grainflow {

namespace {

static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 must be three packed doubles");

// Tags: one for migration, then four per axis for the halo (sizes and data, each up and down).
constexpr int kTagMigrate = 0x4700;
constexpr int kTagHaloBase = 0x4710;
constexpr int halo_tag(int axis, int purpose) {
  return kTagHaloBase + 4 * axis + 2 * purpose;
}

// Everything a migrating particle carries besides its scalars and history.
constexpr std::array<std::vector<Vec3> ParticleStore::*, 11> kMigrantVectors = {
    &ParticleStore::x,  &ParticleStore::v,  &ParticleStore::a, &ParticleStore::x3,
    &ParticleStore::x4, &ParticleStore::x5, &ParticleStore::w, &ParticleStore::dw,
    &ParticleStore::w3, &ParticleStore::w4, &ParticleStore::w5};
constexpr std::array<std::vector<Vec3> ParticleStore::*, 3> kGhostVectors = {
    &ParticleStore::x, &ParticleStore::v, &ParticleStore::w};

// id, radius, mass, inertia, layer, contacts; then the vectors; then the history.
constexpr std::size_t kMigrantFixedBytes = sizeof(std::uint64_t) + 3 * sizeof(double) +
                                           2 * sizeof(std::int32_t) +
                                           kMigrantVectors.size() * sizeof(Vec3);
// id, radius, mass, inertia, layer; then x, v, w; then the particle-partner history.
constexpr std::size_t kGhostFixedBytes = sizeof(std::uint64_t) + 3 * sizeof(double) +
                                         sizeof(std::int32_t) + kGhostVectors.size() * sizeof(Vec3);

template <class T>
std::byte* put(std::byte* out, const T& value) {
  std::memcpy(out, &value, sizeof(T));
  return out + sizeof(T);
}
std::byte* put_vec(std::byte* out, const Vec3& value) {
  std::memcpy(out, value.data(), sizeof(Vec3));
  return out + sizeof(Vec3);
}
template <class T>
const std::byte* get(const std::byte* in, T& value) {
  std::memcpy(&value, in, sizeof(T));
  return in + sizeof(T);
}
const std::byte* get_vec(const std::byte* in, Vec3& value) {
  std::memcpy(value.data(), in, sizeof(Vec3));
  return in + sizeof(Vec3);
}

std::size_t migrant_size(const ParticleStore& p, std::size_t i) {
  return kMigrantFixedBytes + p.history.packed_size(i, false);
}
std::size_t ghost_size(const ParticleStore& p, std::size_t i) {
  return kGhostFixedBytes + p.history.packed_size(i, true);
}

// What migrants and ghosts both carry first: id, radius, mass, inertia, layer.
std::byte* put_identity(const ParticleStore& p, std::size_t i, std::byte* o) {
  o = put(o, p.id[i]);
  o = put(o, p.radius[i]);
  o = put(o, p.mass[i]);
  o = put(o, p.inertia[i]);
  return put(o, p.layer[i]);
}
const std::byte* get_identity(ParticleStore& p, std::size_t i, const std::byte* c) {
  c = get(c, p.id[i]);
  c = get(c, p.radius[i]);
  c = get(c, p.mass[i]);
  c = get(c, p.inertia[i]);
  return get(c, p.layer[i]);
}

std::size_t pack_migrant(const ParticleStore& p, std::size_t i, std::byte* out) {
  std::byte* o = put_identity(p, i, out);
  o = put(o, p.contacts[i]);
  for (const auto field : kMigrantVectors) o = put_vec(o, (p.*field)[i]);
  o += p.history.pack(i, o, false);
  return static_cast<std::size_t>(o - out);
}

std::size_t unpack_migrant(ParticleStore& p, std::size_t i, const std::byte* in) {
  const std::byte* c = get_identity(p, i, in);
  c = get(c, p.contacts[i]);
  for (const auto field : kMigrantVectors) c = get_vec(c, (p.*field)[i]);
  c += p.history.unpack(i, c);
  return static_cast<std::size_t>(c - in);
}

std::size_t pack_ghost(const ParticleStore& p, std::size_t i, std::byte* out) {
  std::byte* o = put_identity(p, i, out);
  for (const auto field : kGhostVectors) o = put_vec(o, (p.*field)[i]);
  o += p.history.pack(i, o, true);
  return static_cast<std::size_t>(o - out);
}

std::size_t unpack_ghost(ParticleStore& p, std::size_t i, const std::byte* in) {
  const std::byte* c = get_identity(p, i, in);
  for (const auto field : kGhostVectors) c = get_vec(c, (p.*field)[i]);
  c += p.history.unpack(i, c);
  return static_cast<std::size_t>(c - in);
}

// Unpacks `count` records from buf into the store from index `first`; the byte count must come
// out exact, or sender and receiver disagree on the format.
template <class Unpack>
void unpack_all(ParticleStore& p, std::size_t first, std::size_t count,
                std::span<const std::byte> buf, std::size_t min_record_bytes, Unpack unpack,
                const char* what) {
  std::size_t offset = 0;
  for (std::size_t k = 0; k < count && offset + min_record_bytes <= buf.size(); ++k)
    offset += unpack(p, first + k, buf.data() + offset);
  if (offset != buf.size())
    throw RunError(std::string("Exchange: ") + what + " message of " + std::to_string(buf.size()) +
                   " bytes does not hold its " + std::to_string(count) + " particles");
}

int message_count(std::size_t bytes) {
  if (bytes > static_cast<std::size_t>(INT_MAX))
    throw RunError("Exchange: message of " + std::to_string(bytes) +
                   " bytes exceeds MPI's int count");
  return static_cast<int>(bytes);
}

}  // namespace

Exchange::Exchange(MPI_Comm comm) : comm_(comm) {
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
}

void Exchange::post_faces(int low, int high, int tag, std::span<std::byte> recv_low,
                          std::span<std::byte> recv_high, std::span<const std::byte> send_low,
                          std::span<const std::byte> send_high) {
  // Receives first, so that messages land in place rather than in MPI's unexpected queue.
  auto irecv = [&](std::span<std::byte> buf, int source, int t) {
    MPI_Request& r = requests_.emplace_back();
    MPI_Irecv(buf.data(), message_count(buf.size()), MPI_BYTE, source, t, comm_, &r);
  };
  auto isend = [&](std::span<const std::byte> buf, int target, int t) {
    MPI_Request& r = requests_.emplace_back();
    MPI_Isend(buf.data(), message_count(buf.size()), MPI_BYTE, target, t, comm_, &r);
  };
  if (low >= 0) irecv(recv_low, low, tag);
  if (high >= 0) irecv(recv_high, high, tag + 1);
  if (low >= 0) isend(send_low, low, tag + 1);
  if (high >= 0) isend(send_high, high, tag);
}

void Exchange::wait_all() {
  MPI_Waitall(static_cast<int>(requests_.size()), requests_.data(), MPI_STATUSES_IGNORE);
  requests_.clear();
}

std::int64_t Exchange::migrate(ParticleStore& p, const Decomposition& d) {
  if (p.n_ghost() != 0) throw std::logic_error("Exchange::migrate with ghosts present");
  if (d.rank_count() != size_ || d.rank() != rank_)
    throw std::logic_error("Exchange::migrate: decomposition does not match the communicator");
  const std::size_t n = p.n_local();
  const auto ranks = static_cast<std::size_t>(size_);
  keep_.resize(n);
  dest_.resize(n);
  send_meta_.assign(2 * ranks, 0);
  recv_meta_.assign(2 * ranks, 0);
  std::int64_t sent = 0;
  const Box& box = d.my_box();
  for (std::size_t i = 0; i < n; ++i) {
    // Nearly everyone stays: the box test is cheaper than the search among the planes.
    const int r = box.contains(p.x[i]) ? rank_ : d.owner_of(p.x[i]);
    dest_[i] = r;
    keep_[i] = r == rank_;
    if (r == rank_) continue;
    send_meta_[2 * r] += static_cast<std::int64_t>(migrant_size(p, i));
    send_meta_[2 * r + 1] += 1;
    ++sent;
  }
  MPI_Alltoall(send_meta_.data(), 2, MPI_INT64_T, recv_meta_.data(), 2, MPI_INT64_T, comm_);

  send_offset_.resize(ranks + 1);
  recv_offset_.resize(ranks + 1);
  send_offset_[0] = recv_offset_[0] = 0;
  std::size_t arriving = 0;
  for (std::size_t r = 0; r < ranks; ++r) {
    send_offset_[r + 1] = send_offset_[r] + static_cast<std::size_t>(send_meta_[2 * r]);
    recv_offset_[r + 1] = recv_offset_[r] + static_cast<std::size_t>(recv_meta_[2 * r]);
    arriving += static_cast<std::size_t>(recv_meta_[2 * r + 1]);
  }
  send_.resize(send_offset_[ranks]);
  recv_.resize(recv_offset_[ranks]);
  cursor_.assign(send_offset_.begin(), send_offset_.end() - 1);
  for (std::size_t i = 0; i < n; ++i)
    if (!keep_[i]) cursor_[dest_[i]] += pack_migrant(p, i, send_.data() + cursor_[dest_[i]]);

  for (std::size_t r = 0; r < ranks; ++r) {
    const std::size_t bytes = recv_offset_[r + 1] - recv_offset_[r];
    if (bytes == 0) continue;
    MPI_Request& req = requests_.emplace_back();
    MPI_Irecv(recv_.data() + recv_offset_[r], message_count(bytes), MPI_BYTE, static_cast<int>(r),
              kTagMigrate, comm_, &req);
  }
  for (std::size_t r = 0; r < ranks; ++r) {
    const std::size_t bytes = send_offset_[r + 1] - send_offset_[r];
    if (bytes == 0) continue;
    MPI_Request& req = requests_.emplace_back();
    MPI_Isend(send_.data() + send_offset_[r], message_count(bytes), MPI_BYTE, static_cast<int>(r),
              kTagMigrate, comm_, &req);
  }
  // The departed are already packed: compact while the messages travel.
  p.remove_locals(keep_);
  const std::size_t first = p.append_locals(arriving);
  wait_all();
  // recv_ is ordered by source rank, so the arrivals' order does not depend on timing.
  unpack_all(p, first, arriving, recv_, kMigrantFixedBytes + 1, unpack_migrant, "migration");
  return sent;
}

void Exchange::halo(ParticleStore& p, const Decomposition& d, double cutoff_m) {
  if (p.n_ghost() != 0) throw std::logic_error("Exchange::halo with ghosts present");
  if (d.rank_count() != size_ || d.rank() != rank_)
    throw std::logic_error("Exchange::halo: decomposition does not match the communicator");
  // Forwarding face by face reaches one box further only: a narrower box would hide particles
  // two boxes away. The planes are shared, so every rank throws here alike, before any message.
  if (!d.boxes_at_least(cutoff_m))
    throw std::logic_error("Exchange::halo: a box is narrower than the cutoff");
  const Box& box = d.my_box();
  for (int axis = 0; axis < 3; ++axis) {
    if (d.grid()[axis] == 1) continue;
    const int low = d.neighbour(axis, 0);
    const int high = d.neighbour(axis, 1);
    const double low_band = box.lo[axis] + cutoff_m;
    const double high_band = box.hi[axis] - cutoff_m;
    // Ghosts of earlier axes are forwarded too: that is how edges and corners are reached.
    const std::size_t n = p.size();
    low_idx_.clear();
    high_idx_.clear();
    std::size_t low_bytes = 0, high_bytes = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double c = p.x[i][axis];
      if (low >= 0 && c < low_band) {
        low_idx_.push_back(i);
        low_bytes += ghost_size(p, i);
      }
      if (high >= 0 && c >= high_band) {
        high_idx_.push_back(i);
        high_bytes += ghost_size(p, i);
      }
    }
    // Sizes first (bytes, particles), packing while they travel.
    const std::array<std::int64_t, 2> send_low_meta{static_cast<std::int64_t>(low_bytes),
                                                    static_cast<std::int64_t>(low_idx_.size())};
    const std::array<std::int64_t, 2> send_high_meta{static_cast<std::int64_t>(high_bytes),
                                                     static_cast<std::int64_t>(high_idx_.size())};
    std::array<std::int64_t, 2> recv_low_meta{0, 0}, recv_high_meta{0, 0};
    post_faces(low, high, halo_tag(axis, 0), std::as_writable_bytes(std::span(recv_low_meta)),
               std::as_writable_bytes(std::span(recv_high_meta)),
               std::as_bytes(std::span(send_low_meta)), std::as_bytes(std::span(send_high_meta)));
    send_low_.resize(low_bytes);
    send_high_.resize(high_bytes);
    std::size_t offset = 0;
    for (const std::size_t i : low_idx_) offset += pack_ghost(p, i, send_low_.data() + offset);
    offset = 0;
    for (const std::size_t i : high_idx_) offset += pack_ghost(p, i, send_high_.data() + offset);
    wait_all();

    recv_low_.resize(static_cast<std::size_t>(recv_low_meta[0]));
    recv_high_.resize(static_cast<std::size_t>(recv_high_meta[0]));
    post_faces(low, high, halo_tag(axis, 1), recv_low_, recv_high_, send_low_, send_high_);
    const auto n_low = static_cast<std::size_t>(recv_low_meta[1]);
    const auto n_high = static_cast<std::size_t>(recv_high_meta[1]);
    const std::size_t first = p.append_ghosts(n_low + n_high);
    wait_all();
    unpack_all(p, first, n_low, recv_low_, kGhostFixedBytes + 1, unpack_ghost, "halo");
    unpack_all(p, first + n_low, n_high, recv_high_, kGhostFixedBytes + 1, unpack_ghost, "halo");
  }
}

}  // namespace grainflow
