#include "engine/lammps_data.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <unordered_map>
#include <unordered_set>

#include "engine/contact_history.hpp"
#include "engine/errors.hpp"

namespace grainflow {

namespace {
// The data format: https://docs.lammps.org/read_data.html (header keywords, then sections;
// "#" starts a comment; atom style sphere lists id type diameter density x y z).
std::string strip_comment(const std::string& line) {
  const std::size_t hash = line.find('#');
  std::string s = line.substr(0, hash);
  const std::size_t first = s.find_first_not_of(" \t\r");
  if (first == std::string::npos) return "";
  return s.substr(first, s.find_last_not_of(" \t\r") - first + 1);
}

class DataReader {
 public:
  DataReader(const std::filesystem::path& path, std::vector<int>* atom_lines)
      : path_(path.string()), in_(path), atom_lines_(atom_lines) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
      throw InputError(path_ + ": cannot read the particle data file: no such file");
    if (!in_) throw InputError(path_ + ": cannot open the particle data file");
  }

  std::vector<ParticleSpec> read() {
    std::string raw;
    std::getline(in_, raw);  // the first line is a title, whatever it says
    ++line_;
    std::optional<long long> atoms;
    while (next(raw)) {
      const std::string s = strip_comment(raw);
      if (s.empty()) continue;
      if (s == "Atoms") {
        if (!atoms) fail("the Atoms section comes before the header line \"N atoms\"");
        return read_atoms(*atoms);
      }
      if (header_keyword(s, atoms)) continue;
      fail("expected a header line or the Atoms section, got \"" + s +
           "\" (only atom style sphere: id type diameter density x y z is read)");
    }
    fail("no Atoms section");
  }

 private:
  bool next(std::string& raw) {
    if (!std::getline(in_, raw)) return false;
    ++line_;
    return true;
  }

  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(path_ + ":" + std::to_string(line_) + ": " + what);
  }

  // "N atoms" is the count; box bounds and type counts are the peers' and not needed here.
  bool header_keyword(const std::string& s, std::optional<long long>& atoms) const {
    std::istringstream words(s);
    std::string a, b, c, d;
    words >> a >> b >> c >> d;
    if (b == "atoms" && c.empty()) {
      try {
        std::size_t used = 0;
        const long long n = std::stoll(a, &used);
        if (used != a.size() || n < 1) fail("expected a positive atom count, got \"" + a + "\"");
        atoms = n;
      } catch (const std::logic_error&) {
        fail("expected a positive atom count, got \"" + a + "\"");
      }
      return true;
    }
    if (b == "atom" && c == "types" && d.empty()) return true;
    for (const std::string axis : {"x", "y", "z"})  // box bounds: "lo hi xlo xhi"
      if (c == axis + "lo" && d == axis + "hi") return true;
    return false;
  }

  std::vector<ParticleSpec> read_atoms(long long count) {
    std::vector<ParticleSpec> out;
    // The header's count is only a claim until the atoms are there: reserve no more than a
    // plausible file holds, or "99999999999999 atoms" exhausts memory before line 1 is read.
    constexpr long long kReserveAtMost = 1 << 20;
    out.reserve(static_cast<std::size_t>(std::min(count, kReserveAtMost)));
    std::unordered_set<std::uint64_t> ids;
    std::string raw;
    while (std::ssize(out) < count && next(raw)) {
      const std::string s = strip_comment(raw);
      if (s.empty()) continue;
      out.push_back(parse_atom(s));
      if (atom_lines_) atom_lines_->push_back(line_);
      if (!ids.insert(out.back().id).second)
        fail("atom id " + std::to_string(out.back().id) + " appears twice");
    }
    if (std::ssize(out) < count)
      fail("the Atoms section ends after " + std::to_string(out.size()) + " of " +
           std::to_string(count) + " atoms");
    read_rest(out);
    return out;
  }

