#pragma once
// Walls from an ASCII STL file (CAD geometry): one triangular wall per facet.
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "engine/case_config.hpp"

namespace grainflow {

/// Reads the facets of the ASCII STL file `path` (one or more `solid ... endsolid` blocks;
/// keywords in any case, separated by any whitespace) as triangular walls named
/// `name_prefix.K`, K the facet's 0-based index in the file. Coordinates are multiplied by
/// `scale` (> 0; 0.001 for a file in millimetres); the facet normals are ignored (walls are
/// two-sided). Facets of zero area are skipped; their number goes to `degenerate_facets` when
/// given. Throws InputError "PATH:LINE: what" when the file is missing, not ASCII STL (e.g.
/// binary STL), holds a bad number or a facet without exactly 3 vertices, or has no facet.
std::vector<WallConfig> read_ascii_stl(const std::string& path, const std::string& name_prefix,
                                       std::optional<double> remove_at_s, double scale,
                                       std::size_t* degenerate_facets = nullptr);

}  // namespace grainflow
