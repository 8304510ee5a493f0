// Checkpoints under mpirun: written and read back bit for bit on the same and on other rank
// counts (tests/engine/checkpoint_test_support.hpp holds the written states), and written
// atomically: a failed write leaves no temporary file and does not touch an existing
// checkpoint. Damaged, foreign and older files: checkpoint_refusal_test.cpp.
#include "checkpoint_test_support.hpp"

namespace grainflow {
namespace {

using namespace checkpoint_testing;

TEST(Checkpoint, RoundTripOnTheSameRanks) {
  TempDir dir;
  const fs::path file = dir / "same.h5";
  for (const std::uint64_t seed : {1, 2}) {
    write_random(file, seed, Layout{});
    Checks checks;
    expect_read_back(checks, file, world_size(), seed, Layout{}, MPI_COMM_WORLD);
    checks.expect(!fs::exists(file.string() + ".tmp"), [] { return std::string("temp left"); });
    checks.finish("same ranks, seed " + std::to_string(seed));
  }
}

TEST(Checkpoint, ReadOnOtherRankCounts) {
  TempDir dir;
  const fs::path file = dir / "other.h5";
  write_random(file, 3, Layout{});
  Checks checks;
  {
    MPI_Comm one = rank0_comm();
    if (one != MPI_COMM_NULL) {
      expect_read_back(checks, file, world_size(), 3, Layout{}, one);
      MPI_Comm_free(&one);
    }
    checks.finish("read on 1 rank");
  }
  {
    // Both halves read at the same time, each with its own communicator.
    MPI_Comm half = MPI_COMM_NULL;
    MPI_Comm_split(MPI_COMM_WORLD, world_rank() % 2, world_rank(), &half);
    expect_read_back(checks, file, world_size(), 3, Layout{}, half);
    MPI_Comm_free(&half);
    checks.finish("read on even/odd halves");
  }
  {
    // Written by one rank, read by all.
    const fs::path single = dir / "single.h5";
    MPI_Comm one = rank0_comm();
    if (one != MPI_COMM_NULL) {
      write_random(single, 4, Layout{}, one);
      MPI_Comm_free(&one);
    }
    expect_read_back(checks, single, 1, 4, Layout{}, MPI_COMM_WORLD);
    checks.finish("written on 1 rank, read on all");
  }
}

TEST(Checkpoint, NoParticlesAndNoSprings) {
  TempDir dir;
  Checks checks;
  const Layout nothing{.base = 0, .empty_rank = false, .springs = true};
  write_random(dir / "empty.h5", 5, nothing);
  expect_read_back(checks, dir / "empty.h5", world_size(), 5, nothing, MPI_COMM_WORLD);
  checks.finish("no particles");

  const Layout springless{.base = 7, .empty_rank = true, .springs = false};
  write_random(dir / "springless.h5", 6, springless);
  expect_read_back(checks, dir / "springless.h5", world_size(), 6, springless, MPI_COMM_WORLD);
  checks.finish("no springs");

  // More readers than particles: some readers get none.
  const Layout few{.base = 1, .empty_rank = false, .springs = true};
  MPI_Comm one = rank0_comm();
  if (one != MPI_COMM_NULL) {
    write_random(dir / "few.h5", 7, few, one);
    MPI_Comm_free(&one);
  }
  expect_read_back(checks, dir / "few.h5", 1, 7, few, MPI_COMM_WORLD);
  checks.finish("one particle");
}

TEST(Checkpoint, WallKeysSurvive) {
  TempDir dir;
  const fs::path file = dir / "walls.h5";
  write_random(file, 8, Layout{});
  ParticleStore store;
  read_checkpoint(file, store, MPI_COMM_WORLD);
  long walls = 0;
  for (std::size_t i = 0; i < store.n_local(); ++i)
    for (const PartnerKey key : store.history.partners(i)) walls += (key & kWallKeyBit) != 0;
  MPI_Allreduce(MPI_IN_PLACE, &walls, 1, MPI_LONG, MPI_SUM, MPI_COMM_WORLD);
  // The field-by-field comparison covers their bits; this makes sure there were some.
  EXPECT_GT(walls, 0);
}

// ---------------------------------------------------------------------------------------------
// Refusals.

/// Collective: writing to `file` throws RunError on every rank, naming the file.
void expect_write_fails(const fs::path& file, std::uint64_t seed) {
  Checks checks;
  std::string message;
  bool run_error = false;
  try {
    write_random(file, seed, Layout{});
    message = "no exception";
  } catch (const RunError& e) {
    run_error = true;
    message = e.what();
  } catch (const std::exception& e) {
    message = std::string("not a RunError: ") + e.what();
  }
  checks.expect(run_error, [&] { return message; });
  checks.expect(message.rfind(file.string() + ": ", 0) == 0,
                [&] { return "message does not start with the file name: " + message; });
  const std::string first = broadcast(message);
  checks.expect(message == first,
                [&] { return "rank 0 said \"" + first + "\", this: " + message; });
  checks.expect(!fs::exists(file.string() + ".tmp"), [] { return std::string("temp file left"); });
  checks.finish("writing " + file.string());
}

TEST(Checkpoint, FailedWritesLeaveNoTemporaryFile) {
  TempDir dir;
  expect_write_fails(dir / "no_such_dir" / "c.h5", 13);
  // The target is a directory: the temporary file is complete, but the rename must fail.
  if (world_rank() == 0) {
    fs::create_directory(dir / "taken.h5");
    std::ofstream(dir / "taken.h5" / "keep") << "x";
  }
  MPI_Barrier(MPI_COMM_WORLD);
  expect_write_fails(dir / "taken.h5", 13);
  EXPECT_TRUE(fs::exists(dir / "taken.h5" / "keep"));
}

TEST(Checkpoint, ReplacesAnExistingCheckpointOnlyWhenComplete) {
  TempDir dir;
  const fs::path file = dir / "latest.h5";
  write_random(file, 14, Layout{});
  // Block the temporary file's name (a non-empty directory): the second write cannot happen.
  const fs::path blocked = file.string() + ".tmp";
  if (world_rank() == 0) {
    fs::create_directory(blocked);
    std::ofstream(blocked / "keep") << "x";
  }
  MPI_Barrier(MPI_COMM_WORLD);
  {
    Checks checks;
    bool failed = false;
    try {
      write_random(file, 15, Layout{});
    } catch (const RunError&) {
      failed = true;
    }
    checks.expect(failed, [] { return std::string("write with a blocked temp did not fail"); });
    checks.expect(fs::exists(blocked / "keep"), [] { return std::string("blocker removed"); });
    checks.finish("blocked write");
  }
  Checks checks;
  expect_read_back(checks, file, world_size(), 14, Layout{}, MPI_COMM_WORLD);
  checks.finish("the old checkpoint after a failed write");
  MPI_Barrier(MPI_COMM_WORLD);
  if (world_rank() == 0) fs::remove_all(blocked);
  MPI_Barrier(MPI_COMM_WORLD);
  write_random(file, 15, Layout{});
  expect_read_back(checks, file, world_size(), 15, Layout{}, MPI_COMM_WORLD);
  checks.expect(!fs::exists(blocked), [] { return std::string("temp file left"); });
  checks.finish("the new checkpoint");
}

TEST(Checkpoint, RanksMustAgreeOnTheMetaData) {
  if (world_size() < 2) GTEST_SKIP() << "needs 2 ranks";
  TempDir dir;
  CheckpointMeta meta = test_meta(16);
  meta.step += world_rank();
  const ParticleStore s = random_store(world_rank(), world_size(), 16, Layout{});
  Checks checks;
  bool refused = false;
  try {
    write_checkpoint(dir / "disagree.h5", meta, s, MPI_COMM_WORLD);
  } catch (const std::logic_error&) {
    refused = true;
  }
  checks.expect(refused, [] { return std::string("different meta data were written"); });
  checks.finish("ranks disagree");
}

}  // namespace
}  // namespace grainflow
