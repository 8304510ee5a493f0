// Chung & Ooi (2011, Granular Matter 13:643-656) Test 5: pairs of identical spheres collide at a
// relative normal velocity of 5 m/s and relative tangential velocities of 0.5-20 m/s. The
// fixtures chung_ooi_test5_MODEL_run have run `grainflow run
// tests/data/validation_cases/chung_ooi_test5_MODEL.toml`; this reads each run's final
// checkpoint and compares the first sphere of every pair with LAMMPS run side by side with the
// same law and tangential model (tests/data/lammps_reference/test5_lammps.csv, made by
// make_reference.sh there). The line of centres turns while the spheres slide past each other
// (up to 0.03 rad at 20 m/s), so rigid-body theory with a fixed normal is no reference here.
// The second sphere of each pair must mirror the first (momentum, and the pair's symmetry).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <mpi.h>

#include "engine/checkpoint.hpp"
#include "engine/lammps_data.hpp"
#include "engine/particle_store.hpp"
#include "support/csv_file.hpp"
#include "support/env_path.hpp"

namespace grainflow {
namespace {

namespace fs = std::filesystem;

struct Rebound {
  Vec3 v = Vec3::Zero();
  double w_y = 0;
};

// Tolerances by regime, as in Test 6 (chung_ooi_test6_test.cpp names the conventions that
// differ; for a pair grainflow's lever arm is R - d/2 for velocity and torque, LAMMPS' R for the
// velocity). Where the pair slides throughout (relative v_t >= 7/2 mu (1 + e) v_n = 3.2 m/s)
// the codes agree to 1e-4 of v_t; below, where the contact sticks and slips at its ends, by up
// to 2.7 % of v_t on v_z and 3 % of the sliding spin 5 mu (1 + e) v_n / (4 R) on w_y (the force
// models at 0.5 m/s). On v_x (the normal rebound), 2 mm/s everywhere.
double vz_share(double vt) {
  return vt >= 3.5 * 0.092 * 1.98 * 5.0 ? 1e-3 : 0.04;
}
double spin_share(double vt) {
  return vt >= 3.5 * 0.092 * 1.98 * 5.0 ? 2e-3 : 0.05;
}
constexpr double kVxTolerance = 2e-3;  // m/s

TEST(ChungOoiTest5, PairsAgreeWithLammpsForEveryTangentialModel) {
  const fs::path out = testing::path_from_env("GRAINFLOW_TEST5_OUT");
  const std::vector<testing::CsvRow> rows =
      testing::read_csv(testing::path_from_env("GRAINFLOW_LAMMPS_TEST5"));
  std::map<std::uint64_t, double> vt_of_pair;  // first sphere's id -> relative v_t
  for (const ParticleSpec& p : read_lammps_data(testing::path_from_env("GRAINFLOW_TEST5_DATA")))
    if (p.id % 2 == 1) vt_of_pair[p.id] = 2 * p.velocity.z();
  const double spin_scale = 5 * 0.092 * 1.98 * 5.0 / (4 * 2.5e-3);
  for (const std::string model :
       {"history", "mindlin_force", "mindlin_rescale", "mindlin_rescale_force"}) {
    std::map<double, Rebound> lammps;
    for (std::size_t k = 1; k < rows.size(); ++k)
      if (rows[k].size() == 5 && rows[k][0] == model)
        lammps[std::stod(rows[k][1])] = {Vec3(std::stod(rows[k][2]), 0, std::stod(rows[k][3])),
                                         std::stod(rows[k][4])};
    ASSERT_EQ(lammps.size(), 8u) << "LAMMPS rows of " << model;
    ParticleStore store;
    read_checkpoint(out / model / "checkpoint.h5", store, MPI_COMM_SELF);
    std::map<std::uint64_t, std::size_t> index;
    for (std::size_t i = 0; i < store.n_local(); ++i) index[store.id[i]] = i;
    for (const auto& [id, vt] : vt_of_pair) {
      const std::size_t a = index.at(id), b = index.at(id + 1);
      ASSERT_TRUE(lammps.count(vt)) << "no LAMMPS row for v_t = " << vt;
      const Rebound& l = lammps.at(vt);
      const std::string what = model + ", relative v_t = " + std::to_string(vt) + " m/s";
      EXPECT_NEAR(store.v[a].x(), l.v.x(), kVxTolerance) << what;
      EXPECT_NEAR(store.v[a].z(), l.v.z(), vz_share(vt) * vt) << what;
      EXPECT_NEAR(store.w[a].y(), l.w_y, spin_share(vt) * spin_scale) << what;
      EXPECT_NEAR((store.v[a] + store.v[b]).norm(), 0.0, 1e-9) << what << ": momentum";
      EXPECT_NEAR(store.w[a].y(), store.w[b].y(), 1e-9 * spin_scale) << what << ": symmetry";
      std::printf("%s: v_z %.4f (LAMMPS %.4f), w_y %.1f (LAMMPS %.1f)\n", what.c_str(),
                  store.v[a].z(), l.v.z(), store.w[a].y(), l.w_y);
    }
  }
}

}  // namespace
}  // namespace grainflow
