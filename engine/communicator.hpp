#pragma once
// The project's comm layer: rank and size, string broadcast, sums, wall-clock time, and the one
// way every rank agrees on a failure: the first failing rank's failure wins, it is printed
// once, and every rank stops together with the same exit code.
#include <cstdint>
#include <exception>
#include <string>

#include <mpi.h>

namespace grainflow {

/// This process's rank in comm.
inline int rank_of(MPI_Comm comm) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  return rank;
}

/// The number of ranks in comm.
inline int size_of(MPI_Comm comm) {
  int size = 1;
  MPI_Comm_size(comm, &size);
  return size;
}

inline bool is_root(MPI_Comm comm) {
  return rank_of(comm) == 0;
}

namespace comm {

/// Collective: root's string on every rank.
std::string broadcast(std::string text, int root, MPI_Comm comm);
/// Collective: root's value on every rank.
int broadcast(int value, int root, MPI_Comm comm);

/// Collective sums over the ranks.
double sum(double value, MPI_Comm comm);
std::int64_t sum(std::int64_t value, MPI_Comm comm);
std::uint64_t sum(std::uint64_t value, MPI_Comm comm);
/// Collective: the sum of `value` over the ranks below this one (0 on rank 0).
std::uint64_t exclusive_sum(std::uint64_t value, MPI_Comm comm);
/// Collective: whether `flag` holds on any rank.
bool any(bool flag, MPI_Comm comm);

/// Wall-clock seconds since an arbitrary epoch (steady: differences are durations).
double wall_time_s();
/// Wall-clock seconds since `start_s`, a wall_time_s() reading.
double seconds_since(double start_s);

/// A failure on one rank, as the exit code it maps to (engine/errors.hpp) and its message.
/// exit_code 0 is no failure. A peer failure (a rank that stopped only because another failed,
/// PeerFailure) carries no message and never wins over one that does.
struct Failure {
  int exit_code = 0;
  std::string message;
  bool peer = false;

  bool failed() const { return exit_code != 0; }
};

/// This rank's failure for an exception: InputError is bad input (exit 2), PeerFailure a peer
/// failure, anything else a run failure (exit 1). `prefix` goes before a message that is not
/// already a RunError's or InputError's own (e.g. the step it happened at).
Failure failure_of(const std::exception& e, const std::string& prefix = {});

/// Runs `work` on this rank; the exception it throws, if any, as a Failure.
template <class F>
Failure attempt(F&& work, const std::string& prefix = {}) {
  try {
    work();
    return {};
  } catch (const std::exception& e) {
    return failure_of(e, prefix);
  }
}

/// Collective: the failure of the lowest rank that failed with a message (else of the lowest
/// peer failure), on every rank; no failure when no rank failed. One all-reduce, and a broadcast
/// of the message only when some rank failed.
Failure first_failure(const Failure& mine, MPI_Comm comm);

/// Throws a Failure: InputError for exit code 2, PeerFailure for a peer, RunError otherwise.
[[noreturn]] void rethrow(const Failure& f);

/// Collective: when any rank failed, throws the first failure (first_failure) on every rank, so
/// that every rank stops at the same point with the same message and exit code.
void throw_together(const Failure& mine, MPI_Comm comm);

/// Collective: runs `work` on every rank, then stops every rank together if any failed. MPI
/// collectives inside `work` must not be left half-done by a failure on one rank.
template <class F>
void collectively(MPI_Comm comm, F&& work, const std::string& prefix = {}) {
  throw_together(attempt(work, prefix), comm);
}

}  // namespace comm
}  // namespace grainflow
