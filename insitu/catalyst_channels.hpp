#pragma once
// The datasets each rank hands Catalyst: its particles, its subdomain box, and the walls.
// Internal to insitu/ (it exposes VTK types); see docs/insitu.md for the arrays.
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include <vtkIdTypeArray.h>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>

#include "engine/observer.hpp"

namespace grainflow::insitu {

/// Channel names, as the pipeline scripts know them.
inline constexpr const char* kParticlesChannel = "particles";
inline constexpr const char* kBoxesChannel = "boxes";
inline constexpr const char* kWallsChannel = "walls";

/// One rank's subdomain and load at an output, gathered to every rank.
struct RankLoad {
  double lo[3];
  double hi[3];
  double particles;       ///< locals (a double so that one MPI type carries the record)
  double contacts;        ///< particle-particle and wall contacts of its locals
  double compute_time_s;  ///< mean compute time per step since the previous output
  double comm_time_s;     ///< mean communication time per step since the previous output
  double mass_below_kg;   ///< locals' mass below the discharge plane (0 without [discharge])
  double grains_lo[3];    ///< the locals' bounding box (+inf, -inf when it has none)
  double grains_hi[3];
};

/// The sums over ranks the particles channel carries as field data.
struct ParticleTotals {
  std::int64_t particles = 0;
  double mass_below_kg = 0;
  std::array<double, 6> bounds{};  ///< xmin xmax ymin ymax zmin zmax of all particle centres
};

/// The totals of the gathered loads.
ParticleTotals totals_of(std::span<const RankLoad> loads);

/// Vertex cells 0..n-1 over a shared, growing index buffer, so that the particles' cells are
/// not rebuilt each output. The buffer must outlive the datasets handed out.
class VertexCells {
 public:
  /// Offsets and connectivity for n vertices (views into the buffer).
  void cells_for(vtkIdType n, vtkSmartPointer<vtkIdTypeArray>& offsets,
                 vtkSmartPointer<vtkIdTypeArray>& connectivity);

 private:
  std::vector<vtkIdType> iota_;
};

/// The rank's local particles as vertices: positions, velocity, angular_velocity and radius
/// point to the engine's arrays without copying (valid until the engine next changes them: hand
/// the dataset to Catalyst and drop it before the next step); layer, contacts and id too; rank
/// is filled. Field data: step, time_s, layer_count, diameter_range_m (the case's smallest and
/// largest diameter), particles_total, particles_bounds (all ranks' centres), and, when the case
/// has them, discharged_mass_kg (below the discharge plane) and gate_open_time_s.
vtkSmartPointer<vtkPolyData> particles_dataset(const SimulationView& v, int rank,
                                               const ParticleTotals& totals, VertexCells& cells);

/// The rank's box as 6 quadrilaterals carrying cell data rank, particles, contacts,
/// compute_time_s, comm_time_s and load (its compute time over the mean of all ranks'). Field
/// data, identical on every rank, lists every rank's box (box_bounds: xmin xmax ymin ymax zmin
/// zmax, box_particles, box_contacts, box_load) for labels, plus imbalance, rebalances, grid.
vtkSmartPointer<vtkPolyData> boxes_dataset(const SimulationView& v, int rank,
                                           std::span<const RankLoad> loads);

/// The walls present at v.time_s as polygons (cell data wall: the index in the case's walls) on
/// rank 0, nothing on the others (one copy, so translucent walls are drawn once). No string
/// arrays: ParaView 5.11 corrupts the heap redistributing them for ordered compositing. Field data
/// on every rank: domain_bounds and walls_bounds (all walls, gate included, xmin xmax ymin ymax
/// zmin zmax), for pipelines that frame their camera on the hopper.
vtkSmartPointer<vtkPolyData> walls_dataset(const SimulationView& v, int rank);

}  // namespace grainflow::insitu