  // After the Atoms: nothing, or one Velocities section (LAMMPS requires Atoms before it).
  void read_rest(std::vector<ParticleSpec>& atoms) {
    std::string raw;
    bool velocities = false;
    while (next(raw)) {
      const std::string s = strip_comment(raw);
      if (s.empty()) continue;
      if (s == "Velocities" && !velocities) {
        read_velocities(atoms);
        velocities = true;
        continue;
      }
      fail("expected " + std::string(velocities ? "the end of the file" : "a Velocities section") +
           " after the " + (velocities ? "Velocities" : "Atoms") + " section, got \"" + s +
           "\" (only the Atoms and Velocities sections are read)");
    }
  }

  // One line per atom, "id vx vy vz wx wy wz" (atom style sphere), in any order, as read_data.
  void read_velocities(std::vector<ParticleSpec>& atoms) {
    std::unordered_map<std::uint64_t, std::size_t> index;
    for (std::size_t k = 0; k < atoms.size(); ++k) index.emplace(atoms[k].id, k);
    std::unordered_set<std::uint64_t> seen;
    std::string raw;
    while (seen.size() < atoms.size() && next(raw)) {
      const std::string s = strip_comment(raw);
      if (s.empty()) continue;
      std::istringstream fields(s);
      long long id = 0;
      Vec3 v, w;
      std::string extra;
      if (!(fields >> id >> v.x() >> v.y() >> v.z() >> w.x() >> w.y() >> w.z()) ||
          (fields >> extra))
        fail("expected \"id vx vy vz wx wy wz\" (atom style sphere, m/s and rad/s), got \"" + s +
             "\"");
      const auto it = index.find(static_cast<std::uint64_t>(id));
      if (id < 1 || it == index.end())
        fail("velocities of atom " + std::to_string(id) +
             ", which the Atoms section does not list");
      if (!seen.insert(it->first).second)
        fail("velocities of atom " + std::to_string(id) + " appear twice");
      if (!v.allFinite() || !w.allFinite()) fail("expected finite velocities");
      atoms[it->second].velocity = v;
      atoms[it->second].angular_velocity = w;
    }
    if (seen.size() < atoms.size())
      fail("the Velocities section ends after " + std::to_string(seen.size()) + " of " +
           std::to_string(atoms.size()) + " atoms (it lists every atom once)");
  }

  ParticleSpec parse_atom(const std::string& s) const {
    std::istringstream fields(s);
    long long id = 0, type = 0;
    double diameter = 0, density = 0, x = 0, y = 0, z = 0;
    std::string extra;
    if (!(fields >> id >> type >> diameter >> density >> x >> y >> z) || (fields >> extra))
      fail("expected \"id type diameter density x y z\" (atom style sphere), got \"" + s + "\"");
    // The contact histories key partners by id in 32 bits, as LAMMPS' default tagint.
    if (id < 1 || static_cast<std::uint64_t>(id) > kMaxKeyedId)
      fail("expected an atom id from 1 to " + std::to_string(kMaxKeyedId) + ", got " +
           std::to_string(id));
    if (!(diameter > 0) || !std::isfinite(diameter))
      fail("expected a positive diameter, got " + std::to_string(diameter));
    if (!(density > 0) || !std::isfinite(density))
      fail("expected a positive density, got " + std::to_string(density));
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
      fail("expected finite coordinates");
    ParticleSpec p;
    p.id = static_cast<std::uint64_t>(id);
    p.radius_m = 0.5 * diameter;
    p.density_kg_m3 = density;
    p.position = Vec3(x, y, z);
    return p;
  }

  std::string path_;
  std::ifstream in_;
  std::vector<int>* atom_lines_;  // null, or each atom's line as it is read
  int line_ = 0;
};
}  // namespace

std::vector<ParticleSpec> read_lammps_data(const std::filesystem::path& path,
                                           std::vector<int>* atom_lines) {
  if (atom_lines) atom_lines->clear();
  return DataReader(path, atom_lines).read();
}

}  // namespace grainflow
