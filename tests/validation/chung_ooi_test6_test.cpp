// Chung & Ooi (2011, Granular Matter 13:643-656) Test 6: spheres strike a plane at 3.9 m/s and
// 1-80 degrees from the normal. The fixtures chung_ooi_test6_MODEL_run have run
// `grainflow run tests/data/validation_cases/chung_ooi_test6_MODEL.toml` (twelve spheres, one
// angle each, velocities from the data file's Velocities section); this reads each run's final
// checkpoint and compares every sphere's rebound with
//   - LAMMPS run side by side with the same law and each tangential model
//     (tests/data/lammps_reference/test6_lammps.csv, made by make_reference.sh there), and
//   - the rigid-body solution where the sphere slides throughout (tan(theta) >= 7/2 mu (1 + e)):
//     v_t' = v_t - mu (1 + e) v_n, w' = 5 mu (1 + e) v_n / (2 R), v_n' = e v_n, which every
//     model must reproduce (Chung & Ooi's analytic curve for the large angles).
// It also writes OUT/test6_comparison.csv, the table docs/validation.md reports.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <string>
#include <utility>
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

// The benchmark's constants (the case files state the same; they are not read from the engine).
constexpr double kRadius = 2.5e-3;  // m
constexpr double kFriction = 0.092;
constexpr double kRestitution = 0.98;
// Allowed distance from LAMMPS on the contact-point ratio (v_t - R w)/v_t, by regime. The two
// codes integrate the same law with the same step, but three conventions differ: grainflow's
// wall lever arm is R - d (the contact point; LAMMPS: R for the velocity, R - d/2 for the
// torque), its sliding spring carries the Coulomb force alone (LAMMPS adds the dashpot force)
// and it allows no friction under a pulling dashpot (LAMMPS: mu |F_n|). With all three switched
// to LAMMPS' by hand, every angle agreed within 0.0053 (docs/validation.md); as shipped, they
// move the ratios by up to 0.016 where the contact sticks (1-2 deg), up to 0.092 across the
// stick-slip transition (5-20 deg, where the ratio changes by 1.2 over 10 deg) and by < 0.005
// where it slides throughout (>= 30 deg).
double lammps_tolerance(int angle_deg) {
  if (angle_deg <= 2) return 0.02;
  if (angle_deg < 30) return 0.10;
  return 0.005;
}
constexpr double kRigidBodyTolerance = 0.01;  // relative: the short elastic start is not rigid

struct Rebound {
  double angle_deg = 0;
  double vt_ratio = 0;  ///< v_x' / v_x of the centre
  double cp_ratio = 0;  ///< (v_x' - R w_y') / v_x, the contact point
  double omega_rad_s = 0;
  double vn_ratio = 0;  ///< v_z' / -v_z
};

// grainflow's rebounds of one model: final state from the checkpoint, incident from the data file.
std::map<int, Rebound> grainflow_rebounds(const fs::path& run_dir, const fs::path& data_file) {
  std::map<int, Rebound> out;
  std::map<std::uint64_t, Vec3> incident;
  for (const ParticleSpec& p : read_lammps_data(data_file)) incident[p.id] = p.velocity;
  ParticleStore store;
  read_checkpoint(run_dir / "checkpoint.h5", store, MPI_COMM_SELF);
  for (std::size_t i = 0; i < store.n_local(); ++i) {
    const Vec3 v0 = incident.at(store.id[i]);
    Rebound r;
    r.angle_deg = std::atan2(v0.x(), -v0.z()) * 180 / std::numbers::pi;
    r.vt_ratio = store.v[i].x() / v0.x();
    r.cp_ratio = (store.v[i].x() - kRadius * store.w[i].y()) / v0.x();
    r.omega_rad_s = store.w[i].y();
    r.vn_ratio = store.v[i].z() / -v0.z();
    out[static_cast<int>(std::lround(r.angle_deg))] = r;
  }
  return out;
}

// LAMMPS' rebounds of one model, by angle.
std::map<int, Rebound> lammps_rebounds(const fs::path& csv, const std::string& model) {
  std::map<int, Rebound> out;
  const std::vector<testing::CsvRow> rows = testing::read_csv(csv);
  for (std::size_t k = 1; k < rows.size(); ++k) {
    if (rows[k].size() != 6 || rows[k][0] != model) continue;
    Rebound r;
    r.angle_deg = std::stod(rows[k][1]);
    r.vt_ratio = std::stod(rows[k][2]);
    r.cp_ratio = std::stod(rows[k][3]);
    r.omega_rad_s = std::stod(rows[k][4]);
    r.vn_ratio = std::stod(rows[k][5]);
    out[static_cast<int>(std::lround(r.angle_deg))] = r;
  }
  return out;
}

class Test6 : public ::testing::TestWithParam<std::string> {};

TEST_P(Test6, AgreesWithLammpsAndWithRigidBodySliding) {
  const std::string model = GetParam();
  const fs::path out = testing::path_from_env("GRAINFLOW_TEST6_OUT");
  const std::map<int, Rebound> ours =
      grainflow_rebounds(out / model, testing::path_from_env("GRAINFLOW_TEST6_DATA"));
  const std::map<int, Rebound> lammps =
      lammps_rebounds(testing::path_from_env("GRAINFLOW_LAMMPS_TEST6"), model);
  ASSERT_EQ(ours.size(), 12u) << "one sphere per angle";
  ASSERT_EQ(lammps.size(), 12u) << "LAMMPS reference rows of " << model;

  std::ofstream table(out / ("test6_comparison_" + model + ".csv"));
  table << "model,angle_deg,cp_grainflow,cp_lammps,vt_grainflow,vt_lammps,omega_grainflow,"
           "omega_lammps\n";
  for (const auto& [angle, g] : ours) {
    ASSERT_TRUE(lammps.count(angle)) << "no LAMMPS row at " << angle << " degrees";
    const Rebound& l = lammps.at(angle);
    table << model << ',' << angle << ',' << g.cp_ratio << ',' << l.cp_ratio << ',' << g.vt_ratio
          << ',' << l.vt_ratio << ',' << g.omega_rad_s << ',' << l.omega_rad_s << '\n';
    // v_t'/v_t moves by about a third of the contact point's ratio (w carries the rest).
    EXPECT_NEAR(g.cp_ratio, l.cp_ratio, lammps_tolerance(angle)) << model << " at " << angle;
    EXPECT_NEAR(g.vt_ratio, l.vt_ratio, lammps_tolerance(angle) / 3) << model << " at " << angle;
    EXPECT_NEAR(g.vn_ratio, kRestitution, 1e-3) << model << " at " << angle << " deg";

    const double theta = angle * std::numbers::pi / 180;
    if (std::tan(theta) < 1.2 * 3.5 * kFriction * (1 + kRestitution)) continue;  // margin 20 %
    const double v_n = 3.9 * std::cos(theta), v_t = 3.9 * std::sin(theta);
    const double impulse = kFriction * (1 + kRestitution) * v_n;  // per unit mass
    EXPECT_NEAR(g.vt_ratio, 1 - impulse / v_t, kRigidBodyTolerance * (1 - impulse / v_t))
        << model << " at " << angle << " deg";
    const double omega = 2.5 * impulse / kRadius;
    EXPECT_NEAR(g.omega_rad_s, omega, kRigidBodyTolerance * omega)
        << model << " at " << angle << " deg";
  }
}

INSTANTIATE_TEST_SUITE_P(TangentialModels, Test6,
                         ::testing::Values("history", "mindlin_force", "mindlin_rescale",
                                           "mindlin_rescale_force"));

}  // namespace
}  // namespace grainflow
