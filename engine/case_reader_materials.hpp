#pragma once
// The case file's [materials] and [contacts] tables (docs/case_file.md, "Materials and
// contacts"). Internal to the case reader.
#include "engine/case_config.hpp"
#include "engine/case_fields.hpp"

namespace grainflow::case_fields {

/// Reads [materials.particle], [materials.wall] and the optional [contacts] table into `c`.
void read_materials(const TableReader& top, CaseConfig& c);

}  // namespace grainflow::case_fields
