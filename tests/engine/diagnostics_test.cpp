// DiagnosticsCsv driven by hand-made views on one rank: the header, the cadence of rows, the
// per-step window means against sums of the fed times, the totals and the plane columns; and
// imbalance_of on vectors whose max / mean is known.
#include "engine/diagnostics.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "engine/errors.hpp"
#include "support/csv_file.hpp"
#include "support/test_case.hpp"

namespace grainflow {
namespace {

using Row = testing::CsvRow;
using testing::read_csv;
using testing::temp_file;

/// Three particles, fixed contact counts, and a decomposition of the test box with `grid`.
struct Fixture {
  explicit Fixture(std::array<int, 3> grid = {1, 1, 1})
      : config(testing::test_case(testing::test_material(0.9, 0.5), 0.01)),
        decomposition(config.domain_min, config.domain_max, grid, 0.01, 0) {
    for (std::uint64_t id = 1; id <= 3; ++id)
      particles.add_local(testing::sphere(id, 0.005, Vec3(0.02 * id - 0.04, 0, 0)));
  }

  SimulationView view(std::int64_t step, double compute_s, double comm_s) const {
    return SimulationView{step,
                          static_cast<double>(step) * dt_s,
                          particles,
                          walls,
                          config,
                          contacts,
                          compute_s,
                          comm_s,
                          decomposition,
                          rebalances,
                          1.0,
                          MPI_COMM_WORLD,
                          {},
                          std::nullopt,
                          traffic_at(step),
                          step / 5,
                          1.0e-3};
  }

  /// Sent traffic growing by 2 messages and 100 bytes a step (updates) plus a migration at
  /// step 3.
  static ExchangeTraffic traffic_at(std::int64_t step) {
    ExchangeTraffic t;
    t.ghost_update = {2 * step, 100 * step};
    if (step >= 3) t.migration = {1, 640};
    return t;
  }

  /// on_start, steps 1..steps with the given per-step times, then on_finish.
  void run(Observer& o, std::int64_t steps, const std::function<double(std::int64_t)>& compute_s,
           const std::function<double(std::int64_t)>& comm_s) const {
    o.on_start(view(0, 0.5, 0.5));  // the start's times belong to no step
    for (std::int64_t s = 1; s <= steps; ++s) o.on_step(view(s, compute_s(s), comm_s(s)));
    o.on_finish(view(steps, compute_s(steps), comm_s(steps)));
  }

