#include "engine/hopper_geometry.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace grainflow {
namespace {

// Corners of the square of half-width h at height z, counter-clockwise seen from above.
std::array<Vec3, 4> square(double h, double z) {
  return {Vec3(-h, -h, z), Vec3(h, -h, z), Vec3(h, h, z), Vec3(-h, h, z)};
}

// Edge k of square() runs from corner k to corner k + 1 and lies on this side.
constexpr std::array<const char*, 4> kEdgeSide = {"-y", "+x", "+y", "-x"};
// The order faces are listed in, as the box wall lists them.
constexpr std::array<int, 4> kEdgeOfSide = {3, 1, 0, 2};  // -x, +x, -y, +y

// Rectangle [x0, x1] x [y0, y1] in the plane z.
std::vector<Vec3> rectangle_xy(double x0, double x1, double y0, double y1, double z) {
  return {Vec3(x0, y0, z), Vec3(x1, y0, z), Vec3(x1, y1, z), Vec3(x0, y1, z)};
}

bool is_open(const HopperConfig& h, const char* face) {
  return std::find(h.open_box_faces.begin(), h.open_box_faces.end(), face) !=
         h.open_box_faces.end();
}

}  // namespace

double hopper_funnel_top_z(const HopperConfig& h) {
  const double angle_rad = h.funnel_angle_deg * std::numbers::pi / 180;
  return h.orifice_z_m + 0.5 * (h.section_m - h.orifice_m) * std::tan(angle_rad);
}

double hopper_gate_side(const HopperConfig& h) {
  return 1.5 * h.orifice_m;
}

std::vector<WallConfig> hopper_walls(const HopperConfig& h) {
  const double a = 0.5 * h.orifice_m;
  const double z0 = h.orifice_z_m;
  const double zf = hopper_funnel_top_z(h);
  // The funnel's upper edge and the section's lower edge are the same corners, so the faces
  // meet without a gap or a step (the same for the rim and the funnel's lower edge).
  const std::array<Vec3, 4> rim = square(a, z0);
  const std::array<Vec3, 4> shoulder = square(0.5 * h.section_m, zf);
  const std::array<Vec3, 4> top = square(0.5 * h.section_m, h.top_z_m);

  std::vector<WallConfig> walls;
  const auto add = [&](const std::string& suffix, std::vector<Vec3> vertices,
                       std::optional<double> remove_at_s = std::nullopt) {
    walls.push_back({h.name + "." + suffix, std::move(vertices), remove_at_s});
  };
  for (const int k : kEdgeOfSide) {
    const int j = (k + 1) % 4;
    add(std::string("funnel.") + kEdgeSide[k], {rim[k], rim[j], shoulder[j], shoulder[k]});
  }
  for (const int k : kEdgeOfSide) {
    const int j = (k + 1) % 4;
    add(std::string("section.") + kEdgeSide[k], {shoulder[k], shoulder[j], top[j], top[k]});
  }
  if (h.lid) add("lid", {top.begin(), top.end()});

  const Vec3& lo = h.box_min;
  const Vec3& hi = h.box_max;
  if (!is_open(h, "-x"))
    add("box.-x", {{lo.x(), lo.y(), lo.z()},
                   {lo.x(), hi.y(), lo.z()},
                   {lo.x(), hi.y(), hi.z()},
                   {lo.x(), lo.y(), hi.z()}});
  if (!is_open(h, "+x"))
    add("box.+x", {{hi.x(), lo.y(), lo.z()},
                   {hi.x(), hi.y(), lo.z()},
                   {hi.x(), hi.y(), hi.z()},
                   {hi.x(), lo.y(), hi.z()}});
  if (!is_open(h, "-y"))
    add("box.-y", {{lo.x(), lo.y(), lo.z()},
                   {hi.x(), lo.y(), lo.z()},
                   {hi.x(), lo.y(), hi.z()},
                   {lo.x(), lo.y(), hi.z()}});
  if (!is_open(h, "+y"))
    add("box.+y", {{lo.x(), hi.y(), lo.z()},
                   {hi.x(), hi.y(), lo.z()},
                   {hi.x(), hi.y(), hi.z()},
                   {lo.x(), hi.y(), hi.z()}});
  if (!is_open(h, "-z")) add("box.-z", rectangle_xy(lo.x(), hi.x(), lo.y(), hi.y(), lo.z()));
  if (!is_open(h, "+z")) {
    // The ceiling minus the orifice, as four convex strips: two full-depth ones beside the
    // orifice along x, two between them in front of and behind it.
    add("ceiling.-x", rectangle_xy(lo.x(), -a, lo.y(), hi.y(), z0));
    add("ceiling.+x", rectangle_xy(a, hi.x(), lo.y(), hi.y(), z0));
    add("ceiling.-y", rectangle_xy(-a, a, lo.y(), -a, z0));
    add("ceiling.+y", rectangle_xy(-a, a, a, hi.y(), z0));
  }
  if (h.gate) {
    const std::array<Vec3, 4> gate = square(0.5 * hopper_gate_side(h), z0);
    add("gate", {gate.begin(), gate.end()}, h.gate_remove_at_s);
  }
  return walls;
}

}  // namespace grainflow
