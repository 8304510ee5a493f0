#pragma once
// The walls of a square hopper: a vertical section over a four-sided funnel, ending in a square
// orifice above a collecting box, generated from its dimensions instead of read from CAD.
#include <optional>
#include <string>
#include <vector>

#include "engine/case_config.hpp"
#include "engine/vec3.hpp"

namespace grainflow {

/// Dimensions of a square hopper whose axis is the z axis (x = y = 0). SI units.
struct HopperConfig {
  std::string name;
  double orifice_m = 0;         ///< side of the square orifice
  double orifice_z_m = 0;       ///< height of the orifice plane (the box's ceiling)
  double section_m = 0;         ///< side of the square vertical section, > orifice_m
  double funnel_angle_deg = 0;  ///< funnel walls from horizontal, in (0, 90)
  double top_z_m = 0;           ///< top of the vertical section, above the funnel
  bool lid = false;             ///< close the top of the section
  Vec3 box_min = Vec3::Zero();  ///< the collecting box; box_max.z() == orifice_z_m
  Vec3 box_max = Vec3::Zero();
  bool gate = false;                        ///< a gate closes the orifice (see below)
  std::optional<double> gate_remove_at_s;   ///< the gate vanishes then (absent: [filling] opens it)
  std::vector<std::string> open_box_faces;  ///< among -x +x -y +y -z +z, as for a box wall
};

/// Height of the funnel's upper edge, where the vertical section begins.
double hopper_funnel_top_z(const HopperConfig& h);

/// Side of the square gate: the orifice with a margin of a quarter of its side all round
/// (60 mm for a 40 mm orifice, as the peers' plug), so its edges lie on the box's ceiling.
double hopper_gate_side(const HopperConfig& h);

/// The faces, each a convex planar polygon: funnel `NAME.funnel.S` (4 trapezoids), section
/// `NAME.section.S` (4 rectangles), `NAME.lid` if lid, box `NAME.box.F` for the closed faces
/// among -x +x -y +y -z, its ceiling `NAME.ceiling.S` (4 rectangles around the orifice) unless
/// "+z" is open, and `NAME.gate` if gate. S is the side -x +x -y +y. Expects
/// dimensions the case reader accepted (orifice inside the section and the box, angle in
/// (0, 90), top above the funnel).
std::vector<WallConfig> hopper_walls(const HopperConfig& h);

}  // namespace grainflow
