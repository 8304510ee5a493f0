#include "insitu/catalyst_channels.hpp"

#include <algorithm>
#include <initializer_list>
#include <limits>
#include <numeric>
#include <string>
#include <type_traits>

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkFieldData.h>
#include <vtkIntArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkTypeInt64Array.h>
#include <vtkUnsignedLongArray.h>
#include <vtkUnsignedLongLongArray.h>

namespace grainflow::insitu {
namespace {

// The engine's Vec3 arrays are handed to VTK as 3-component double arrays.
static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 must be 3 packed doubles");
static_assert(std::is_same_v<std::int32_t, int>, "layer and contacts arrays are VTK int arrays");
// The VTK array whose values are the engine's ids, whichever C type std::uint64_t is.
using IdArray = std::conditional_t<std::is_same_v<std::uint64_t, unsigned long>,
                                   vtkUnsignedLongArray, vtkUnsignedLongLongArray>;
static_assert(std::is_same_v<IdArray::ValueType, std::uint64_t>);

// A VTK array over `tuples` x `components` values the engine owns. VTK never frees or writes
// them (save = 1; pipelines read their inputs), hence the const_cast.
template <class Array, class T>
vtkSmartPointer<Array> borrow(const char* name, const T* values, std::size_t tuples,
                              int components) {
  auto a = vtkSmartPointer<Array>::New();
  a->SetName(name);
  a->SetNumberOfComponents(components);
  if (tuples > 0)
    a->SetArray(const_cast<T*>(values), static_cast<vtkIdType>(tuples) * components, 1);
  return a;
}

template <class Array, class T>
void add_field(vtkPolyData* d, const char* name, std::initializer_list<T> values,
               int components = 1) {
  vtkNew<Array> a;
  a->SetName(name);
  a->SetNumberOfComponents(components);
  a->SetNumberOfTuples(static_cast<vtkIdType>(values.size()) / components);
  vtkIdType k = 0;
  for (T x : values) a->SetValue(k++, x);
  d->GetFieldData()->AddArray(a);
}

template <class Array>
vtkSmartPointer<Array> cell_array(const char* name, vtkIdType cells, double value) {
  auto a = vtkSmartPointer<Array>::New();
  a->SetName(name);
  a->SetNumberOfTuples(cells);
  a->FillValue(static_cast<typename Array::ValueType>(value));
  return a;
}

// xmin xmax ymin ymax zmin zmax, VTK's order.
std::array<double, 6> bounds_of(const Vec3& lo, const Vec3& hi) {
  return {lo.x(), hi.x(), lo.y(), hi.y(), lo.z(), hi.z()};
}

}  // namespace

void VertexCells::cells_for(vtkIdType n, vtkSmartPointer<vtkIdTypeArray>& offsets,
                            vtkSmartPointer<vtkIdTypeArray>& connectivity) {
  if (static_cast<vtkIdType>(iota_.size()) < n + 1) {
    iota_.resize(static_cast<std::size_t>(n + 1) + static_cast<std::size_t>(n / 4));
    std::iota(iota_.begin(), iota_.end(), vtkIdType{0});
  }
  offsets = borrow<vtkIdTypeArray>("offsets", iota_.data(), static_cast<std::size_t>(n + 1), 1);
  connectivity =
      borrow<vtkIdTypeArray>("connectivity", iota_.data(), static_cast<std::size_t>(n), 1);
}

ParticleTotals totals_of(std::span<const RankLoad> loads) {
  ParticleTotals t;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    t.bounds[2 * k] = kInf;
    t.bounds[2 * k + 1] = -kInf;
  }
  for (const RankLoad& l : loads) {
    t.particles += static_cast<std::int64_t>(l.particles);
    t.mass_below_kg += l.mass_below_kg;
    for (int k = 0; k < 3; ++k) {
      t.bounds[2 * k] = std::min(t.bounds[2 * k], l.grains_lo[k]);
      t.bounds[2 * k + 1] = std::max(t.bounds[2 * k + 1], l.grains_hi[k]);
    }
  }
  return t;
}

