#include "engine/decomposition.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "engine/errors.hpp"

namespace grainflow {

namespace {

const char* axis_name(int axis) {
  return axis == 0 ? "x" : axis == 1 ? "y" : "z";
}

std::string grid_text(const std::array<int, 3>& g) {
  std::ostringstream s;
  s << "[" << g[0] << ", " << g[1] << ", " << g[2] << "]";
  return s.str();
}

// Boxes may fit exactly (a domain a whole number of cells long): allow the product n * w to exceed
// the extent by rounding only.
bool too_narrow(int boxes, double min_width_m, double extent_m) {
  return boxes * min_width_m > extent_m * (1 + 1e-12);
}

// How far below min_width_m two planes may come by rounding alone: plane positions are sums and
// differences of coordinates, so their errors scale with the coordinates, plus the relative slack
// too_narrow() grants.
double width_slack(double lo, double hi, double min_width_m) {
  return 16 * std::numeric_limits<double>::epsilon() * (std::abs(lo) + std::abs(hi)) +
         1e-9 * min_width_m;
}

// Ascending planes from lo to hi (exactly), neighbours at least min_width_m apart up to rounding.
// A single box has no planes inside, so no ghosts to lose: it may be thinner (a thin domain).
bool valid_planes(std::span<const double> p, double lo, double hi, double min_width_m) {
  if (p.size() < 2 || p.front() != lo || p.back() != hi) return false;
  if (p.size() == 2) return lo < hi;
  const double need = min_width_m - width_slack(lo, hi, min_width_m);
  for (std::size_t k = 1; k < p.size(); ++k)
    if (!(p[k] - p[k - 1] >= need) || !(p[k] >= p[k - 1])) return false;
  return true;
}

}  // namespace

std::array<int, 3> rank_grid(const CaseConfig& config, int ranks, double min_width_m) {
  const std::string& file = config.source_path;
  const DecompositionConfig& d = config.decomposition;
  if (ranks < 1)
    throw InputError(file + ": decomposition: the run has " + std::to_string(ranks) +
                     " ranks, but needs at least one");
  std::array<int, 3> grid{1, 1, 1};
  const bool from_grid = d.grid.has_value();
  const std::string key = from_grid ? "decomposition.grid" : "decomposition.axis";
  if (from_grid) {
    grid = *d.grid;
    long long product = 1;
    for (int a = 0; a < 3; ++a) {
      if (grid[a] < 1)
        throw InputError(file + ": " + key + ": " + grid_text(grid) + " has " +
                         std::to_string(grid[a]) + " ranks along " + axis_name(a) +
                         "; every entry must be at least 1");
      product *= grid[a];
    }
    if (product != ranks)
      throw InputError(file + ": " + key + ": " + grid_text(grid) + " asks for " +
                       std::to_string(product) + " ranks, but the run has " +
                       std::to_string(ranks));
  } else {
    if (d.slab_axis < 0 || d.slab_axis > 2)
      throw InputError(file + ": " + key + ": axis " + std::to_string(d.slab_axis) +
                       " does not exist; expected x, y or z");
    grid[d.slab_axis] = ranks;
  }
  for (int a = 0; a < 3; ++a) {
    const double extent_m = config.domain_max[a] - config.domain_min[a];
    // One box along an axis has no planes inside: a domain thinner than a cell is fine.
    if (grid[a] == 1 || !too_narrow(grid[a], min_width_m, extent_m)) continue;
    const bool slabs = !from_grid && a == d.slab_axis;
    std::ostringstream m;
    m << file << ": " << key << ": " << grid[a] << " " << (slabs ? "slab" : "box")
      << (grid[a] == 1 ? "" : (slabs ? "s" : "es")) << " along " << axis_name(a)
      << (grid[a] == 1 ? " needs " : " need ") << grid[a] << " x " << min_width_m
      << " m = " << grid[a] * min_width_m << " m, but the domain is only " << extent_m
      << " m long; ";
    if (grid[a] == 1)
      m << "the domain must be at least one box wide";
    else if (from_grid)
      m << "use fewer ranks along " << axis_name(a);
    else
      m << "use fewer ranks or another axis";
    throw InputError(m.str());
  }
  return grid;
}

Decomposition::Decomposition(const Vec3& domain_lo, const Vec3& domain_hi, std::array<int, 3> grid,
                             double min_width_m, int rank)
    : grid_(grid), min_width_m_(min_width_m), rank_(rank) {
  if (!(min_width_m_ >= 0) || !std::isfinite(min_width_m_))
    throw std::invalid_argument("Decomposition: the minimum width must be finite and >= 0");
  for (int a = 0; a < 3; ++a) {
    if (grid_[a] < 1) throw std::invalid_argument("Decomposition: fewer than one rank on an axis");
    const double lo = domain_lo[a], hi = domain_hi[a];
    if (!(lo < hi) || !std::isfinite(hi - lo))
      throw std::invalid_argument("Decomposition: the domain is empty along an axis");
    std::vector<double>& p = planes_[a];
    p.resize(static_cast<std::size_t>(grid_[a]) + 1);
    for (int k = 0; k <= grid_[a]; ++k) p[k] = lo + (hi - lo) * k / grid_[a];
    // Exact ends: the division above need not reproduce hi.
    p.front() = lo;
    p.back() = hi;
    // The same rule set_planes() enforces later: evenly spaced boxes must already be wide enough.
    if (!valid_planes(p, lo, hi, min_width_m_))
      throw std::invalid_argument("Decomposition: boxes narrower than the minimum width");
  }
  // Before update_my_box(), which reads the grid coordinates of rank_.
  if (rank_ < 0 || rank_ >= rank_count())
    throw std::invalid_argument("Decomposition: rank outside the grid");
  update_my_box();
}

std::array<int, 3> Decomposition::coords(int rank) const {
  return {rank % grid_[0], (rank / grid_[0]) % grid_[1], rank / (grid_[0] * grid_[1])};
}

int Decomposition::rank_at(const std::array<int, 3>& c) const {
  return c[0] + grid_[0] * (c[1] + grid_[1] * c[2]);
}

int Decomposition::owner_of(const Vec3& x) const {
  std::array<int, 3> c{};
  for (int a = 0; a < 3; ++a) {
    // Interior planes only: a point on a plane belongs to the box above it ([lo, hi) boxes), and
    // a point beyond the domain's ends to the first or last box.
    const auto& p = planes_[a];
    const auto it = std::upper_bound(p.begin() + 1, p.end() - 1, x[a]);
    c[a] = static_cast<int>(it - (p.begin() + 1));
  }
  return rank_at(c);
}

Box Decomposition::box(int rank) const {
  if (rank < 0 || rank >= rank_count())
    throw std::invalid_argument("Decomposition::box: rank outside the grid");
  const std::array<int, 3> c = coords(rank);
  Box b;
  for (int a = 0; a < 3; ++a) {
    b.lo[a] = planes_[a][c[a]];
    b.hi[a] = planes_[a][c[a] + 1];
  }
  return b;
}

int Decomposition::neighbour(int axis, int side) const {
  if (axis < 0 || axis > 2 || side < 0 || side > 1)
    throw std::invalid_argument("Decomposition::neighbour: axis or side out of range");
  std::array<int, 3> c = coords(rank_);
  c[axis] += side == 0 ? -1 : 1;
  if (c[axis] < 0 || c[axis] >= grid_[axis]) return -1;
  return rank_at(c);
}

bool Decomposition::boxes_at_least(double width_m) const {
  for (int a = 0; a < 3; ++a)
    if (!valid_planes(planes_[a], planes_[a].front(), planes_[a].back(), width_m)) return false;
  return true;
}

void Decomposition::set_planes(int axis, std::vector<double> planes) {
  if (axis < 0 || axis > 2)
    throw std::invalid_argument("Decomposition::set_planes: axis out of range");
  const std::vector<double>& old = planes_[axis];
  if (planes.size() != old.size() || planes.front() != old.front() || planes.back() != old.back())
    throw std::invalid_argument("Decomposition::set_planes: wrong count or moved domain bounds");
  if (!valid_planes(planes, old.front(), old.back(), min_width_m_))
    throw std::invalid_argument(
        "Decomposition::set_planes: planes not ascending or closer than the minimum width");
  planes_[axis] = std::move(planes);
  update_my_box();
}

void Decomposition::update_my_box() {
  my_box_ = box(rank_);
}

namespace {

// This rank's points clamped into [lo, hi] and sorted, with the prefix sums of their weights,
// so that the local weight below any x is one binary search.
struct WeightProfile {
  std::vector<double> xs;
  std::vector<double> prefix;  // prefix[i]: the weight of xs[0, i)
  double bad = 0;              // points with a NaN coordinate or a negative or infinite weight

