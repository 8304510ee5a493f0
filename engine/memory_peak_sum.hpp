#pragma once
// The run's memory peak summed over ranks at one list build, reduced without making the ranks
// wait for each other at every build.
#include <mpi.h>

namespace grainflow {

/// Sums each build's recent anonymous memory peak over the ranks with a non-blocking reduction,
/// finished at the next build (or when asked), and keeps the largest sum. Every rank calls the
/// same methods at the same steps (the reductions are collective, in order).
class MemoryPeakSum {
 public:
  explicit MemoryPeakSum(MPI_Comm comm) : comm_(comm) {}
  ~MemoryPeakSum();
  MemoryPeakSum(const MemoryPeakSum&) = delete;
  MemoryPeakSum& operator=(const MemoryPeakSum&) = delete;

  /// Finishes the last reduction, then starts one of this rank's peak since the last sample.
  void start_sample();
  /// Collective: the largest sum so far, this moment included, bytes.
  double peak_bytes();

 private:
  void finish();
  MPI_Comm comm_;
  MPI_Request request_ = MPI_REQUEST_NULL;
  double mine_ = 0, total_ = 0;  // the reduction's buffers, in use while request_ is
  double peak_ = 0;
};

}  // namespace grainflow