vtkSmartPointer<vtkPolyData> particles_dataset(const SimulationView& v, int rank,
                                               const ParticleTotals& totals, VertexCells& cells) {
  const ParticleStore& p = v.particles;
  const std::size_t n = p.n_local();
  auto d = vtkSmartPointer<vtkPolyData>::New();

  vtkNew<vtkPoints> points;
  points->SetData(borrow<vtkDoubleArray>("positions", n ? p.x.data()->data() : nullptr, n, 3));
  d->SetPoints(points);
  vtkSmartPointer<vtkIdTypeArray> offsets, connectivity;
  cells.cells_for(static_cast<vtkIdType>(n), offsets, connectivity);
  vtkNew<vtkCellArray> verts;
  verts->SetData(offsets, connectivity);
  d->SetVerts(verts);

  vtkPointData* pd = d->GetPointData();
  pd->AddArray(borrow<vtkDoubleArray>("radius", p.radius.data(), n, 1));
  pd->AddArray(borrow<vtkDoubleArray>("velocity", n ? p.v.data()->data() : nullptr, n, 3));
  pd->AddArray(borrow<vtkDoubleArray>("angular_velocity", n ? p.w.data()->data() : nullptr, n, 3));
  pd->AddArray(borrow<vtkIntArray>("layer", p.layer.data(), n, 1));
  pd->AddArray(borrow<vtkIntArray>("contacts", p.contacts.data(), n, 1));
  pd->AddArray(borrow<IdArray>("id", p.id.data(), n, 1));
  vtkNew<vtkIntArray> ranks;
  ranks->SetName("rank");
  ranks->SetNumberOfTuples(static_cast<vtkIdType>(n));
  ranks->FillValue(rank);
  pd->AddArray(ranks);

  add_field<vtkTypeInt64Array, vtkTypeInt64>(d, "step", {v.step});
  add_field<vtkDoubleArray, double>(d, "time_s", {v.time_s});
  add_field<vtkIntArray, int>(d, "layer_count", {v.config.particles.layers});
  add_field<vtkDoubleArray, double>(
      d, "diameter_range_m",
      {v.config.particles.diameter_min_m, v.config.particles.diameter_max_m});
  add_field<vtkTypeInt64Array, vtkTypeInt64>(d, "particles_total", {totals.particles});
  const std::array<double, 6>& b = totals.bounds;
  add_field<vtkDoubleArray, double>(d, "particles_bounds", {b[0], b[1], b[2], b[3], b[4], b[5]});
  if (v.config.discharge)
    add_field<vtkDoubleArray, double>(d, "discharged_mass_kg", {totals.mass_below_kg});
  if (v.gate_open_time_s)
    add_field<vtkDoubleArray, double>(d, "gate_open_time_s", {*v.gate_open_time_s});
  return d;
}