  WeightProfile(std::span<const double> coord, std::span<const double> weight, double lo,
                double hi) {
    std::vector<std::pair<double, double>> points;
    points.reserve(coord.size());
    for (std::size_t i = 0; i < coord.size(); ++i) {
      if (std::isnan(coord[i]) || !(weight[i] >= 0) || !std::isfinite(weight[i])) {
        bad += 1;
        continue;
      }
      points.emplace_back(std::clamp(coord[i], lo, hi), weight[i]);
    }
    std::sort(points.begin(), points.end());
    xs.resize(points.size());
    prefix.assign(points.size() + 1, 0.0);
    for (std::size_t i = 0; i < points.size(); ++i) {
      xs[i] = points[i].first;
      prefix[i + 1] = prefix[i] + points[i].second;
    }
  }
  // Strictly below: a point on a plane belongs to the box above.
  double below(double x) const {
    return prefix[static_cast<std::size_t>(std::lower_bound(xs.begin(), xs.end(), x) - xs.begin())];
  }
};

// Collective: the interior cuts, each the end of its final bracket whose weight below is nearer
// the cut's target k W / parts (planes[0] and planes[parts] are left for the caller).
std::vector<double> bisect_cuts(const WeightProfile& local, double total, double lo, double hi,
                                int parts, double min_width_m, MPI_Comm comm) {
  const int cuts = parts - 1;
  std::vector<double> a(cuts, lo), b(cuts, hi), fa(cuts, 0.0), fb(cuts, total), target(cuts);
  std::vector<double> mid(cuts), f(cuts);
  for (int k = 0; k < cuts; ++k) target[k] = total * (k + 1) / parts;
  constexpr int kMaxIterations = 60;
  const double tolerance_m = 1e-3 * min_width_m;
  double width_m = hi - lo;
  for (int it = 0; it < kMaxIterations && width_m > tolerance_m; ++it, width_m *= 0.5) {
    for (int k = 0; k < cuts; ++k) {
      mid[k] = 0.5 * (a[k] + b[k]);
      f[k] = local.below(mid[k]);
    }
    MPI_Allreduce(MPI_IN_PLACE, f.data(), cuts, MPI_DOUBLE, MPI_SUM, comm);
    for (int k = 0; k < cuts; ++k) {
      if (f[k] < target[k]) {
        a[k] = mid[k];
        fa[k] = f[k];
      } else {
        b[k] = mid[k];
        fb[k] = f[k];
      }
    }
  }
  std::vector<double> planes(static_cast<std::size_t>(parts) + 1);
  for (int k = 0; k < cuts; ++k)
    planes[k + 1] = std::abs(fa[k] - target[k]) <= std::abs(fb[k] - target[k]) ? a[k] : b[k];
  return planes;
}

}  // namespace

// Planes by parallel bisection on the cumulative weight. F(x), the global weight of the points
// below x (strictly: a point on a plane belongs to the box above), is monotone, so each interior
// cut k has a bracket [a, b] with F(a) < k W / parts <= F(b), halved every iteration. All cuts
// move at once, so one iteration costs one MPI_Allreduce of parts - 1 partial sums; each rank
// evaluates its share of F by binary search in its sorted coordinates. The brackets all have the
// same width, (hi - lo) / 2^i, so every rank stops after the same number of iterations. At the end
// each cut takes whichever bracket end, a or b, leaves the weight below it nearer its target:
// that decides on which side a heavy point sitting at the quantile ends up. The minimum width is
// then enforced by pushing planes up from lo and back down from hi.
std::vector<double> balanced_planes(std::span<const double> coord, std::span<const double> weight,
                                    double lo, double hi, int parts, double min_width_m,
                                    MPI_Comm comm) {
  if (coord.size() != weight.size())
    throw std::invalid_argument("balanced_planes: as many weights as coordinates are needed");
  if (parts < 1 || !(lo < hi) || !std::isfinite(hi - lo) || !(min_width_m >= 0) ||
      too_narrow(parts, min_width_m, hi - lo))
    throw std::invalid_argument("balanced_planes: parts boxes of the minimum width do not fit");

  const WeightProfile local(coord, weight, lo, hi);
  // Bad input on any rank must stop every rank, not leave the others waiting in a collective.
  double sums[2] = {local.prefix.back(), local.bad};
  MPI_Allreduce(MPI_IN_PLACE, sums, 2, MPI_DOUBLE, MPI_SUM, comm);
  if (sums[1] > 0)
    throw std::invalid_argument("balanced_planes: a NaN coordinate or a negative weight");
  const double total = sums[0];

  std::vector<double> planes(static_cast<std::size_t>(parts) + 1);
  if (total > 0 && parts > 1) {
    planes = bisect_cuts(local, total, lo, hi, parts, min_width_m, comm);
    // Forward then backward: afterwards lo + k w <= planes[k] <= hi - (parts - k) w, and
    // neighbours are w apart, which parts * w <= hi - lo makes possible.
    planes.front() = lo;
    planes.back() = hi;
    for (int k = 1; k < parts; ++k) planes[k] = std::max(planes[k], planes[k - 1] + min_width_m);
    for (int k = parts - 1; k >= 1; --k)
      planes[k] = std::min(planes[k], planes[k + 1] - min_width_m);
  } else {
    // No weight anywhere (or one part): nothing to balance, so split space evenly.
    for (int k = 0; k <= parts; ++k) planes[k] = lo + (hi - lo) * k / parts;
  }
  planes.front() = lo;
  planes.back() = hi;
  // Every rank computed the same planes from the same sums; rank 0's copy makes that certain.
  MPI_Bcast(planes.data(), parts + 1, MPI_DOUBLE, 0, comm);
  return planes;
}

}  // namespace grainflow
