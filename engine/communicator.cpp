#include "engine/communicator.hpp"

#include <chrono>

#include "engine/errors.hpp"

namespace grainflow::comm {

std::string broadcast(std::string text, int root, MPI_Comm comm) {
  auto n = static_cast<std::uint64_t>(text.size());
  MPI_Bcast(&n, 1, MPI_UINT64_T, root, comm);
  text.resize(n);
  MPI_Bcast(text.data(), static_cast<int>(n), MPI_CHAR, root, comm);
  return text;
}

int broadcast(int value, int root, MPI_Comm comm) {
  MPI_Bcast(&value, 1, MPI_INT, root, comm);
  return value;
}

double sum(double value, MPI_Comm comm) {
  MPI_Allreduce(MPI_IN_PLACE, &value, 1, MPI_DOUBLE, MPI_SUM, comm);
  return value;
}

std::int64_t sum(std::int64_t value, MPI_Comm comm) {
  MPI_Allreduce(MPI_IN_PLACE, &value, 1, MPI_INT64_T, MPI_SUM, comm);
  return value;
}

std::uint64_t sum(std::uint64_t value, MPI_Comm comm) {
  MPI_Allreduce(MPI_IN_PLACE, &value, 1, MPI_UINT64_T, MPI_SUM, comm);
  return value;
}

std::uint64_t exclusive_sum(std::uint64_t value, MPI_Comm comm) {
  // MPI_Exscan leaves rank 0's result undefined.
  std::uint64_t below = 0;
  MPI_Exscan(&value, &below, 1, MPI_UINT64_T, MPI_SUM, comm);
  return rank_of(comm) == 0 ? 0 : below;
}

bool any(bool flag, MPI_Comm comm) {
  int v = flag ? 1 : 0;
  MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_INT, MPI_MAX, comm);
  return v != 0;
}

double wall_time_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double seconds_since(double start_s) {
  return wall_time_s() - start_s;
}

Failure failure_of(const std::exception& e, const std::string& prefix) {
  const std::string what = *e.what() ? e.what() : "unknown error";
  if (dynamic_cast<const PeerFailure*>(&e)) return {kExitRunFailure, what, true};
  if (dynamic_cast<const InputError*>(&e)) return {kExitBadInput, what, false};
  if (dynamic_cast<const RunError*>(&e)) return {kExitRunFailure, what, false};
  return {kExitRunFailure, prefix + what, false};
}

Failure first_failure(const Failure& mine, MPI_Comm comm) {
  // Ranks with a message rank first, then peers; the lowest such rank wins.
  const int size = size_of(comm);
  const int rank = rank_of(comm);
  int key = !mine.failed() ? 2 * size : mine.peer ? size + rank : rank;
  MPI_Allreduce(MPI_IN_PLACE, &key, 1, MPI_INT, MPI_MIN, comm);
  if (key == 2 * size) return {};
  const int root = key < size ? key : key - size;
  int code = mine.exit_code;
  MPI_Bcast(&code, 1, MPI_INT, root, comm);
  return {code, broadcast(mine.message, root, comm), key >= size};
}

void rethrow(const Failure& f) {
  if (f.peer) throw PeerFailure(f.message.empty() ? "another rank failed" : f.message);
  if (f.exit_code == kExitBadInput) throw InputError(f.message);
  throw RunError(f.message);
}

void throw_together(const Failure& mine, MPI_Comm comm) {
  const Failure first = first_failure(mine, comm);
  if (first.failed()) rethrow(first);
}

}  // namespace grainflow::comm