vtkSmartPointer<vtkPolyData> boxes_dataset(const SimulationView& v, int rank,
                                           std::span<const RankLoad> loads) {
  const RankLoad& mine = loads[static_cast<std::size_t>(rank)];
  auto d = vtkSmartPointer<vtkPolyData>::New();
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  for (int k = 0; k < 8; ++k)
    points->InsertNextPoint((k & 1) ? mine.hi[0] : mine.lo[0], (k & 2) ? mine.hi[1] : mine.lo[1],
                            (k & 4) ? mine.hi[2] : mine.lo[2]);
  d->SetPoints(points);
  // Corner k has bit 0 for x, 1 for y, 2 for z; faces wound outwards.
  static constexpr vtkIdType kFaces[6][4] = {{0, 2, 6, 4}, {1, 5, 7, 3}, {0, 4, 5, 1},
                                             {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 6, 7, 5}};
  vtkNew<vtkCellArray> polys;
  for (const auto& f : kFaces) polys->InsertNextCell(4, f);
  d->SetPolys(polys);

  double mean_compute_s = 0;
  for (const RankLoad& l : loads) mean_compute_s += l.compute_time_s;
  mean_compute_s /= static_cast<double>(loads.size());
  auto load_of = [&](const RankLoad& l) {
    return mean_compute_s > 0 ? l.compute_time_s / mean_compute_s : 1.0;
  };

  vtkCellData* cd = d->GetCellData();
  cd->AddArray(cell_array<vtkIntArray>("rank", 6, rank));
  cd->AddArray(cell_array<vtkTypeInt64Array>("particles", 6, mine.particles));
  cd->AddArray(cell_array<vtkTypeInt64Array>("contacts", 6, mine.contacts));
  cd->AddArray(cell_array<vtkDoubleArray>("compute_time_s", 6, mine.compute_time_s));
  cd->AddArray(cell_array<vtkDoubleArray>("comm_time_s", 6, mine.comm_time_s));
  cd->AddArray(cell_array<vtkDoubleArray>("load", 6, load_of(mine)));

  const auto ranks = static_cast<vtkIdType>(loads.size());
  vtkNew<vtkDoubleArray> bounds;
  bounds->SetName("box_bounds");
  bounds->SetNumberOfComponents(6);
  bounds->SetNumberOfTuples(ranks);
  vtkNew<vtkTypeInt64Array> particles, contacts;
  particles->SetName("box_particles");
  particles->SetNumberOfTuples(ranks);
  contacts->SetName("box_contacts");
  contacts->SetNumberOfTuples(ranks);
  vtkNew<vtkDoubleArray> load;
  load->SetName("box_load");
  load->SetNumberOfTuples(ranks);
  for (vtkIdType r = 0; r < ranks; ++r) {
    const RankLoad& l = loads[static_cast<std::size_t>(r)];
    const double b[6] = {l.lo[0], l.hi[0], l.lo[1], l.hi[1], l.lo[2], l.hi[2]};
    bounds->SetTypedTuple(r, b);
    particles->SetValue(r, static_cast<vtkTypeInt64>(l.particles));
    contacts->SetValue(r, static_cast<vtkTypeInt64>(l.contacts));
    load->SetValue(r, load_of(l));
  }
  d->GetFieldData()->AddArray(bounds);
  d->GetFieldData()->AddArray(particles);
  d->GetFieldData()->AddArray(contacts);
  d->GetFieldData()->AddArray(load);
  add_field<vtkDoubleArray, double>(d, "imbalance", {v.imbalance});
  add_field<vtkTypeInt64Array, vtkTypeInt64>(d, "rebalances", {v.rebalances});
  const auto& g = v.decomposition.grid();
  add_field<vtkIntArray, int>(d, "grid", {g[0], g[1], g[2]}, 3);
  return d;
}

vtkSmartPointer<vtkPolyData> walls_dataset(const SimulationView& v, int rank) {
  auto d = vtkSmartPointer<vtkPolyData>::New();
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  vtkNew<vtkCellArray> polys;
  vtkNew<vtkIntArray> index;
  index->SetName("wall");
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = -lo;
  for (std::size_t w = 0; w < v.walls.size(); ++w) {
    const PolygonWall& wall = v.walls[w];
    lo = lo.cwiseMin(wall.bounding_min());
    hi = hi.cwiseMax(wall.bounding_max());
    if (rank != 0 || !wall.present_at(v.time_s)) continue;
    polys->InsertNextCell(static_cast<vtkIdType>(wall.vertices().size()));
    for (const Vec3& x : wall.vertices())
      polys->InsertCellPoint(points->InsertNextPoint(x.x(), x.y(), x.z()));
    index->InsertNextValue(static_cast<int>(w));
  }
  d->SetPoints(points);
  d->SetPolys(polys);
  d->GetCellData()->AddArray(index);
  if (v.walls.empty()) lo = hi = Vec3::Zero();
  const auto domain = bounds_of(v.config.domain_min, v.config.domain_max);
  const auto walls = bounds_of(lo, hi);
  vtkNew<vtkDoubleArray> domain_bounds, walls_bounds;
  domain_bounds->SetName("domain_bounds");
  walls_bounds->SetName("walls_bounds");
  for (int k = 0; k < 6; ++k) {
    domain_bounds->InsertNextValue(domain[k]);
    walls_bounds->InsertNextValue(walls[k]);
  }
  d->GetFieldData()->AddArray(domain_bounds);
  d->GetFieldData()->AddArray(walls_bounds);
  return d;
}

}  // namespace grainflow::insitu
