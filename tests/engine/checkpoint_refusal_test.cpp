// Checkpoints under mpirun that must be refused, with InputError naming the file and the same
// message on every rank, leaving the store empty: missing, foreign, truncated and damaged files
// (a flipped bit in any dataset), inconsistent datasets, another version. And older files that
// must still be read: format version 1, reproducible runs' files with order keys, and files
// without the run's radius (before version 5), which restart sized by their case.
#include <limits>
#include <string>

#include "checkpoint_test_support.hpp"
#include "engine/simulation.hpp"

namespace grainflow {
namespace {

using namespace checkpoint_testing;

TEST(Checkpoint, RefusesMissingEmptyForeignAndTruncatedFiles) {
  TempDir dir;
  const fs::path good = dir / "good.h5";
  write_random(good, 9, Layout{});

  expect_refused(dir / "missing.h5", "cannot open: no such file");
  expect_refused(dir.operator/(""), "cannot open: not a regular file");

  if (world_rank() == 0) {
    std::ofstream(dir / "empty.h5").flush();
    std::ofstream(dir / "text.h5") << "step = 12\nthis is not a checkpoint\n";
    const hid_t f =
        H5Fcreate((dir / "foreign.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hsize_t n = 4;
    const hid_t space = H5Screate_simple(1, &n, nullptr);
    H5Dclose(H5Dcreate2(f, "data", H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    H5Sclose(space);
    H5Fclose(f);
    std::vector<char> bytes = slurp(good);
    bytes.resize(bytes.size() / 2);
    spill(dir / "half.h5", bytes);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  expect_refused(dir / "empty.h5", "not a grainflow checkpoint (empty file)");
  expect_refused(dir / "text.h5", "not a grainflow checkpoint (not an HDF5 file)");
  expect_refused(dir / "foreign.h5", "not a grainflow checkpoint");
  expect_refused(dir / "half.h5", "truncated or damaged");
}

TEST(Checkpoint, RefusesAFlippedBitInAnyDataset) {
  TempDir dir;
  const fs::path good = dir / "good.h5";
  const Layout layout{.base = 60, .empty_rank = true, .springs = true};
  write_random(good, 10, layout);
  // Values that occur once in the file: random doubles and the stored (64-bit) keys of writer
  // rank 0.
  const ParticleStore s = random_store(0, world_size(), 10, layout);
  std::size_t with_contacts = 2;
  while (s.history.count(with_contacts) == 0 ||
         (s.history.partners(with_contacts)[0] & kWallKeyBit))
    ++with_contacts;
  Checks checks;
  const auto check = [&](const char* what, bool unique) {
    checks.expect(unique, [&] { return std::string(what) + ": value not unique in the file"; });
    checks.finish(std::string("flipped bit in ") + what);
    expect_refused(dir / (std::string(what) + ".h5"), "truncated or damaged");
  };
  check("id", flip_in_value(good, dir / "id.h5", s.id[3]));
  check("radius", flip_in_value(good, dir / "radius.h5", s.radius[3]));
  check("layer", flip_in_value(good, dir / "layer.h5", s.layer[6]));
  check("x", flip_in_value(good, dir / "x.h5", s.x[7].y()));
  check("a", flip_in_value(good, dir / "a.h5", s.a[8].z()));
  check("x5", flip_in_value(good, dir / "x5.h5", s.x5[9].x()));
  check("w", flip_in_value(good, dir / "w.h5", s.w[10].z()));
  check("w5", flip_in_value(good, dir / "w5.h5", s.w5[11].y()));
  check("partner",
        flip_in_value(good, dir / "partner.h5", stored_key(s.history.partners(with_contacts)[0])));
  check("spring", flip_in_value(good, dir / "spring.h5", s.history.springs(with_contacts)[0].x()));
  check("step_attribute", flip_in_value(good, dir / "step_attribute.h5", test_meta(10).step));

  // In the middle of the positions' bytes (found by HDF5, not guessed: the layout of the file
  // moves with its datasets), and the file's end.
  if (world_rank() == 0) {
    const hid_t f = H5Fopen(good.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    const hid_t x = H5Dopen2(f, "particles/x", H5P_DEFAULT);
    ASSERT_GE(x, 0);
    const haddr_t x_offset = H5Dget_offset(x);
    const hsize_t x_bytes = H5Dget_storage_size(x);
    H5Dclose(x);
    H5Fclose(f);
    ASSERT_NE(x_offset, HADDR_UNDEF);
    ASSERT_GT(x_bytes, 0u);
    std::vector<char> bytes = slurp(good);
    bytes[static_cast<std::size_t>(x_offset + x_bytes / 2)] ^= 0x01;
    spill(dir / "middle.h5", bytes);
    bytes = slurp(good);
    bytes[bytes.size() - 3] ^= 0x01;
    spill(dir / "last.h5", bytes);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  expect_refused(dir / "middle.h5", "truncated or damaged");
  expect_refused(dir / "last.h5", "truncated or damaged");
}

TEST(Checkpoint, RefusesAnotherVersion) {
  TempDir dir;
  const fs::path good = dir / "good.h5";
  write_random(good, 11, Layout{});
  const int next = kCheckpointVersion + 1;
  edit_copy(good, dir / "next.h5",
            [next](hid_t f) { rewrite_attribute(f, "version", H5T_NATIVE_INT, next); });
  expect_refused(dir / "next.h5", "checkpoint version " + std::to_string(next) +
                                      ", this grainflow reads versions 1 to " +
                                      std::to_string(kCheckpointVersion));
}

// A file of format version 1, written before checkpoints recorded the contact model and while
// they stored mass and inertia (its checksum covers them: read back only if the derived ones
// are the stored ones to the bit), still restarts: as the tangential "history" model with the wall
// pair at the mean of the materials, which is what the engine then ran, without rolling resistance;
// its own case is compatible, another tangential model or rolling resistance is refused.
TEST(Checkpoint, ReadsVersion1AsHistoryWithTheMeanWallPair) {
  const fs::path file = fs::path(GRAINFLOW_TEST_DATA) / "checkpoints" / "version1.h5";
  ParticleStore s;
  const CheckpointMeta meta = read_checkpoint(file, s, MPI_COMM_WORLD);
  EXPECT_EQ(meta.version, 1);
  EXPECT_EQ(meta.particle_count, 60);
  EXPECT_EQ(meta.parameters.tangential, TangentialModel::kHistory);
  EXPECT_DOUBLE_EQ(meta.parameters.wall_pair_restitution, 0.7);
  EXPECT_DOUBLE_EQ(meta.parameters.wall_pair_friction, 0.4);
  EXPECT_EQ(meta.parameters.rolling, RollingModel::kNone);
  EXPECT_EQ(s.history.width(), 1);
  EXPECT_EQ(s.density_kg_m3(), meta.parameters.particle_material.density_kg_m3);
  std::int64_t n = static_cast<std::int64_t>(s.n_local());
  MPI_Allreduce(MPI_IN_PLACE, &n, 1, MPI_INT64_T, MPI_SUM, MPI_COMM_WORLD);
  EXPECT_EQ(n, 60);
  for (std::size_t i = 0; i < s.n_local(); ++i) {
    EXPECT_TRUE(s.x[i].allFinite() && s.x[i].z() > 0 && s.x[i].z() < 0.11) << s.id[i];
  }
  CaseConfig config =
      read_case_file(fs::path(GRAINFLOW_TEST_DATA) / "checkpoints" / "version1_case.toml");
  EXPECT_NO_THROW(require_compatible(file, meta, config));
  CaseConfig rolling = config;
  rolling.contacts.rolling = RollingModel::kEpsd2;
  rolling.contacts.rolling_friction = 0.1;
  EXPECT_THROW(require_compatible(file, meta, rolling), InputError);
  config.contacts.tangential = TangentialModel::kMindlinForce;
  EXPECT_THROW(require_compatible(file, meta, config), InputError);
}

// A reproducible run's file from before its pair sums were exact holds particles/order_key: it
// still restarts, its keys checked by the checksum (without them the file is refused) and
// dropped.
TEST(Checkpoint, ReadsAndDropsTheOrderKeysOfOlderReproducibleRuns) {
  const fs::path file = fs::path(GRAINFLOW_TEST_DATA) / "checkpoints" / "order_keys.h5";
  ParticleStore s;
  const CheckpointMeta meta = read_checkpoint(file, s, MPI_COMM_WORLD);
  EXPECT_EQ(meta.particle_count, 60);
  std::int64_t n = static_cast<std::int64_t>(s.n_local());
  MPI_Allreduce(MPI_IN_PLACE, &n, 1, MPI_INT64_T, MPI_SUM, MPI_COMM_WORLD);
  EXPECT_EQ(n, 60);
  EXPECT_NO_THROW(require_compatible(
      file, meta,
      read_case_file(fs::path(GRAINFLOW_TEST_DATA) / "checkpoints" / "order_keys_case.toml")));
  TempDir dir;
  edit_copy(file, dir / "no_keys.h5",
            [](hid_t f) { ASSERT_GE(H5Ldelete(f, "particles/order_key", H5P_DEFAULT), 0); });
  expect_refused(dir / "no_keys.h5", "checksum mismatch");
}

// Files before version 5 do not record the radius their run was sized for: a restart from one
// sizes its contact grid from the case, as the run that wrote it did, and runs on.
TEST(Checkpoint, RestartsAFileWithoutItsRadiusAsSizedByTheCase) {
  const fs::path dir = fs::path(GRAINFLOW_TEST_DATA) / "checkpoints";
  const CaseConfig c = read_case_file(dir / "order_keys_case.toml");
  ParticleStore s;
  const CheckpointMeta meta = read_checkpoint(dir / "order_keys.h5", s, MPI_COMM_WORLD);
  EXPECT_EQ(meta.version, 4);
  EXPECT_FALSE(meta.max_radius_m.has_value());
  Simulation sim(c, std::move(s), SavedRun{meta.step, meta.max_radius_m}, MPI_COMM_WORLD);
  EXPECT_EQ(sim.view().max_radius_m, 0.5 * c.particles.diameter_max_m);
  for (int k = 0; k < 20; ++k) sim.step();
  EXPECT_EQ(sim.step_count(), meta.step + 20);
  EXPECT_EQ(sim.particle_count(), 60);
}

TEST(Checkpoint, RefusesInconsistentDatasets) {
  TempDir dir;
  const fs::path good = dir / "good.h5";
  write_random(good, 12, Layout{});
  edit_copy(good, dir / "short_radius.h5", [](hid_t f) {
    replace_dataset(f, "particles/radius", H5T_IEEE_F64LE, rows_of(f, "particles/id") - 1, 1);
  });
  expect_refused(dir / "short_radius.h5", "particles/radius has shape");
  edit_copy(good, dir / "long_x.h5", [](hid_t f) {
    replace_dataset(f, "particles/x", H5T_IEEE_F64LE, rows_of(f, "particles/id") + 1, 3);
  });
  expect_refused(dir / "long_x.h5", "particles/x has shape");
  edit_copy(good, dir / "float_layer.h5", [](hid_t f) {
    replace_dataset(f, "particles/layer", H5T_IEEE_F64LE, rows_of(f, "particles/id"), 1);
  });
  expect_refused(dir / "float_layer.h5", "particles/layer is not int32");
  edit_copy(good, dir / "short_spring.h5", [](hid_t f) {
    replace_dataset(f, "contacts/spring", H5T_IEEE_F64LE, rows_of(f, "contacts/partner") - 1, 3);
  });
  expect_refused(dir / "short_spring.h5", "contacts/spring has shape");
  edit_copy(good, dir / "no_spring.h5",
            [](hid_t f) { ASSERT_GE(H5Ldelete(f, "contacts/spring", H5P_DEFAULT), 0); });
  expect_refused(dir / "no_spring.h5", "no dataset contacts/spring");
  edit_copy(good, dir / "no_step.h5", [](hid_t f) { ASSERT_GE(H5Adelete(f, "step"), 0); });
  expect_refused(dir / "no_step.h5", "no attribute 'step'");
  // Datasets declared far larger than the file (never written: a read would return fill
  // values), with a particle_count to match: refused before anything is allocated for them.
  edit_copy(good, dir / "declared_only.h5", [](hid_t f) {
    constexpr hsize_t kRows = 1'000'000'000'000;
    replace_dataset(f, "particles/id", H5T_STD_U64LE, kRows, 1);
    rewrite_attribute(f, "particle_count", H5T_NATIVE_LLONG, static_cast<long long>(kRows));
  });
  expect_refused(dir / "declared_only.h5", "particles/id stores 0 bytes");
  // One more contact counted than there are springs.
  edit_copy(good, dir / "count.h5", [](hid_t f) {
    const hid_t d = H5Dopen2(f, "contacts/count", H5P_DEFAULT);
    std::vector<std::uint8_t> counts(rows_of(f, "contacts/count"));
    H5Dread(d, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, counts.data());
    counts[0] += 1;  // particle 0 has no contacts (random_store)
    H5Dwrite(d, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, counts.data());
    H5Dclose(d);
  });
  expect_refused(dir / "count.h5", "contact counts add up to");
  // A particle_count attribute that disagrees with the datasets.
  edit_copy(good, dir / "particle_count.h5",
            [](hid_t f) { rewrite_attribute(f, "particle_count", H5T_NATIVE_LLONG, 3LL); });
  expect_refused(dir / "particle_count.h5", "particle_count");
  // The radius the run was sized for must be there, and a radius.
  edit_copy(good, dir / "no_radius.h5",
            [](hid_t f) { ASSERT_GE(H5Adelete(f, "max_radius_m"), 0); });
  expect_refused(dir / "no_radius.h5", "no attribute 'max_radius_m'");
  for (const double bad : {0.0, -1.0e-3, std::numeric_limits<double>::quiet_NaN(),
                           std::numeric_limits<double>::infinity()}) {
    edit_copy(good, dir / "bad_radius.h5",
              [bad](hid_t f) { rewrite_attribute(f, "max_radius_m", H5T_NATIVE_DOUBLE, bad); });
    expect_refused(dir / "bad_radius.h5", "attribute 'max_radius_m' is");
  }
  // Attributes rewritten through HDF5 (so its own metadata checksums hold): ours must notice.
  edit_copy(good, dir / "time.h5",
            [](hid_t f) { rewrite_attribute(f, "time_s", H5T_NATIVE_DOUBLE, 0.5); });
  expect_refused(dir / "time.h5", "checksum mismatch");
  edit_copy(good, dir / "friction.h5",
            [](hid_t f) { rewrite_attribute(f, "wall_friction", H5T_NATIVE_DOUBLE, 0.5); });
  expect_refused(dir / "friction.h5", "checksum mismatch");
}

// ---------------------------------------------------------------------------------------------
// Atomic writes.

}  // namespace
}  // namespace grainflow
