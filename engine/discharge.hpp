#pragma once
// Discharge through the orifice: Beverloo's prediction and the measured mass below the orifice
// plane against time (discharge.csv) with its steady rate.
#include <cstdint>
#include <filesystem>
#include <unordered_set>
#include <vector>

#include "engine/observer.hpp"
#include "engine/output_file.hpp"
#include "engine/vec3.hpp"

namespace grainflow {

/// Beverloo's discharge rate W = C rho_b sqrt(g) (D0 - k d)^(5/2), kg/s (Beverloo, Leniger & van
/// de Velde 1961). The defaults C = 0.58, k = 1.5 are those of Mankoc et al. 2007 (Granular
/// Matter 9). rho_b is the bulk density (solid density times packing fraction). Returns 0 when
/// the orifice is no wider than the empty annulus, D0 <= k d.
///
/// This circular form is what C and k were fitted to; for a square orifice grainflow uses
/// beverloo_square_rate_kg_per_s below (the area form), which the flat-bottomed validation cases
/// check against a circle and a square of the same hydraulic diameter.
inline constexpr double kBeverlooC = 0.58;  ///< Mankoc et al. 2007
inline constexpr double kBeverlooK = 1.5;   ///< Mankoc et al. 2007
double beverloo_rate_kg_per_s(double bulk_density_kg_m3, double gravity_m_s2,
                              double orifice_diameter_m, double particle_diameter_m,
                              double C = kBeverlooC, double k = kBeverlooK);

/// Hydraulic diameter 4A/P of a square orifice of side `side_m`: the side itself (the default D0).
double hydraulic_diameter_m(double side_m);

/// Diameter of the circle with the area of a square of side `side_m`: s sqrt(4/pi).
double equivalent_circle_diameter_m(double side_m);

/// Beverloo's law for a square orifice of side s, in the area form of the same correlation:
/// W = (4/pi) C rho_b sqrt(g) (s - k d)^(5/2), i.e. the circle's C rho_b sqrt(g) A_eff
/// sqrt(D_eff) / (pi/4) with the open area A_eff = (s - k d)^2 and width D_eff = s - k d. The
/// circular form with D0 = s would treat the square as its inscribed circle, 4/pi less area;
/// in a flat-bottomed silo here a 16 mm square discharged 1.24-1.33 times a circle of 16 mm
/// (cases/validation_beverloo.toml). Returns 0 when s <= k d.
double beverloo_square_rate_kg_per_s(double bulk_density_kg_m3, double gravity_m_s2, double side_m,
                                     double particle_diameter_m, double C = kBeverlooC,
                                     double k = kBeverlooK);

/// Whether a particle has passed the orifice plane z = plane_z_m: its centre is below it. The
/// discharge series and the in-situ summaries count the same particles.
inline bool below_orifice_plane(const Vec3& x, double plane_z_m) {
  return x.z() < plane_z_m;
}

/// One sample of the discharge series (the same on every rank).
struct DischargeSample {
  double time_s = 0;
  std::int64_t step = 0;
  std::int64_t particles_above = 0;  ///< centre at z >= orifice_z
  std::int64_t particles_below = 0;  ///< centre at z < orifice_z
  double mass_below_kg = 0;
  std::int64_t upward_crossings = 0;   ///< so far: below at one sample, above at the next
  std::int64_t particles_crossed = 0;  ///< distinct particles seen below at any sample so far
};

/// Mass that has passed the orifice plane z = orifice_z against time.
///
/// The discharged mass is the mass of the particles whose centres are below the plane now,
/// summed over ranks. Because the collecting box is closed, a particle that passed stays below,
/// so this is the mass that has passed, monotone except for grains that bounce back up through
/// the orifice near its rim; it needs no per-particle state to survive migration, and a grain
/// that bounces up is not counted twice when it falls again. To check that rebounds are rare,
/// the monitor also keeps, on every rank, the set of global ids that were below at the previous
/// sample (updated from every rank's changes, so it holds across migration) and counts upward
/// crossings (below at one sample, above at the next) and the distinct particles ever seen below.
/// Crossings are seen at sample resolution: a grain that goes down and back up between two
/// samples is missed.
///
/// Rows go to `csv_file` at on_start, every `interval_s` simulated seconds after it, and at
/// on_finish unless the last step was just sampled; an empty path writes no file. Every rank
/// must call it (it reduces over ranks); only rank 0 writes. Columns:
/// time_s,step,particles_above,particles_below,mass_below_kg,total_particles,upward_crossings,
/// particles_crossed.
class DischargeMonitor : public Observer {
 public:
  DischargeMonitor(std::filesystem::path csv_file, double orifice_z_m, double interval_s);
  /// Creates or truncates the file, writes the header and the first row; the particles below
  /// the plane at start count as below, not as crossings. Throws RunError on every rank when
  /// rank 0 cannot open the file.
  void on_start(const SimulationView& v) override;
  void on_step(const SimulationView& v) override;
  void on_finish(const SimulationView& v) override;

  /// The samples so far, identical on every rank.
  const std::vector<DischargeSample>& samples() const { return samples_; }
  /// Mass below the plane at the last sample, kg (0 before any).
  double discharged_mass_kg() const;
  /// Total mass of all particles at the last sample, kg.
  double total_mass_kg() const { return total_mass_kg_; }
  /// Steady discharge rate, kg/s: the least-squares slope of mass_below against time over the
  /// samples whose discharged mass since the first sample, m - m_first, lies within 20 % to 80 %
  /// of that at the last sample, m_last - m_first (so the opening transient and the emptying
  /// tail are left out, and a run window that ends mid-discharge still has its middle). Of the
  /// final value rather than of the total mass, since a window may not empty the hopper.
  /// Returns 0 when fewer than 3 samples qualify or nothing was discharged. Same on all ranks.
  double steady_rate_kg_per_s() const;

 private:
  void sample(const SimulationView& v);
  void write_row(const DischargeSample& s);

  OutputFile out_;  // written by rank 0; no path: no file
  double orifice_z_m_;
  double interval_s_;
  double next_s_ = 0;
  std::int64_t last_sampled_step_ = -1;
  double total_mass_kg_ = 0;
  std::int64_t upward_crossings_ = 0;
  std::unordered_set<std::uint64_t> below_;    // ids below the plane at the last sample
  std::unordered_set<std::uint64_t> crossed_;  // ids below at any sample
  std::vector<DischargeSample> samples_;
};

}  // namespace grainflow
