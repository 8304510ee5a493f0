#include "engine/exchange.hpp"

#include <algorithm>
#include <array>
#include <climits>
#include <cstring>
#include <stdexcept>
#include <string>

#include "engine/errors.hpp"
#include "engine/memory_usage.hpp"
#include "engine/particle_fields.hpp"

namespace grainflow {

namespace {

static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 must be three packed doubles");

// Tags: one for migration, then four per axis for the ghost build (sizes and data, each up
// and down), then two per axis for the ghost update.
constexpr int kTagMigrate = 0x4700;
constexpr int kTagHaloBase = 0x4710;
constexpr int kTagUpdateBase = 0x4730;
constexpr int halo_tag(int axis, int purpose) {
  return kTagHaloBase + 4 * axis + 2 * purpose;
}

template <class T>
std::byte* put(std::byte* out, const T& value) {
  std::memcpy(static_cast<void*>(out), static_cast<const void*>(&value), sizeof(T));
  return out + sizeof(T);
}
template <class T>
const std::byte* get(const std::byte* in, T& value) {
  std::memcpy(static_cast<void*>(&value), static_cast<const void*>(in), sizeof(T));
  return in + sizeof(T);
}

// Particle i's fields of one kind of traffic, in table order (engine/particle_fields).
std::byte* put_fields(const ParticleStore& p, std::size_t i, unsigned traffic, std::byte* o) {
  for_each_stored(p, traffic, [&](const auto&, const auto& array) { o = put(o, array[i]); });
  return o;
}
const std::byte* get_fields(ParticleStore& p, std::size_t i, unsigned traffic, const std::byte* c) {
  for_each_stored(p, traffic, [&](const auto&, auto& array) { c = get(c, array[i]); });
  return c;
}

std::size_t fixed_bytes(const ParticleStore& p, unsigned traffic) {
  return field_bytes(traffic, p);
}

// A migrant carries its whole history; a ghost only the springs it owns with particles.
std::size_t migrant_size(const ParticleStore& p, std::size_t i) {
  return fixed_bytes(p, kMigrate) + p.history.packed_size(i, false);
}
std::size_t ghost_size(const ParticleStore& p, std::size_t i) {
  return fixed_bytes(p, kGhostBuild) + p.history.packed_size(i, true);
}

std::size_t pack_migrant(const ParticleStore& p, std::size_t i, std::byte* out) {
  std::byte* o = put_fields(p, i, kMigrate, out);
  o += p.history.pack(i, o, false);
  return static_cast<std::size_t>(o - out);
}
std::size_t unpack_migrant(ParticleStore& p, std::size_t i, const std::byte* in) {
  const std::byte* c = get_fields(p, i, kMigrate, in);
  c += p.history.unpack(i, c);
  return static_cast<std::size_t>(c - in);
}
std::size_t pack_ghost(const ParticleStore& p, std::size_t i, std::byte* out) {
  std::byte* o = put_fields(p, i, kGhostBuild, out);
  o += p.history.pack(i, o, true);
  return static_cast<std::size_t>(o - out);
}
std::size_t unpack_ghost(ParticleStore& p, std::size_t i, const std::byte* in) {
  const std::byte* c = get_fields(p, i, kGhostBuild, in);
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

void release_if_large(std::vector<std::byte>& buffer) {
  constexpr std::size_t kKeptBytes = std::size_t{1} << 20;
  if (buffer.capacity() > kKeptBytes) std::vector<std::byte>().swap(buffer);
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

Exchange::~Exchange() {
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (!finalized) free_rounds();
}

void Exchange::free_rounds() {
  for (FaceRound& round : rounds_)
    for (MPI_Datatype* t : {&round.recv_low_slots, &round.recv_high_slots})
      if (*t != MPI_DATATYPE_NULL) MPI_Type_free(t);
  rounds_.clear();
}

namespace {
// Ghost slots [first, first + n) as one datatype over absolute addresses: each kGhostUpdate
// array's rows of them, in table order, which is how post_update_round packs them.
MPI_Datatype ghost_slots(ParticleStore& p, std::size_t first, std::size_t n) {
  if (n == 0) return MPI_DATATYPE_NULL;
  std::vector<int> lengths;
  std::vector<MPI_Aint> addresses;
  for_each_stored(p, kGhostUpdate, [&](const auto&, auto& array) {
    MPI_Aint address = 0;
    MPI_Get_address(array.data() + first, &address);
    addresses.push_back(address);
    lengths.push_back(message_count(n * sizeof(array[first])));
  });
  MPI_Datatype type = MPI_DATATYPE_NULL;
  MPI_Type_create_hindexed(static_cast<int>(lengths.size()), lengths.data(), addresses.data(),
                           MPI_BYTE, &type);
  MPI_Type_commit(&type);
  return type;
}
}  // namespace

void Exchange::describe_ghost_slots(ParticleStore& p) {
  // After the last round: appending a round's ghosts may move the arrays.
  for (FaceRound& round : rounds_) {
    round.recv_low_slots = ghost_slots(p, round.first, round.n_low);
    round.recv_high_slots = ghost_slots(p, round.first + round.n_low, round.n_high);
  }
  ghost_arrays_at_build_ = p.x.data();
}

void Exchange::post_faces(int low, int high, int tag, std::span<std::byte> recv_low,
                          std::span<std::byte> recv_high, std::span<const std::byte> send_low,
                          std::span<const std::byte> send_high) {
  // Receives first, so that messages land in place rather than in MPI's unexpected queue.
  const auto irecv = [&](std::span<std::byte> buf, int source, int t) {
    post_receive(buf.data(), message_count(buf.size()), MPI_BYTE, source, t);
  };
  if (low >= 0) irecv(recv_low, low, tag);
  if (high >= 0) irecv(recv_high, high, tag + 1);
  if (low >= 0) post_send(send_low, low, tag + 1, traffic_.ghost_build);
  if (high >= 0) post_send(send_high, high, tag, traffic_.ghost_build);
}

void Exchange::post_receive(void* buf, int count, MPI_Datatype type, int source, int tag) {
  MPI_Request& r = requests_.emplace_back();
  MPI_Irecv(buf, count, type, source, tag, comm_, &r);
}

void Exchange::post_send(std::span<const std::byte> buf, int target, int tag, MessageTally& tally) {
  ++tally.messages;
  tally.bytes += static_cast<std::int64_t>(buf.size());
  MPI_Request& r = requests_.emplace_back();
  MPI_Isend(buf.data(), message_count(buf.size()), MPI_BYTE, target, tag, comm_, &r);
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
  // Per-particle scratch, not held between builds (5 B a particle).
  std::vector<std::uint8_t> keep = faulted_in_vector<std::uint8_t>(n);
  std::vector<int> dest = faulted_in_vector<int>(n);
  send_meta_.assign(2 * ranks, 0);
  recv_meta_.assign(2 * ranks, 0);
  std::int64_t sent = 0;
  const Box& box = d.my_box();
  for (std::size_t i = 0; i < n; ++i) {
    // Nearly everyone stays: the box test is cheaper than the search among the planes.
    const int r = box.contains(p.x[i]) ? rank_ : d.owner_of(p.x[i]);
    dest[i] = r;
    keep[i] = r == rank_;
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
    if (!keep[i]) cursor_[dest[i]] += pack_migrant(p, i, send_.data() + cursor_[dest[i]]);

  for (std::size_t r = 0; r < ranks; ++r) {
    const std::size_t bytes = recv_offset_[r + 1] - recv_offset_[r];
    if (bytes == 0) continue;
    post_receive(recv_.data() + recv_offset_[r], message_count(bytes), MPI_BYTE,
                 static_cast<int>(r), kTagMigrate);
  }
  for (std::size_t r = 0; r < ranks; ++r) {
    const std::size_t bytes = send_offset_[r + 1] - send_offset_[r];
    if (bytes == 0) continue;
    post_send(std::span(send_.data() + send_offset_[r], bytes), static_cast<int>(r), kTagMigrate,
              traffic_.migration);
  }
  // The departed are already packed: compact while the messages travel.
  p.remove_locals(keep);
  const std::size_t first = p.append_locals(arriving);
  wait_all();
  // recv_ is ordered by source rank, so the arrivals' order does not depend on timing.
  unpack_all(p, first, arriving, recv_, fixed_bytes(p, kMigrate) + 1, unpack_migrant, "migration");
  // A one-off large migration (the start, moved planes) must not hold its buffers for the rest
  // of the run; the few migrants of a list build fit the small ones kept.
  release_if_large(send_);
  release_if_large(recv_);
  return sent;
}

void Exchange::build_ghosts(ParticleStore& p, const Decomposition& d, double cutoff_m,
                            std::span<std::byte> idle) {
  if (p.n_ghost() != 0) throw std::logic_error("Exchange::build_ghosts with ghosts present");
  if (d.rank_count() != size_ || d.rank() != rank_)
    throw std::logic_error("Exchange::build_ghosts: decomposition does not match the communicator");
  // Forwarding face by face reaches one box further only: a narrower box would hide particles
  // two boxes away. The planes are shared, so every rank throws here alike, before any message.
  if (!d.boxes_at_least(cutoff_m))
    throw std::logic_error("Exchange::build_ghosts: a box is narrower than the cutoff");
  free_rounds();
  ScratchBlock buffers(idle);
  for (int axis = 0; axis < 3; ++axis) {
    if (d.grid()[axis] == 1) continue;
    FaceRound& round = rounds_.emplace_back();
    round.axis = axis;
    round.low = d.neighbour(axis, 0);
    round.high = d.neighbour(axis, 1);
    build_round(p, round, d.my_box(), cutoff_m, buffers);
  }
  describe_ghost_slots(p);
  // The updates' send buffers are kept from build to build: made anew, they would fault in
  // page by page at each build's first update (a tenth of a 2-rank 20k window's faults). One
  // far larger than the new ghosts need goes.
  std::size_t low = 0, high = 0;
  for (const FaceRound& round : rounds_) {
    low = std::max(low, round.send_low.size());
    high = std::max(high, round.send_high.size());
  }
  const std::size_t row = fixed_bytes(p, kGhostUpdate);
  if (send_low_.capacity() > 2 * low * row + 4096) std::vector<std::byte>().swap(send_low_);
  if (send_high_.capacity() > 2 * high * row + 4096) std::vector<std::byte>().swap(send_high_);
}

void Exchange::build_round(ParticleStore& p, FaceRound& round, const Box& box, double cutoff_m,
                           ScratchBlock& buffers) {
  const int axis = round.axis, low = round.low, high = round.high;
  const double low_band = box.lo[axis] + cutoff_m;
  const double high_band = box.hi[axis] - cutoff_m;
  // Ghosts of earlier axes are forwarded too: that is how edges and corners are reached.
  const std::size_t n = p.size();
  std::size_t low_bytes = 0, high_bytes = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double c = p.x[i][axis];
    if (low >= 0 && c < low_band) {
      round.send_low.push_back(static_cast<std::uint32_t>(i));
      low_bytes += ghost_size(p, i);
    }
    if (high >= 0 && c >= high_band) {
      round.send_high.push_back(static_cast<std::uint32_t>(i));
      high_bytes += ghost_size(p, i);
    }
  }
  // Sizes first (bytes, particles), so that all four buffers are carved at once.
  const std::array<std::int64_t, 2> send_low_meta{static_cast<std::int64_t>(low_bytes),
                                                  static_cast<std::int64_t>(round.send_low.size())};
  const std::array<std::int64_t, 2> send_high_meta{
      static_cast<std::int64_t>(high_bytes), static_cast<std::int64_t>(round.send_high.size())};
  std::array<std::int64_t, 2> recv_low_meta{0, 0}, recv_high_meta{0, 0};
  post_faces(low, high, halo_tag(axis, 0), std::as_writable_bytes(std::span(recv_low_meta)),
             std::as_writable_bytes(std::span(recv_high_meta)),
             std::as_bytes(std::span(send_low_meta)), std::as_bytes(std::span(send_high_meta)));
  wait_all();

  const auto [send_low, send_high, recv_low, recv_high] =
      buffers.carve<4>({low_bytes, high_bytes, static_cast<std::size_t>(recv_low_meta[0]),
                        static_cast<std::size_t>(recv_high_meta[0])});
  std::size_t offset = 0;
  for (const std::uint32_t i : round.send_low) offset += pack_ghost(p, i, send_low.data() + offset);
  offset = 0;
  for (const std::uint32_t i : round.send_high)
    offset += pack_ghost(p, i, send_high.data() + offset);
  post_faces(low, high, halo_tag(axis, 1), recv_low, recv_high, send_low, send_high);
  round.n_low = static_cast<std::size_t>(recv_low_meta[1]);
  round.n_high = static_cast<std::size_t>(recv_high_meta[1]);
  round.first = p.append_ghosts(round.n_low + round.n_high);
  wait_all();
  const std::size_t min_record = fixed_bytes(p, kGhostBuild) + 1;
  unpack_all(p, round.first, round.n_low, recv_low, min_record, unpack_ghost, "halo");
  unpack_all(p, round.first + round.n_low, round.n_high, recv_high, min_record, unpack_ghost,
             "halo");
}

void Exchange::update_ghosts(ParticleStore& p) {
  start_ghost_update(p);
  finish_ghost_update(p);
}

void Exchange::start_ghost_update(ParticleStore& p) {
  if (update_in_flight_) throw std::logic_error("Exchange: a ghost update is already in flight");
  if (rounds_.empty()) return;
  if (p.x.data() != ghost_arrays_at_build_)
    throw std::logic_error("Exchange: the store's arrays moved since the ghost build");
  post_update_round(p, rounds_.front());
  update_in_flight_ = true;
}

void Exchange::finish_ghost_update(ParticleStore& p) {
  if (rounds_.empty()) return;
  if (!update_in_flight_) throw std::logic_error("Exchange: no ghost update in flight");
  update_in_flight_ = false;
  // Ghosts of a round are forwarded by the next: each round must be in before the next packs.
  for (std::size_t r = 0; r < rounds_.size(); ++r) {
    if (r > 0) post_update_round(p, rounds_[r]);
    wait_all();
  }
}

void Exchange::post_update_round(const ParticleStore& p, const FaceRound& round) {
  // Field by field, as the receiver's ghost_slots type lays the bytes out.
  const auto pack = [&](const std::vector<std::uint32_t>& sent, std::vector<std::byte>& out) {
    out.resize(sent.size() * fixed_bytes(p, kGhostUpdate));
    std::byte* o = out.data();
    for_each_stored(p, kGhostUpdate, [&](const auto&, const auto& array) {
      for (const std::uint32_t i : sent) o = put(o, array[i]);
    });
  };
  pack(round.send_low, send_low_);
  pack(round.send_high, send_high_);
  const int tag = kTagUpdateBase + 2 * round.axis;
  const auto irecv = [&](MPI_Datatype slots, int source, int t) {
    if (slots == MPI_DATATYPE_NULL)
      post_receive(nullptr, 0, MPI_BYTE, source, t);  // no ghosts from that side
    else
      post_receive(MPI_BOTTOM, 1, slots, source, t);
  };
  if (round.low >= 0) irecv(round.recv_low_slots, round.low, tag);
  if (round.high >= 0) irecv(round.recv_high_slots, round.high, tag + 1);
  if (round.low >= 0) post_send(send_low_, round.low, tag + 1, traffic_.ghost_update);
  if (round.high >= 0) post_send(send_high_, round.high, tag, traffic_.ghost_update);
}

}  // namespace grainflow
