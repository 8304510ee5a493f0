#include "engine/memory_peak_sum.hpp"

#include <algorithm>

#include "engine/memory_usage.hpp"

namespace grainflow {

MemoryPeakSum::~MemoryPeakSum() {
  // A run that failed after a build left its reduction open on every rank alike.
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (!finalized) finish();
}

void MemoryPeakSum::finish() {
  if (request_ == MPI_REQUEST_NULL) return;
  MPI_Wait(&request_, MPI_STATUS_IGNORE);
  peak_ = std::max(peak_, total_);
}

void MemoryPeakSum::start_sample() {
  finish();
  // Each rank's memory peaks at its builds, which are at the same steps on every rank.
  mine_ = static_cast<double>(take_recent_peak_anonymous_bytes());
  MPI_Iallreduce(&mine_, &total_, 1, MPI_DOUBLE, MPI_SUM, comm_, &request_);
}

double MemoryPeakSum::peak_bytes() {
  start_sample();
  finish();
  return peak_;
}

}  // namespace grainflow
