#pragma once
// Rank and size of an MPI communicator, as values.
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

}  // namespace grainflow