  double dt_s = 0.01;
  CaseConfig config;
  Decomposition decomposition;
  ParticleStore particles;
  std::vector<PolygonWall> walls;
  ContactCounts contacts{7, 2};
  std::int64_t rebalances = 4;
};

TEST(ImbalanceOf, MaxOverMean) {
  EXPECT_DOUBLE_EQ(imbalance_of(std::vector<double>{1, 1, 1}), 1.0);
  EXPECT_DOUBLE_EQ(imbalance_of(std::vector<double>{1, 3}), 1.5);
  EXPECT_DOUBLE_EQ(imbalance_of(std::vector<double>{2, 2, 8}), 2.0);
  EXPECT_DOUBLE_EQ(imbalance_of(std::vector<double>{5}), 1.0);
}

TEST(ImbalanceOf, EmptyOrIdleIsBalanced) {
  EXPECT_DOUBLE_EQ(imbalance_of(std::vector<double>{}), 1.0);
  EXPECT_DOUBLE_EQ(imbalance_of(std::vector<double>{0, 0}), 1.0);
}

TEST(DiagnosticsCsv, HeaderAndOneRowPerInterval) {
  const auto file = temp_file("diagnostics_cadence.csv");
  Fixture f;
  DiagnosticsCsv csv(file, 0.1);
  // Compute time grows with the step, so each window's mean is distinct.
  auto compute = [](std::int64_t s) { return 1e-3 * static_cast<double>(s); };
  auto comm = [](std::int64_t s) { return 2e-4 + 1e-5 * static_cast<double>(s % 3); };
  f.run(csv, 100, compute, comm);

  const auto rows = read_csv(file);
  const Row header{"step",
                   "time_s",
                   "particles",
                   "contacts",
                   "imbalance",
                   "rebalances",
                   "list_builds_per_step",
                   "particles_0",
                   "contacts_0",
                   "compute_s_0",
                   "comm_s_0",
                   "ghosts_0",
                   "messages_0",
                   "message_bytes_0"};
  ASSERT_FALSE(rows.empty());
  EXPECT_EQ(rows[0], header);
  // The start row and one every 10 steps; step 100 was sampled, so on_finish adds none.
  ASSERT_EQ(rows.size(), 1u + 1u + 10u);
  for (std::size_t k = 0; k <= 10; ++k) {
    const Row& r = rows[k + 1];
    ASSERT_EQ(r.size(), header.size());
    const std::int64_t step = 10 * static_cast<std::int64_t>(k);
    EXPECT_EQ(std::stoll(r[0]), step);
    EXPECT_NEAR(std::stod(r[1]), 0.01 * static_cast<double>(step), 1e-9);
    EXPECT_EQ(std::stoll(r[2]), 3);
    EXPECT_EQ(std::stoll(r[3]), 9);
    EXPECT_DOUBLE_EQ(std::stod(r[4]), 1.0);  // one rank
    EXPECT_EQ(std::stoll(r[5]), 4);
    EXPECT_EQ(std::stoll(r[7]), 3);
    EXPECT_EQ(std::stoll(r[8]), 9);
    double compute_mean = 0, comm_mean = 0;  // 0 for the start row: no steps yet
    if (k > 0) {
      for (std::int64_t s = step - 9; s <= step; ++s) {
        compute_mean += compute(s) / 10;
        comm_mean += comm(s) / 10;
      }
    }
    EXPECT_NEAR(std::stod(r[9]), compute_mean, 1e-8 * (compute_mean + 1e-12)) << "row " << k;
    EXPECT_NEAR(std::stod(r[10]), comm_mean, 1e-8 * (comm_mean + 1e-12)) << "row " << k;
  }
}

TEST(DiagnosticsCsv, GhostsMessagesAndBuildsPerStep) {
  const auto file = temp_file("diagnostics_traffic.csv");
  Fixture f;
  DiagnosticsCsv csv(file, 0.1);
  f.run(
      csv, 30, [](std::int64_t) { return 1e-3; }, [](std::int64_t) { return 1e-4; });
  const auto rows = read_csv(file);
  ASSERT_EQ(rows.size(), 1u + 1u + 3u);
  // The start row has no window; then 10 steps a row, builds at every fifth step.
  EXPECT_DOUBLE_EQ(std::stod(rows[1][6]), 0.0);
  EXPECT_DOUBLE_EQ(std::stod(rows[1][12]), 0.0);
  for (std::size_t k = 2; k < rows.size(); ++k) {
    EXPECT_DOUBLE_EQ(std::stod(rows[k][6]), 0.2) << "row " << k;
    EXPECT_EQ(std::stoll(rows[k][11]), 0) << "no ghosts on one rank";
    // The first window holds the migration: one message of 640 bytes more.
    const double extra_messages = k == 2 ? 0.1 : 0.0, extra_bytes = k == 2 ? 64.0 : 0.0;
    EXPECT_DOUBLE_EQ(std::stod(rows[k][12]), 2.0 + extra_messages) << "row " << k;
    EXPECT_DOUBLE_EQ(std::stod(rows[k][13]), 100.0 + extra_bytes) << "row " << k;
  }
}

TEST(DiagnosticsCsv, FinishWritesAnUnsampledLastStep) {
  const auto file = temp_file("diagnostics_finish.csv");
  Fixture f;
  DiagnosticsCsv csv(file, 0.1);
  f.run(
      csv, 105, [](std::int64_t) { return 3e-3; }, [](std::int64_t) { return 0.0; });
  const auto rows = read_csv(file);
  ASSERT_EQ(rows.size(), 1u + 1u + 10u + 1u);
  EXPECT_EQ(std::stoll(rows.back()[0]), 105);
  EXPECT_NEAR(std::stod(rows.back()[9]), 3e-3, 1e-12);  // window of steps 101..105
  // A second on_finish at the same step (run_until called again with nothing to do) adds none.
  csv.on_finish(f.view(105, 3e-3, 0.0));
  EXPECT_EQ(read_csv(file).size(), rows.size());
}

TEST(DiagnosticsCsv, InteriorPlanesOfSplitAxes) {
  const auto file = temp_file("diagnostics_planes.csv");
  Fixture f({2, 1, 3});
  f.decomposition.set_planes(0, {-0.1, 0.03, 0.1});
  f.decomposition.set_planes(2, {-0.1, -0.05, 0.02, 0.1});
  DiagnosticsCsv csv(file, 0.1);
  f.run(
      csv, 10, [](std::int64_t) { return 1e-3; }, [](std::int64_t) { return 1e-4; });
  const auto rows = read_csv(file);
  ASSERT_EQ(rows.size(), 3u);
  const Row planes_header(rows[0].begin() + 6, rows[0].begin() + 9);
  EXPECT_EQ(planes_header, (Row{"plane_x_1", "plane_z_1", "plane_z_2"}));
  EXPECT_EQ(rows[0][9], "list_builds_per_step");
  EXPECT_EQ(rows[0][10], "particles_0");
  for (std::size_t k = 1; k < rows.size(); ++k) {
    EXPECT_DOUBLE_EQ(std::stod(rows[k][6]), 0.03);
    EXPECT_DOUBLE_EQ(std::stod(rows[k][7]), -0.05);
    EXPECT_DOUBLE_EQ(std::stod(rows[k][8]), 0.02);
  }
}

TEST(DiagnosticsCsv, StartTruncatesAnOldFile) {
  const auto file = temp_file("diagnostics_truncate.csv");
  { std::ofstream(file) << "old\nold\nold\nold\nold\nold\n"; }
  Fixture f;
  DiagnosticsCsv csv(file, 1.0);
  csv.on_start(f.view(0, 0, 0));
  const auto rows = read_csv(file);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0][0], "step");
}

TEST(DiagnosticsCsv, UnwritableFileIsARunError) {
  Fixture f;
  const auto file = temp_file("no_such_directory") / "sub" / "diagnostics.csv";
  DiagnosticsCsv csv(file, 0.1);
  try {
    csv.on_start(f.view(0, 0, 0));
    FAIL() << "expected RunError";
  } catch (const RunError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot write " + file.string()), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace grainflow
