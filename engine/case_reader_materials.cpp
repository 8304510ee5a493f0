#include "engine/case_reader_materials.hpp"

#include <optional>
#include <string>
#include <vector>

namespace grainflow::case_fields {

namespace {
// e = 0 would make ln e infinite in the damping coefficient.
constexpr Range kRestitution{0, 1, true, false};

MaterialConfig read_material(const TableReader& t) {
  MaterialConfig m;
  m.youngs_modulus_pa = t.get("youngs_modulus", Number{kPositive, "Pa"});
  // nu = 0.5 is incompressible: the shear modulus formula G = E / (2 (1 + nu)) still holds,
  // but 1 - nu^2 terms and Hertz theory assume a compressible solid.
  m.poisson_ratio = t.get("poisson_ratio", Number{{0, 0.5, false, true}});
  m.density_kg_m3 = t.get("density", Number{kPositive, "kg/m^3"});
  m.restitution = t.get("restitution", Number{kRestitution});
  m.friction = t.get("friction", Number{kNonNegative});
  return m;
}

TangentialModel tangential_model(const std::string& name) {
  if (name == "mindlin_force") return TangentialModel::kMindlinForce;
  if (name == "mindlin_rescale") return TangentialModel::kMindlinRescale;
  if (name == "mindlin_rescale_force") return TangentialModel::kMindlinRescaleForce;
  return TangentialModel::kHistory;
}

// Elastic constants stay the materials' (E*, G* follow from both); restitution and friction of
// the particle–wall pair are a property of the pair, which no mean of two materials gives.
ContactsConfig read_contacts(const TableReader& t) {
  ContactsConfig k;
  k.tangential = tangential_model(
      t.get_optional("tangential",
                     Text{{"history", "mindlin_force", "mindlin_rescale", "mindlin_rescale_force"}})
          .value_or("history"));
  k.rolling = t.get_optional("rolling", Text{{"none", "epsd2"}}).value_or("none") == "epsd2"
                  ? RollingModel::kEpsd2
                  : RollingModel::kNone;
  // The coefficient is required with the model and refused without it: either way round, the
  // case would not run what its author meant.
  const bool rolling = k.rolling != RollingModel::kNone;
  if (rolling)
    k.rolling_friction = t.get("rolling_friction", Number{kNonNegative});
  else if (t.find("rolling_friction"))
    t.field("rolling_friction").fail("needs contacts.rolling = \"epsd2\"");
  if (const auto wall =
          t.optional_table("particle_wall", {"restitution", "friction", "rolling_friction"})) {
    k.wall_restitution = wall->get_optional("restitution", Number{kRestitution});
    k.wall_friction = wall->get_optional("friction", Number{kNonNegative});
    if (!rolling && wall->find("rolling_friction"))
      wall->field("rolling_friction").fail("needs contacts.rolling = \"epsd2\"");
    k.wall_rolling_friction = wall->get_optional("rolling_friction", Number{kNonNegative});
  }
  return k;
}
}  // namespace

void read_materials(const TableReader& top, CaseConfig& c) {
  const TableReader materials = top.table("materials", {"particle", "wall"});
  const std::vector<std::string> material_keys = {"youngs_modulus", "poisson_ratio", "density",
                                                  "restitution", "friction"};
  c.particle_material = read_material(materials.table("particle", material_keys));
  c.wall_material = read_material(materials.table("wall", material_keys));
  if (const auto contacts = top.optional_table(
          "contacts", {"tangential", "rolling", "rolling_friction", "particle_wall"}))
    c.contacts = read_contacts(*contacts);
}

}  // namespace grainflow::case_fields
