#pragma once
// Fixed frictional walls: finite planar convex polygons, optionally removed at a given time.
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "engine/case_config.hpp"
#include "engine/vec3.hpp"

namespace grainflow {

/// Nearest point of a wall to a particle centre, and whether it lies inside the face
/// (not on an edge or a corner, where two walls may share the contact).
struct WallPoint {
  Vec3 point;
  bool on_face_interior;
};

/// One convex polygon. Walls are two-sided: a particle is pushed away from the face it is on.
class PolygonWall {
 public:
  /// `vertices` must be coplanar and convex (the case reader checks); order is either winding.
  PolygonWall(std::string name, std::vector<Vec3> vertices, std::optional<double> remove_at_s);

  WallPoint closest_point(const Vec3& p) const;
  /// Signed distance of p from the wall's plane; the wall is at least |that| away.
  double plane_distance(const Vec3& p) const { return (p - vertices_[0]).dot(normal_); }
  double distance(const Vec3& p) const { return (closest_point(p).point - p).norm(); }
  bool present_at(double t_s) const { return !remove_at_s_ || t_s < *remove_at_s_; }

  const std::string& name() const { return name_; }
  const std::vector<Vec3>& vertices() const { return vertices_; }
  const Vec3& normal() const { return normal_; }
  std::optional<double> remove_at_s() const { return remove_at_s_; }
  /// Makes the wall a gate that vanishes at t_s (a gate opened when the bed has settled).
  void set_remove_at_s(double t_s) { remove_at_s_ = t_s; }
  Vec3 bounding_min() const;
  Vec3 bounding_max() const;

 private:
  std::string name_;
  std::vector<Vec3> vertices_;
  std::vector<Vec3> edge_inward_;  // in-plane unit normal of edge k, pointing into the polygon
  Vec3 normal_;
  double edge_tolerance_ = 0;  // m: closer than this to an edge counts as on it
  std::optional<double> remove_at_s_;
};

/// Builds the walls of a case.
std::vector<PolygonWall> make_walls(const std::vector<WallConfig>& configs);

}  // namespace grainflow
