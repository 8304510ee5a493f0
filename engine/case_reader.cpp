#include "engine/case_reader.hpp"

#include <toml.hpp>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <numbers>
#include <sstream>
#include <utility>

#include "engine/case_fields.hpp"
#include "engine/case_reader_materials.hpp"
#include "engine/case_text_limits.hpp"
#include "engine/cell_grid.hpp"
#include "engine/errors.hpp"
#include "engine/hopper_geometry.hpp"
#include "engine/material.hpp"
#include "engine/reference_lattice.hpp"
#include "engine/stl_reader.hpp"

namespace grainflow {
namespace {

using namespace case_fields;

// ---- Sections. ----

// With [filling] the end depends on when the bed settles, so time.end would be a second,
// contradicting answer; end_time_s is set from the [filling] table instead.
void read_time(const TableReader& t, CaseConfig& c, bool filling) {
  c.time_step_s = t.get("step", Number{kPositive, "s"});
  if (filling && t.find("end"))
    t.field("end").fail(
        "not used with a [filling] table: the run ends filling.discharge_time after the gate "
        "opens; remove time.end");
  c.end_time_s = filling ? kInf : t.get("end", Duration{c.time_step_s});
  c.integrator = t.get("integrator", Text{{"gear5", "velocity_verlet"}}) == "gear5"
                     ? IntegratorKind::kGear5
                     : IntegratorKind::kVelocityVerlet;
  c.allow_large_time_step = t.get_optional("allow_large_step", Boolean{}).value_or(false);
  if (filling) return;
  if (c.time_step_s > c.end_time_s)
    t.field("step").expected("a step <= time.end = " + num(c.end_time_s), num(c.time_step_s));
}

// The keys of the lattice source, which the other sources replace.
const std::vector<std::string> kLatticeKeys = {"region_min", "region_max", "lattice_spacing",
                                               "jitter", "seed"};
const std::vector<std::string> kLatticeVelocityKeys = {"initial_velocity",
                                                       "initial_angular_velocity"};

void refuse_lattice_keys(const TableReader& t, const std::string& source) {
  for (const std::string& key : kLatticeKeys)
    if (t.find(key))
      t.field(key).fail("not used with particles.source = \"" + source +
                        "\" (it gives every position); remove it");
  const std::string velocities = source == "file"
                                     ? "the data file's Velocities section, atom-ID vx vy vz wx wy "
                                       "wz, gives them"
                                     : "its particles start at rest";
  for (const std::string& key : kLatticeVelocityKeys)
    if (t.find(key))
      t.field(key).fail("applies to generated lattices only, not with particles.source = \"" +
                        source + "\" (" + velocities + "); remove it");
}

// A data file is found relative to the case file, like an STL mesh.
void read_particle_file(const TableReader& t, ParticleSourceConfig& p) {
  refuse_lattice_keys(t, "file");
  const std::string file = t.get("file", Text{});
  p.data_file =
      (std::filesystem::path(t.field("file").file).parent_path() / file).lexically_normal();
  p.max_initial_overlap =
      t.get_optional("max_initial_overlap", Number{{0, 1, false, false}, "of the smaller radius"})
          .value_or(p.max_initial_overlap);
}

// gen_init.py draws its own diameters; the case states them so the time step is checked.
void read_reference_hopper(const TableReader& t, ParticleSourceConfig& p) {
  refuse_lattice_keys(t, "reference_hopper");
  if (p.diameter_min_m != kReferenceDiameterMin || p.diameter_max_m != kReferenceDiameterMax)
    t.field("diameter_min")
        .fail("expected diameter_min = " + num(kReferenceDiameterMin) +
              " and diameter_max = " + num(kReferenceDiameterMax) +
              " m with particles.source = \"reference_hopper\" (gen_init.py's), got " +
              num(p.diameter_min_m) + " and " + num(p.diameter_max_m));
}

void read_lattice(const TableReader& t, const CaseConfig& c, ParticleSourceConfig& p) {
  p.region_min = t.get("region_min", Point{kAnyNumber, "m"});
  p.region_max = t.get("region_max", Point{kAnyNumber, "m"});
  require_ordered(p.region_min, p.region_max, "particles.region_min", t.field("region_max"));
  require_inside(p.region_min, c.domain_min, c.domain_max, t.field("region_min"));
  require_inside(p.region_max, c.domain_min, c.domain_max, t.field("region_max"));
  p.lattice_spacing_m = t.get("lattice_spacing", Number{kPositive, "m"});
  p.jitter_m = t.get("jitter", Number{kNonNegative, "m"});
  // Two neighbouring sites jittered towards each other must still leave the largest
  // particles apart, or the initial state starts with overlaps (huge forces).
  const double min_spacing = p.diameter_max_m + 2 * p.jitter_m;
  if (!(p.lattice_spacing_m > min_spacing))
    t.field("lattice_spacing")
        .expected("a spacing > particles.diameter_max + 2 * particles.jitter = " +
                      approx(min_spacing) + " m",
                  num(p.lattice_spacing_m));
  p.initial_velocity =
      t.get_optional("initial_velocity", Point{kAnyNumber, "m/s"}).value_or(Vec3::Zero());
  p.initial_angular_velocity =
      t.get_optional("initial_angular_velocity", Point{kAnyNumber, "rad/s"}).value_or(Vec3::Zero());
  p.seed = static_cast<std::uint64_t>(t.get("seed", Integer{0}));
}

ParticleSourceConfig read_particles(const TableReader& t, const CaseConfig& c) {
  ParticleSourceConfig p;
  // The contact grid indexes a rank's particles in 32 bits.
  constexpr std::int64_t kMaxParticles = std::numeric_limits<std::int32_t>::max();
  p.count = t.get("count", Integer{1, kMaxParticles});
  p.diameter_min_m = t.get("diameter_min", Number{kPositive, "m"});
  p.diameter_max_m = t.get("diameter_max", Number{kPositive, "m"});
  if (p.diameter_max_m < p.diameter_min_m)
    t.field("diameter_max")
        .expected("a diameter >= particles.diameter_min = " + num(p.diameter_min_m),
                  num(p.diameter_max_m));
  const std::string source =
      t.get_optional("source", Text{{"lattice", "file", "reference_hopper"}}).value_or("lattice");
  if (source != "file" && t.find("file"))
    t.field("file").fail("expected particles.source = \"file\" with a particles.file");
  if (source != "file" && t.find("max_initial_overlap"))
    t.field("max_initial_overlap")
        .fail("applies to particles.source = \"file\" only (generated particles never overlap)");
  if (source == "file") {
    p.source = ParticleSource::kFile;
    read_particle_file(t, p);
  } else if (source == "reference_hopper") {
    p.source = ParticleSource::kReferenceHopper;
    read_reference_hopper(t, p);
  } else {
    read_lattice(t, c, p);
  }
  p.layers = static_cast<int>(t.get("layers", Integer{1, std::numeric_limits<int>::max()}));
  return p;
}

// The contact grid is sized for the largest particle made, whose radius is at least
// diameter_min / 2, so its cells are at least that particle's contact cell wide.
void check_domain_cells(const TableReader& domain, const CaseConfig& c) {
  const double cell_m = contact_cell_size_m(0.5 * c.particles.diameter_min_m);
  std::array<double, 3> cells{};
  double total = 1;
  for (std::size_t a = 0; a < 3; ++a) {
    cells[a] = std::max(1.0, std::floor((c.domain_max[a] - c.domain_min[a]) / cell_m));
    total *= cells[a];
  }
  if (total > kMaxGridCells)
    domain.field("max").expected(
        "a domain of at most " + num(kMaxGridCells) +
            " contact cells of 1.0005 * particles.diameter_min = " + approx(cell_m) +
            " m (the contact grid counts its cells in 32 bits)",
        approx(cells[0]) + " x " + approx(cells[1]) + " x " + approx(cells[2]) + " cells");
  // Far from the origin a double no longer resolves a particle's steps (a lattice spacing
  // added to 1e17 leaves it unchanged): a billion cells out, it still resolves 1e-6 of a cell.
  constexpr double kMaxCellsFromOrigin = 1e9;
  const double reach_m = kMaxCellsFromOrigin * cell_m;
  for (const char* key : {"min", "max"})
    for (std::size_t a = 0; a < 3; ++a) {
      const double x = (std::string(key) == "min" ? c.domain_min : c.domain_max)[a];
      if (std::abs(x) > reach_m)
        domain.field(key).expected(
            "coordinates within " + num(kMaxCellsFromOrigin) + " contact cells (" +
                approx(reach_m) +
                " m) of the origin, where positions still resolve to 1e-6 of a cell",
            std::string(kAxisNames[a]) + " = " + num(x));
    }
}

// Face k of a box: axis k / 2, on the low side for even k. Vertices go counter-clockwise seen
// from outside, so each face's normal points out of the box (walls are two-sided anyway).
const std::vector<std::string> kBoxFaces = {"-x", "+x", "-y", "+y", "-z", "+z"};

std::vector<Vec3> box_face(const Vec3& lo, const Vec3& hi, std::size_t face) {
  const std::size_t k = face / 2;
  const std::size_t u = (k + 1) % 3;
  const std::size_t w = (k + 2) % 3;
  const bool high_side = face % 2 == 1;
  std::vector<Vec3> v(4, high_side ? hi : lo);
  const std::array<std::pair<double, double>, 4> uw = {
      {{lo[u], lo[w]}, {hi[u], lo[w]}, {hi[u], hi[w]}, {lo[u], hi[w]}}};
  for (std::size_t i = 0; i < 4; ++i) std::tie(v[i][u], v[i][w]) = uw[i];
  // e_u x e_w = +e_k: the order above faces +k; reverse it on the low side.
  if (!high_side) std::reverse(v.begin(), v.end());
  return v;
}

// The keys each wall type allows.
const std::vector<std::pair<std::string, std::vector<std::string>>> kWallTypes = {
    {"polygon", {"name", "type", "vertices", "remove_at"}},
    {"box", {"name", "type", "min", "max", "open", "remove_at"}},
    {"stl", {"name", "type", "file", "scale", "remove_at"}},
    {"hopper",
     {"name", "type", "orifice", "orifice_z", "section", "funnel_angle", "top", "lid", "box_min",
      "box_max", "gate", "gate_remove_at", "open_box_faces"}},
};

void read_polygon_wall(const TableReader& t, const std::string& name,
                       std::optional<double> remove_at, std::vector<WallConfig>& walls) {
  std::vector<Vec3> vertices = t.get("vertices", PointList{"m"});
  if (const auto defect = polygon_defect(vertices))
    t.field("vertices").fail("expected a planar convex polygon, but it " + *defect);
  walls.push_back({name, std::move(vertices), remove_at});
}

void read_box_wall(const TableReader& t, const Field& f, const std::string& name,
                   std::optional<double> remove_at, std::vector<WallConfig>& walls) {
  const Vec3 lo = t.get("min", Point{kAnyNumber, "m"});
  const Vec3 hi = t.get("max", Point{kAnyNumber, "m"});
  require_ordered(lo, hi, f.key + ".min", t.field("max"));
  const std::vector<std::string> open =
      t.get_optional("open", ChoiceList{kBoxFaces}).value_or(std::vector<std::string>{});
  if (open.size() == kBoxFaces.size())
    t.field("open").fail("all six faces are open: remove the wall instead");
  for (std::size_t face = 0; face < kBoxFaces.size(); ++face) {
    if (std::find(open.begin(), open.end(), kBoxFaces[face]) == open.end())
      walls.push_back({name + "." + kBoxFaces[face], box_face(lo, hi, face), remove_at});
  }
}

// A facet's wall is NAME.K; the file is found relative to the case file, as a user who keeps
// a case and its meshes together would expect from any working directory.
void read_stl_wall(const TableReader& t, const Field& f, const std::string& name,
                   std::optional<double> remove_at, std::vector<WallConfig>& walls) {
  const std::string file = t.get("file", Text{});
  const double scale = t.get_optional("scale", Number{kPositive}).value_or(1.0);
  const std::filesystem::path path =
      (std::filesystem::path(f.file).parent_path() / file).lexically_normal();
  try {
    std::vector<WallConfig> facets = read_ascii_stl(path.string(), name, remove_at, scale);
    walls.insert(walls.end(), std::make_move_iterator(facets.begin()),
                 std::make_move_iterator(facets.end()));
  } catch (const InputError& e) {
    t.field("file").fail(std::string("expected an ASCII STL file, but ") + e.what());
  }
}

void read_hopper_wall(const TableReader& t, const Field& f, const std::string& name,
                      std::vector<WallConfig>& walls) {
  HopperConfig h;
  h.name = name;
  h.orifice_m = t.get("orifice", Number{kPositive, "m"});
  h.orifice_z_m = t.get("orifice_z", Number{kAnyNumber, "m"});
  h.section_m = t.get("section", Number{kPositive, "m"});
  if (!(h.orifice_m < h.section_m))
    t.field("orifice").expected(
        "an orifice narrower than the section (" + f.key + ".section = " + num(h.section_m) + " m)",
        num(h.orifice_m));
  h.funnel_angle_deg = t.get("funnel_angle", Number{{0, 90, true, true}, "degrees"});
  h.top_z_m = t.get("top", Number{kAnyNumber, "m"});
  const double funnel_top = hopper_funnel_top_z(h);
  if (!(h.top_z_m > funnel_top))
    t.field("top").expected("a top above the funnel's upper edge at z = " + approx(funnel_top) +
                                " m (orifice_z + (section - orifice) / 2 * tan(funnel_angle))",
                            num(h.top_z_m));
  h.lid = t.get_optional("lid", Boolean{}).value_or(false);
  h.box_min = t.get("box_min", Point{kAnyNumber, "m"});
  h.box_max = t.get("box_max", Point{kAnyNumber, "m"});
  require_ordered(h.box_min, h.box_max, f.key + ".box_min", t.field("box_max"));
  // The box's ceiling is the orifice plane: a gap between them would let grains out sideways.
  if (h.box_max.z() != h.orifice_z_m)
    t.field("box_max").fail(
        "expected z = orifice_z = " + num(h.orifice_z_m) +
        " (the box's ceiling holds the orifice), got z = " + num(h.box_max.z()));
  const double a = 0.5 * h.orifice_m;
  for (std::size_t axis = 0; axis < 2; ++axis) {
    if (!(h.box_min[axis] < -a && h.box_max[axis] > a))
      t.field("box_max").fail(
          std::string("expected the orifice (") + kAxisNames[axis] + " in [" + num(-a) + ", " +
          num(a) + "] about the hopper's axis x = y = 0) strictly inside the box, but the box's " +
          kAxisNames[axis] + " is [" + num(h.box_min[axis]) + ", " + num(h.box_max[axis]) + "]");
  }
  // A gate either vanishes at a fixed time or, with gate = true alone, when [filling] says.
  h.gate_remove_at_s = t.get_optional("gate_remove_at", Number{kNonNegative, "s"});
  const std::optional<bool> gate = t.get_optional("gate", Boolean{});
  if (gate == false && h.gate_remove_at_s)
    t.field("gate").fail("gate = false contradicts " + f.key + ".gate_remove_at; remove one");
  h.gate = gate.value_or(h.gate_remove_at_s.has_value());
  h.open_box_faces =
      t.get_optional("open_box_faces", ChoiceList{kBoxFaces}).value_or(std::vector<std::string>{});
  std::vector<WallConfig> faces = hopper_walls(h);
  // Dimensions a hair apart (a box a nanometre wider than the orifice) can still leave a sliver.
  for (const WallConfig& w : faces)
    if (const auto defect = polygon_defect(w.vertices))
      f.fail("the generated face \"" + w.name + "\" " + *defect + "; check the dimensions");
  walls.insert(walls.end(), std::make_move_iterator(faces.begin()),
               std::make_move_iterator(faces.end()));
}

void read_wall(const Field& f, std::vector<WallConfig>& walls) {
  // The type decides which keys are allowed, so it is read first, from a reader that refuses
  // nothing; an unknown key is then reported with the allowed keys of this type.
  std::vector<std::string> type_names;
  for (const auto& [type, keys] : kWallTypes) type_names.push_back(type);
  std::vector<std::string> present;
  if (f.value.is_table())
    for (const auto& entry : f.value.as_table()) present.push_back(entry.first);
  const std::string type = TableReader(f, present).get("type", Text{type_names});
  const auto& keys = std::find_if(kWallTypes.begin(), kWallTypes.end(), [&](const auto& k) {
                       return k.first == type;
                     })->second;
  const TableReader t(f, keys);
  const std::string name = t.get("name", Text{});
  if (type == "hopper") return read_hopper_wall(t, f, name, walls);
  const std::optional<double> remove_at = t.get_optional("remove_at", Number{kNonNegative, "s"});
  if (type == "polygon") return read_polygon_wall(t, name, remove_at, walls);
  if (type == "box") return read_box_wall(t, f, name, remove_at, walls);
  read_stl_wall(t, f, name, remove_at, walls);
}

std::vector<WallConfig> read_walls(const TableReader& top) {
  std::vector<WallConfig> walls;
  const toml::value* list = top.find("walls");
  if (!list) return walls;
  const Field f = top.field("walls");
  if (!list->is_array()) f.expected("an array of tables [[walls]]", type_name(*list));
  std::map<std::string, std::size_t> first_use;  // wall name -> index of the [[walls]] entry
  for (std::size_t i = 0; i < list->as_array().size(); ++i) {
    const std::size_t before = walls.size();
    read_wall(f.element(i), walls);
    for (std::size_t w = before; w < walls.size(); ++w) {
      const auto [it, fresh] = first_use.emplace(walls[w].name, i);
      if (!fresh) {
        const Field wall = f.element(i);
        Field{wall.value.at("name"), wall.key + ".name", wall.file}.fail(
            "wall name \"" + walls[w].name + "\" is already used by walls[" +
            std::to_string(it->second) + "]");
      }
    }
  }
  return walls;
}

/// The [decomposition] table. Checks that depend on the rank count are left to the run
/// (rank_grid): the same case may run on any number of ranks.
DecompositionConfig read_decomposition(const TableReader& t, const CaseConfig& c) {
  DecompositionConfig d;  // absent keys keep these defaults
  if (const auto mode = t.get_optional("mode", Text{{"static", "dynamic"}}))
    d.mode = *mode == "static" ? DecompositionMode::kStatic : DecompositionMode::kDynamic;
  const auto axis = t.get_optional("axis", Text{{"x", "y", "z"}});
  if (axis) d.slab_axis = *axis == "x" ? 0 : *axis == "y" ? 1 : 2;
  if (const auto grid = t.get_optional("grid", AxisCounts{1, "ranks"})) {
    // Both would be two answers to one question; refusing beats silently ignoring one.
    if (axis)
      t.field("axis").fail(
          "give either decomposition.axis (slabs) or decomposition.grid (ranks along every "
          "axis), not both");
    const Field f = t.field("grid");
    // A box is never narrower than one contact cell: its ghosts are the particles within one
    // cell of its faces, and they must all come from its direct neighbours.
    const double cell_m = contact_cell_size_m(0.5 * c.particles.diameter_max_m);
    for (std::size_t a = 0; a < 3; ++a) {
      const double extent_m = c.domain_max[a] - c.domain_min[a];
      // The contact grid has at least one cell per axis, however narrow the domain.
      const double fit = std::max(1.0, std::floor(extent_m / cell_m));
      if (static_cast<double>((*grid)[a]) > fit)
        f.fail("expected at most " + num(fit) + " boxes along " + kAxisNames[a] + ", got " +
               std::to_string((*grid)[a]) + ": the domain is " + approx(extent_m) +
               " m wide along " + kAxisNames[a] + ", so only " + num(fit) +
               " boxes of at least one contact cell (1.0005 * particles.diameter_max = " +
               approx(cell_m) + " m) fit");
    }
    // MPI counts ranks in an int; this also makes the narrowing below exact.
    constexpr int kMaxRanks = std::numeric_limits<int>::max();
    const double product = static_cast<double>((*grid)[0]) * static_cast<double>((*grid)[1]) *
                           static_cast<double>((*grid)[2]);
    if (product > kMaxRanks)
      f.expected("at most " + std::to_string(kMaxRanks) + " ranks in all (x * y * z)",
                 num(product));
    d.grid = std::array<int, 3>{static_cast<int>((*grid)[0]), static_cast<int>((*grid)[1]),
                                static_cast<int>((*grid)[2])};
  }
  d.threshold_percent = t.get_optional("threshold_percent", Number{{0, 100, true, false}, "%"})
                            .value_or(d.threshold_percent);
  d.check_interval_steps = static_cast<int>(
      t.get_optional("check_interval_steps", Integer{1, std::numeric_limits<int>::max()})
          .value_or(d.check_interval_steps));
  if (const auto cost = t.get_optional("cost", Text{{"time", "contacts"}}))
    d.cost = *cost == "time" ? LoadCost::kTime : LoadCost::kContacts;
  d.reproducible = t.get_optional("reproducible", Boolean{}).value_or(d.reproducible);
  return d;
}

/// The [discharge] table; the plane must cut the domain, or nothing could ever pass it.
DischargeConfig read_discharge(const TableReader& t, const CaseConfig& c) {
  DischargeConfig d;
  d.plane_z_m = t.get("plane_z", Number{{c.domain_min.z(), c.domain_max.z(), true, true}, "m"});
  // One size, named for its shape: a side would be misread as a diameter and vice versa.
  if (t.find("orifice_side") && t.find("orifice_diameter"))
    t.field("orifice_diameter")
        .fail(
            "give either discharge.orifice_side (a square orifice) or "
            "discharge.orifice_diameter (a circular one), not both");
  if (t.find("orifice_diameter")) {
    d.orifice_shape = OrificeShape::kCircle;
    d.orifice_size_m = t.get("orifice_diameter", Number{kPositive, "m"});
  } else {
    d.orifice_size_m = t.get("orifice_side", Number{kPositive, "m"});
  }
  d.interval_s =
      t.get_optional("interval", Duration{c.time_step_s}).value_or(c.output.diagnostics_interval_s);
  d.packing_fraction =
      t.get_optional("packing_fraction", Number{{0, 1, true, true}}).value_or(d.packing_fraction);
  return d;
}

/// The [filling] table; the gate is checked against the walls once they are read.
FillingConfig read_filling(const TableReader& t, double time_step_s) {
  FillingConfig f;
  f.settled_kinetic_energy_j = t.get("settled_kinetic_energy", Number{kPositive, "J"});
  f.check_interval_s = t.get_optional("check_interval", Duration{time_step_s}).value_or(0.01);
  f.max_time_s = t.get("max_time", Duration{time_step_s});
  if (f.check_interval_s > f.max_time_s)
    t.field("check_interval")
        .expected("an interval <= filling.max_time = " + num(f.max_time_s) + " s",
                  num(f.check_interval_s));
  f.gate = t.get("gate", Text{});
  f.open_delay_s = t.get_optional("open_delay", Duration{time_step_s, true}).value_or(0.0);
  f.discharge_time_s = t.get("discharge_time", Duration{time_step_s});
  return f;
}

// The gate names walls (NAME or the faces NAME.*) that have no time of their own: it opens
// when the bed has settled, and a remove_at would be a second, contradicting answer.
void check_gate(const TableReader& t, const CaseConfig& c) {
  const std::string& gate = c.filling->gate;
  int found = 0;
  for (const WallConfig& w : c.walls) {
    if (w.name != gate && !w.name.starts_with(gate + ".")) continue;
    ++found;
    if (w.remove_at_s)
      t.field("gate").fail("wall \"" + w.name +
                           "\" has remove_at; a gate opened by filling must not (it opens "
                           "filling.open_delay after the bed has settled)");
  }
  if (found == 0)
    t.field("gate").fail("expected the name of a wall in [[walls]], got \"" + gate +
                         "\", which names none");
}

/// The [insitu] table. Built-in pipelines are names; anything ending in .py is a user script,
/// found relative to the case file like an STL mesh.
InsituConfig read_insitu(const TableReader& t, double time_step_s) {
  const std::vector<std::string> builtin = {"layers", "decomposition", "extracts"};
  InsituConfig in;
  if (!t.find("pipelines")) t.get("pipelines", Text{});  // reports the missing key
  const Field f = t.field("pipelines");
  require_array(f, "an array of pipeline names or script paths", 1,
                std::numeric_limits<std::size_t>::max());
  for (std::size_t i = 0; i < f.value.as_array().size(); ++i) {
    const Field item = f.element(i);
    const std::string name = Text{}.read(item);
    if (name.ends_with(".py")) {
      in.pipelines.push_back(
          (std::filesystem::path(item.file).parent_path() / name).lexically_normal().string());
      continue;
    }
    if (std::find(builtin.begin(), builtin.end(), name) == builtin.end())
      item.expected("one of " + join(builtin, true) + " or a script path ending in .py",
                    '"' + name + '"');
    if (std::find(in.pipelines.begin(), in.pipelines.end(), name) != in.pipelines.end())
      item.fail('"' + name + "\" is listed twice");
    in.pipelines.push_back(name);
  }
  in.interval_s = t.get_optional("interval", Duration{time_step_s});
  in.interval_steps = t.get_optional("interval_steps", Integer{1});
  if (in.interval_s && in.interval_steps)
    t.field("interval_steps")
        .fail("give either insitu.interval (simulated seconds) or insitu.interval_steps, not both");
  if (!in.interval_s && !in.interval_steps)
    t.get("interval", Duration{time_step_s});  // reports the missing cadence
  if (t.find("image_size")) {
    const Field sf = t.field("image_size");
    require_array(sf, "an array of 2 integers [width, height] >= 16 (pixels)", 2, 2);
    for (std::size_t k = 0; k < 2; ++k)
      in.image_size[k] = static_cast<int>(Integer{16, 16384}.read(sf.element(k)));
  }
  if (t.find("times_after_opening")) {
    const Field tf = t.field("times_after_opening");
    const Duration after{time_step_s, true};
    require_array(tf, "an array of ascending times after the gate opens, each " + after.expected(),
                  1, std::numeric_limits<std::size_t>::max());
    for (std::size_t k = 0; k < tf.value.as_array().size(); ++k) {
      const double at_s = after.read(tf.element(k));
      if (!in.times_after_opening_s.empty() && at_s <= in.times_after_opening_s.back())
        tf.element(k).expected("a time later than the one before it", num(at_s));
      in.times_after_opening_s.push_back(at_s);
    }
  }
  return in;
}

/// insitu.times_after_opening counts from the gate's opening, so it needs a [filling] whose
/// discharge reaches the last of them.
void check_insitu_times(const TableReader& insitu, const CaseConfig& c) {
  const std::vector<double>& times = c.insitu->times_after_opening_s;
  if (times.empty()) return;
  const Field f = insitu.field("times_after_opening");
  if (!c.filling) f.fail("counts from the gate's opening, so the case needs a [filling] table");
  if (times.back() > c.filling->discharge_time_s)
    f.fail("the last time, " + num(times.back()) + " s, is after the run ends (" +
           "filling.discharge_time = " + num(c.filling->discharge_time_s) + " s)");
}

/// Refuses a time step above the Rayleigh bound of the smallest particle, unless allowed.
void check_time_step(const TableReader& time, const CaseConfig& c) {
  const double rayleigh_s = rayleigh_time_s(c.particles.diameter_min_m / 2, c.particle_material);
  const double fraction = max_time_step_rayleigh_fraction(c.integrator);
  const double bound_s = fraction * rayleigh_s;
  if (c.time_step_s <= bound_s || c.allow_large_time_step) return;
  const char* integrator = c.integrator == IntegratorKind::kGear5 ? "gear5" : "velocity_verlet";
  time.field("step").fail("expected a step <= " + approx(bound_s) + " s = " + num(fraction) +
                          " * T_R for " + integrator + ", where T_R = " + approx(rayleigh_s) +
                          " s is the Rayleigh time of the smallest particle (radius " +
                          num(c.particles.diameter_min_m / 2) + " m, materials.particle), got " +
                          num(c.time_step_s) +
                          " s; lower time.step or set time.allow_large_step = true");
}

// toml11 formats a syntax error over several lines ("[error] toml::parse_x: what", the source
// line, an underline with a hint); keep the text and the hint, on one line.
std::string one_line_syntax_error(const std::string& what) {
  std::istringstream lines(what);
  std::string text;
  std::getline(lines, text);
  if (text.starts_with("[error] ")) text.erase(0, 8);
  if (text.starts_with("toml::") && text.find(": ") != std::string::npos)
    text.erase(0, text.find(": ") + 2);
  std::string line;
  std::string hint;
  while (std::getline(lines, line)) {
    const std::size_t bar = line.find('|');
    if (bar == std::string::npos || line.find_first_not_of(' ') != bar) continue;
    const std::size_t mark = line.find_first_not_of(' ', bar + 1);
    if (mark == std::string::npos || (line[mark] != '^' && line[mark] != '~')) continue;
    const std::size_t start = line.find_first_not_of("^~- ", mark);
    if (start != std::string::npos) hint = line.substr(start);
  }
  return hint.empty() ? text : text + " (" + hint + ")";
}

toml::value parse_file(const std::filesystem::path& path, const std::string& file) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw InputError(file + ": cannot read the case file: " +
                     (std::filesystem::exists(path, ec) ? "not a regular file" : "no such file"));
  const std::uintmax_t bytes = std::filesystem::file_size(path, ec);
  if (!ec && bytes > kMaxCaseFileBytes)
    throw InputError(file + ": expected a case file of at most " +
                     std::to_string(kMaxCaseFileBytes) + " bytes, got " + std::to_string(bytes));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(file + ": cannot open the case file");
  // Read at most one byte past the bound: the file may grow between the size and the read.
  std::string text(kMaxCaseFileBytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<std::size_t>(in.gcount()));
  if (text.size() > kMaxCaseFileBytes)
    throw InputError(file + ": expected a case file of at most " +
                     std::to_string(kMaxCaseFileBytes) + " bytes");
  check_case_text(text, file);
  std::istringstream parsed(text);
  try {
    return toml::parse(parsed, file);
  } catch (const toml::syntax_error& e) {
    throw InputError(file + ":" + std::to_string(e.location().line()) +
                     ": TOML syntax error: " + one_line_syntax_error(e.what()));
  } catch (const std::exception& e) {
    throw InputError(file + ": cannot parse the case file: " + one_line_syntax_error(e.what()));
  }
}

// [output]: the progress and diagnostics cadences, and the checkpoints'.
OutputConfig read_output(const TableReader& output, double time_step_s) {
  OutputConfig o;
  o.progress_interval_s = output.get("progress_interval", Duration{time_step_s});
  o.diagnostics_interval_s = output.get_optional("diagnostics_interval", Duration{time_step_s})
                                 .value_or(o.progress_interval_s);
  o.checkpoint_interval_s = output.get_optional("checkpoint_interval", Duration{time_step_s});
  if (const auto keep = output.get_optional("checkpoint_keep", Integer{1, 1000000}))
    o.checkpoint_keep = static_cast<int>(*keep);
  return o;
}

}  // namespace

