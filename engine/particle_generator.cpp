#include "engine/particle_generator.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>

#include "engine/errors.hpp"
#include "engine/initial_overlap.hpp"
#include "engine/lammps_data.hpp"
#include "engine/reference_lattice.hpp"

namespace grainflow {

namespace {
std::string percent(double fraction) {
  std::array<char, 32> buf{};
  std::snprintf(buf.data(), buf.size(), "%.3g %%", 100 * fraction);
  return buf.data();
}

// `lines`: each particle's line in its file (read_lammps_data), so that the pair can be found.
std::string describe(const Overlap& o, const std::vector<int>& lines) {
  std::array<char, 64> depth{};
  std::snprintf(depth.data(), depth.size(), "%.4g m", o.depth_m);
  return "atoms " + std::to_string(o.id_a) + " (line " + std::to_string(lines.at(o.index_a)) +
         ") and " + std::to_string(o.id_b) + " (line " + std::to_string(lines.at(o.index_b)) +
         ") overlap by " + depth.data() + ", " + percent(o.fraction()) + " of the smaller radius";
}

// Sites keep this far from the region's faces, so no jittered sphere sticks out of it.
double lattice_margin(const ParticleSourceConfig& s) {
  return 0.5 * s.diameter_max_m + s.jitter_m;
}

// Lattice sites of one horizontal layer at height z, in random order.
std::vector<Vec3> layer_sites(const ParticleSourceConfig& s, double z, std::mt19937_64& rng) {
  std::vector<Vec3> sites;
  const double margin = lattice_margin(s);
  for (double y = s.region_min.y() + margin; y <= s.region_max.y() - margin;
       y += s.lattice_spacing_m)
    for (double x = s.region_min.x() + margin; x <= s.region_max.x() - margin;
         x += s.lattice_spacing_m)
      sites.emplace_back(x, y, z);
  std::shuffle(sites.begin(), sites.end(), rng);
  return sites;
}
// Lowest and highest centre of all particles, m (the layers' range).
struct HeightRange {
  double lo_m = std::numeric_limits<double>::infinity();
  double hi_m = -std::numeric_limits<double>::infinity();
  void add(double z_m) {
    lo_m = std::min(lo_m, z_m);
    hi_m = std::max(hi_m, z_m);
  }
};

// Sites of the region, counted by the very loops that make them (so rounding in the running
// coordinates cannot make the count differ), up to `needed`: the count, or fewer if fewer fit.
std::int64_t lattice_sites_up_to(const ParticleSourceConfig& s, std::int64_t needed) {
  const double margin = lattice_margin(s);
  std::int64_t per_layer = 0;
  for (double y = s.region_min.y() + margin; y <= s.region_max.y() - margin && per_layer < needed;
       y += s.lattice_spacing_m)
    for (double x = s.region_min.x() + margin; x <= s.region_max.x() - margin && per_layer < needed;
         x += s.lattice_spacing_m)
      ++per_layer;
  std::int64_t sites = 0;
  for (double z = s.region_min.z() + margin;
       z <= s.region_max.z() - margin && sites < needed && per_layer > 0; z += s.lattice_spacing_m)
    sites += per_layer;
  return std::min(sites, needed);
}

// The share's lattice particles: every rank draws the whole random stream, so its particles
// are the ones a single rank would make.
std::vector<ParticleSpec> lattice_particles(const CaseConfig& config, ParticleShare share,
                                            HeightRange& heights) {
  const ParticleSourceConfig& s = config.particles;
  std::mt19937_64 rng(s.seed);
  std::uniform_real_distribution<double> diameter(s.diameter_min_m, s.diameter_max_m);
  std::uniform_real_distribution<double> jitter(-s.jitter_m, s.jitter_m);
  const double margin = lattice_margin(s);

  const std::int64_t sites = lattice_sites_up_to(s, s.count);
  if (sites < s.count)
    throw InputError(config.source_path + ": particles.count = " + std::to_string(s.count) +
                     " does not fit: the region holds " + std::to_string(sites) +
                     " lattice sites at particles.lattice_spacing; enlarge particles.region_min/"
                     "region_max or lower the count");
  std::vector<ParticleSpec> out;
  out.reserve(static_cast<std::size_t>(share.first(s.count, share.rank + 1) -
                                       share.first(s.count, share.rank)));
  std::int64_t made = 0;
  for (double z = s.region_min.z() + margin; z <= s.region_max.z() - margin && made < s.count;
       z += s.lattice_spacing_m) {
    for (const Vec3& site : layer_sites(s, z, rng)) {
      if (made == s.count) break;
      ParticleSpec p;
      p.id = static_cast<std::uint64_t>(made + 1);
      p.radius_m = 0.5 * diameter(rng);
      p.density_kg_m3 = config.particle_material.density_kg_m3;
      p.position = site + Vec3(jitter(rng), jitter(rng), jitter(rng));
      p.velocity = s.initial_velocity;
      p.angular_velocity = s.initial_angular_velocity;
      heights.add(p.position.z());
      if (share.holds(made++, s.count)) out.push_back(p);
    }
  }
  if (made < s.count) throw std::logic_error("lattice_particles: fewer sites than counted");
  return out;
}

// Keeps the share's particles of all of them, in their order, and frees the rest.
void keep_share(std::vector<ParticleSpec>& particles, ParticleShare share) {
  std::size_t kept = 0;
  for (std::size_t k = 0; k < particles.size(); ++k)
    if (share.holds(static_cast<std::int64_t>(k), std::ssize(particles)))
      particles[kept++] = particles[k];
  particles.resize(kept);
  particles.shrink_to_fit();
}

// Layers by height, equal slices between the lowest and the highest centre of all particles.
void assign_layers(std::vector<ParticleSpec>& particles, int layers, HeightRange heights) {
  const double z_lo = heights.lo_m, z_hi = heights.hi_m;
  const double slice = (z_hi - z_lo) / layers;
  for (ParticleSpec& p : particles)
    p.layer =
        slice > 0 ? std::min(layers - 1, static_cast<int>((p.position.z() - z_lo) / slice)) : 0;
}

// A file's particles must be the ones the case describes: its sizes set the time step check
// and the contact grid, its density the material.
void check_file_particles(const CaseConfig& config, const std::vector<ParticleSpec>& particles,
                          const std::vector<int>& lines) {
  const ParticleSourceConfig& s = config.particles;
  const std::string file = s.data_file;
  if (std::ssize(particles) != s.count)
    throw InputError(config.source_path + ": particles.count = " + std::to_string(s.count) +
                     ", but " + file + " holds " + std::to_string(particles.size()) + " atoms");
  // The file prints diameters to 7 significant digits.
  constexpr double kPrinted = 1e-6;
  for (const ParticleSpec& p : particles) {
    const double d = 2 * p.radius_m;
    if (d < s.diameter_min_m * (1 - kPrinted) || d > s.diameter_max_m * (1 + kPrinted))
      throw InputError(config.source_path + ": particles.diameter_min/diameter_max: atom " +
                       std::to_string(p.id) + " of " + file + " has diameter " + std::to_string(d) +
                       " m, outside [" + std::to_string(s.diameter_min_m) + ", " +
                       std::to_string(s.diameter_max_m) + "]");
    if (std::abs(p.density_kg_m3 - config.particle_material.density_kg_m3) >
        kPrinted * config.particle_material.density_kg_m3)
      throw InputError(config.source_path + ": materials.particle.density = " +
                       std::to_string(config.particle_material.density_kg_m3) + ", but atom " +
                       std::to_string(p.id) + " of " + file + " has density " +
                       std::to_string(p.density_kg_m3));
  }
  const std::optional<Overlap> deepest = deepest_overlap(particles);
  if (deepest && deepest->fraction() > s.max_initial_overlap)
    throw InputError(config.source_path + ": particles.max_initial_overlap: " + file + ": " +
                     describe(*deepest, lines) + "; expected at most " +
                     percent(s.max_initial_overlap) +
                     " (move them apart, or raise particles.max_initial_overlap)");
}
}  // namespace

std::string initial_overlap_note(const CaseConfig& config) {
  const ParticleSourceConfig& s = config.particles;
  if (s.source != ParticleSource::kFile) return "";
  std::vector<int> lines;
  const std::optional<Overlap> deepest = deepest_overlap(read_lammps_data(s.data_file, &lines));
  if (!deepest) return s.data_file + ": no two atoms overlap";
  return s.data_file + ": deepest overlap: " + describe(*deepest, lines) +
         ", within particles.max_initial_overlap = " + percent(s.max_initial_overlap);
}

std::vector<ParticleSpec> generate_particles(const CaseConfig& config) {
  return generate_particles(config, ParticleShare{});
}

std::vector<ParticleSpec> generate_particles(const CaseConfig& config, ParticleShare share) {
  std::vector<ParticleSpec> particles;
  HeightRange heights;
  switch (config.particles.source) {
    case ParticleSource::kLattice:
      particles = lattice_particles(config, share, heights);
      break;
    case ParticleSource::kFile: {
      std::vector<int> lines;
      try {
        particles = read_lammps_data(config.particles.data_file, &lines);
      } catch (const InputError& e) {
        throw InputError(config.source_path + ": particles.file: " + e.what());
      }
      check_file_particles(config, particles, lines);
      for (ParticleSpec& p : particles) p.density_kg_m3 = config.particle_material.density_kg_m3;
      break;
    }
    case ParticleSource::kReferenceHopper:
      try {
        particles = reference_hopper_lattice(config.particles.count,
                                             config.particle_material.density_kg_m3);
      } catch (const InputError& e) {
        throw InputError(config.source_path + ": " + e.what());
      }
      break;
  }
  if (config.particles.source != ParticleSource::kLattice) {
    for (const ParticleSpec& p : particles) heights.add(p.position.z());
    keep_share(particles, share);
  }
  assign_layers(particles, config.particles.layers, heights);
  return particles;
}

}  // namespace grainflow
