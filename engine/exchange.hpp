#pragma once
// Particle traffic between ranks: migration to owners and ghost halos, non-blocking
// point-to-point messages (MPI_Isend / MPI_Irecv).
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <mpi.h>

#include "engine/decomposition.hpp"
#include "engine/particle_store.hpp"
#include "engine/scratch_block.hpp"

namespace grainflow {

/// Point-to-point messages sent and their bytes.
struct MessageTally {
  std::int64_t messages = 0;
  std::int64_t bytes = 0;
};

/// What this rank has sent since the start, by kind: the measured input of the scaling model
/// (diagnostics.csv, docs/figures/speedup.py).
struct ExchangeTraffic {
  MessageTally migration, ghost_build, ghost_update;
  MessageTally total() const {
    return {migration.messages + ghost_build.messages + ghost_update.messages,
            migration.bytes + ghost_build.bytes + ghost_update.bytes};
  }
};

/// Owns the message buffers, reused from step to step, and the ghost lists: which locals and
/// ghosts went to which face neighbour at the last ghost build, and where their copies landed.
class Exchange {
 public:
  explicit Exchange(MPI_Comm comm);
  ~Exchange();
  Exchange(const Exchange&) = delete;
  Exchange& operator=(const Exchange&) = delete;

  /// Sends each local particle outside my box to the rank that owns it (however far away),
  /// with every field the table marks kMigrate and its whole contact history, and appends the
  /// particles other ranks send me as locals. Needs no ghosts. Collective. Returns the number
  /// sent.
  std::int64_t migrate(ParticleStore& p, const Decomposition& d);

  /// Appends as ghosts, in one block after the locals, copies of the other ranks' particles
  /// that lie within cutoff_m of my box (lo - cutoff_m <= x < hi + cutoff_m on every axis):
  /// exchanged face by face along x, then y, then z, with ghosts forwarded, so edge and corner
  /// neighbours are covered. Ghosts carry the kGhostBuild fields and their contact history with
  /// particles (the springs they own; wall springs stay with the owner). Remembers the lists
  /// for update_ghosts. Needs no ghosts beforehand; throws std::logic_error if a box is
  /// narrower than cutoff_m (forwarding would miss particles two boxes away). Collective.
  /// `idle`: storage the caller lends for the messages' buffers until the build returns (the
  /// neighbour list's, which holds nothing then); when too small, a block of huge pages.
  void build_ghosts(ParticleStore& p, const Decomposition& d, double cutoff_m,
                    std::span<std::byte> idle = {});

  /// Refreshes the kGhostUpdate fields (position, velocity, angular velocity) of the ghosts of
  /// the last build from their owners, into the same slots: the same face-by-face rounds,
  /// non-blocking messages to face neighbours only, no collective.
  void update_ghosts(ParticleStore& p);
  /// update_ghosts in two halves, so that work reading no ghost can run while the messages
  /// travel: start packs and posts the first round (the store may be read, and its non-ghost
  /// fields written, until finish: the messages land straight in the ghost slots); finish waits
  /// and runs the later rounds, each after the one whose ghosts it forwards. Every start must
  /// be finished, also when the work between them throws. The store's arrays must not have
  /// moved since the build (std::logic_error).
  void start_ghost_update(ParticleStore& p);
  void finish_ghost_update(ParticleStore& p);

  const ExchangeTraffic& traffic() const { return traffic_; }

 private:
  /// One axis of the ghost build: the indices sent down (low) and up (high), and the ghosts
  /// received from below and above, [first, first + n_low) then n_high more. An update's
  /// message from each side is received as recv_low_slots / recv_high_slots: the kGhostUpdate
  /// arrays' rows of those ghosts, in place (MPI_DATATYPE_NULL: no ghosts from that side).
  struct FaceRound {
    int axis = 0;
    int low = -1, high = -1;
    std::vector<std::uint32_t> send_low, send_high;
    std::size_t first = 0, n_low = 0, n_high = 0;
    MPI_Datatype recv_low_slots = MPI_DATATYPE_NULL, recv_high_slots = MPI_DATATYPE_NULL;
  };

  /// Posts receives from and sends to the face neighbours low and high (-1: none) without
  /// waiting; messages travelling up (to high) carry `tag`, travelling down `tag + 1`.
  void post_faces(int low, int high, int tag, std::span<std::byte> recv_low,
                  std::span<std::byte> recv_high, std::span<const std::byte> send_low,
                  std::span<const std::byte> send_high);
  void post_receive(void* buf, int count, MPI_Datatype type, int source, int tag);
  /// Posts the send and adds it to `tally`.
  void post_send(std::span<const std::byte> buf, int target, int tag, MessageTally& tally);
  void wait_all();
  void build_round(ParticleStore& p, FaceRound& round, const Box& box, double cutoff_m,
                   ScratchBlock& buffers);
  void post_update_round(const ParticleStore& p, const FaceRound& round);
  void describe_ghost_slots(ParticleStore& p);
  void free_rounds();

  MPI_Comm comm_;
  int rank_ = 0;
  int size_ = 1;
  std::vector<MPI_Request> requests_;
  ExchangeTraffic traffic_;

  // Migration: one buffer each way, grouped by rank; per rank (bytes, particles) pairs.
  std::vector<std::int64_t> send_meta_, recv_meta_;
  std::vector<std::size_t> send_offset_, recv_offset_, cursor_;
  std::vector<std::byte> send_, recv_;

  // Ghosts: the rounds of the last build, and the updates' send buffers (the build's are in a
  // ScratchBlock; the updates receive into the ghost slots).
  std::vector<FaceRound> rounds_;
  const void* ghost_arrays_at_build_ = nullptr;  // p.x.data(): the slots' types point into it
  bool update_in_flight_ = false;
  std::vector<std::byte> send_low_, send_high_;
};

}  // namespace grainflow
