#pragma once
// Checks for MPI tests that every rank passes or fails together.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "engine/communicator.hpp"

namespace grainflow::testing {

/// Only rank 0's GoogleTest printer is active, and an ASSERT on one rank would leave the others
/// waiting in a collective: failures are collected per rank, printed to stderr by the rank that
/// saw them, and summed over MPI_COMM_WORLD, so every rank passes or fails each check together.
class Checks {
 public:
  template <class Describe>
  void expect(bool ok, Describe&& describe) {
    if (ok) return;
    if (failures_ < 8) messages_.push_back(describe());
    ++failures_;
  }
  /// Collective over MPI_COMM_WORLD.
  void finish(const std::string& context) {
    for (const auto& m : messages_)
      std::fprintf(stderr, "[rank %d] %s: %s\n", rank_of(MPI_COMM_WORLD), context.c_str(),
                   m.c_str());
    std::int64_t total = failures_;
    MPI_Allreduce(MPI_IN_PLACE, &total, 1, MPI_INT64_T, MPI_SUM, MPI_COMM_WORLD);
    EXPECT_EQ(total, 0) << context << " (failures summed over ranks; details on stderr)";
    messages_.clear();
    failures_ = 0;
  }

 private:
  std::vector<std::string> messages_;
  std::int64_t failures_ = 0;
};

}  // namespace grainflow::testing
