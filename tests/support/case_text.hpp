#pragma once
// The text of a valid case file in the reference hopper's domain, for tests of wall types.
#include <string>

namespace grainflow::testing {

/// Every table but [[walls]]: the paper's material, 10 spheres high in the reference hopper's
/// domain (x, y in [-0.08, 0.08], z in [-0.005, 0.34]). Append the walls under test.
inline std::string reference_box_case_text(const std::string& name) {
  return "[case]\nname = \"" + name + "\"\n\n" + R"([time]
step = 3.0e-5
end = 0.1
integrator = "velocity_verlet"

[domain]
min = [-0.08, -0.08, -0.005]
max = [0.08, 0.08, 0.34]

[physics]
gravity = [0.0, 0.0, -9.81]

[materials.particle]
youngs_modulus = 1.0e6
poisson_ratio = 0.3
density = 2500.0
restitution = 0.5
friction = 0.4

[materials.wall]
youngs_modulus = 1.0e6
poisson_ratio = 0.3
density = 2500.0
restitution = 0.5
friction = 0.4

[particles]
count = 10
diameter_min = 1.95e-3
diameter_max = 2.35e-3
region_min = [-0.04, -0.04, 0.2]
region_max = [0.04, 0.04, 0.3]
lattice_spacing = 2.5e-3
jitter = 0.07e-3
seed = 1
layers = 1

[output]
progress_interval = 0.05

)";
}

}  // namespace grainflow::testing