std::optional<std::string> polygon_defect(const std::vector<Vec3>& v) {
  const std::size_t n = v.size();
  if (n < 3) return "has " + std::to_string(n) + " vertices, at least 3 are needed";
  const auto vertex = [](std::size_t k) { return "vertices[" + std::to_string(k) + "]"; };
  // The tests below compare with NaN as false: a vertex at infinity would pass them all.
  for (std::size_t k = 0; k < n; ++k)
    if (!v[k].allFinite()) return "has a vertex that is not a finite point: " + vertex(k);
  Vec3 centre = Vec3::Zero();
  for (const Vec3& p : v) centre += p;
  centre /= static_cast<double>(n);
  double size = 0;
  for (const Vec3& p : v) size = std::max(size, (p - centre).norm());
  if (!std::isfinite(size * size)) return "is too large to measure in double precision";

  // Tolerances scale with the polygon, so millimetre and metre walls are judged alike.
  for (std::size_t k = 0; k < n; ++k) {
    if ((v[(k + 1) % n] - v[k]).norm() <= 1e-9 * size)
      return "has coincident vertices " + vertex(k) + " and " + vertex((k + 1) % n);
  }
  Vec3 area = Vec3::Zero();  // Newell's method: twice the vector area, robust when non-planar
  for (std::size_t k = 0; k < n; ++k) area += (v[k] - centre).cross(v[(k + 1) % n] - centre);
  if (area.norm() <= 1e-9 * size * size) return "has zero area (its vertices are collinear)";
  const Vec3 normal = area.normalized();

  // No one vertex is to blame: a corner lifted off a square tilts the mean plane, leaving all
  // four equally far from it. So report the largest distance.
  double off_plane = 0;
  for (const Vec3& p : v) off_plane = std::max(off_plane, std::abs((p - centre).dot(normal)));
  const double plane_tolerance = 1e-6 * size;
  if (off_plane > plane_tolerance)
    return "is not coplanar: its vertices are up to " + approx(off_plane) +
           " m off their mean plane (tolerance " + approx(plane_tolerance) + " m)";
  // Convex and simple: it turns the same way at every vertex, once around in total.
  double turning = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3 in = v[k] - v[(k + n - 1) % n];
    const Vec3 out = v[(k + 1) % n] - v[k];
    const double sine = in.cross(out).dot(normal);
    if (sine < -1e-9 * in.norm() * out.norm())
      return "is not convex: it turns the other way at " + vertex(k);
    turning += std::atan2(sine, in.dot(out));
  }
  if (std::abs(turning - 2 * std::numbers::pi) > 1e-6)
    return "is not convex: its edges cross or fold back";
  return std::nullopt;
}

CaseConfig read_case_file(const std::filesystem::path& path) {
  const std::string file = path.string();
  const toml::value root = parse_file(path, file);
  const TableReader top(
      Field{root, "", file, false},
      {"case", "time", "domain", "physics", "materials", "contacts", "particles", "output",
       "decomposition", "neighbours", "walls", "discharge", "filling", "insitu"});
  CaseConfig c;
  c.source_path = file;
  c.name = top.table("case", {"name"}).get("name", Text{});

  const std::optional<TableReader> filling =
      top.optional_table("filling", {"settled_kinetic_energy", "check_interval", "max_time", "gate",
                                     "open_delay", "discharge_time"});
  const TableReader time = top.table("time", {"step", "end", "integrator", "allow_large_step"});
  read_time(time, c, filling.has_value());

  const TableReader domain = top.table("domain", {"min", "max"});
  c.domain_min = domain.get("min", Point{kAnyNumber, "m"});
  c.domain_max = domain.get("max", Point{kAnyNumber, "m"});
  require_ordered(c.domain_min, c.domain_max, "domain.min", domain.field("max"));

  c.gravity = top.table("physics", {"gravity"}).get("gravity", Point{kAnyNumber, "m/s^2"});

  read_materials(top, c);

  c.particles = read_particles(
      top.table("particles",
                {"count", "diameter_min", "diameter_max", "source", "file", "region_min",
                 "region_max", "lattice_spacing", "jitter", "initial_velocity",
                 "initial_angular_velocity", "seed", "layers", "max_initial_overlap"}),
      c);
  check_domain_cells(domain, c);
  c.output = read_output(top.table("output", {"progress_interval", "diagnostics_interval",
                                              "checkpoint_interval", "checkpoint_keep"}),
                         c.time_step_s);
  if (const auto decomposition =
          top.optional_table("decomposition", {"mode", "axis", "grid", "threshold_percent",
                                               "check_interval_steps", "cost", "reproducible"}))
    c.decomposition = read_decomposition(*decomposition, c);
  if (const auto neighbours = top.optional_table("neighbours", {"skin"}))
    c.neighbours.skin_m = neighbours->get("skin", Number{kNonNegative, "m"});
  if (const auto discharge = top.optional_table(
          "discharge",
          {"plane_z", "orifice_side", "orifice_diameter", "interval", "packing_fraction"}))
    c.discharge = read_discharge(*discharge, c);
  const std::optional<TableReader> insitu = top.optional_table(
      "insitu", {"pipelines", "interval", "interval_steps", "image_size", "times_after_opening"});
  if (insitu) c.insitu = read_insitu(*insitu, c.time_step_s);
  c.walls = read_walls(top);
  if (filling) {
    c.filling = read_filling(*filling, c.time_step_s);
    check_gate(*filling, c);
    c.end_time_s = c.filling->max_time_s + c.filling->open_delay_s + c.filling->discharge_time_s;
  }
  if (insitu) check_insitu_times(*insitu, c);
  check_time_step(time, c);
  return c;
}

}  // namespace grainflow
