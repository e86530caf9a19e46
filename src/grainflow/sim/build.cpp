#include "grainflow/sim/build.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <limits>
#include <numbers>
#include <sstream>
#include <utility>

#include "grainflow/core/error.hpp"
#include "grainflow/core/log.hpp"
#include "grainflow/grains/generation.hpp"
#include "grainflow/grains/wall_clearance.hpp"
#include "grainflow/mesh/gmsh_io.hpp"

namespace grainflow::sim {
namespace {

template <int dim>
Vec<dim> to_vec(const std::vector<double>& x) {
  Vec<dim> v = Vec<dim>::Zero();
  for (int a = 0; a < dim && a < int(x.size()); ++a) v[a] = x[std::size_t(a)];
  return v;
}

int material_id(const Names& names, const std::string& name) {
  for (std::size_t i = 0; i < names.materials.size(); ++i)
    if (names.materials[i] == name) return int(i);
  throw Error("unknown material \"" + name + "\"", "", "declare it in [[materials]]");
}

grains::RadiusDistribution radii_of(const GrainSetCase& g) {
  if (g.radius_max == 0 || g.radius_max == g.radius) return grains::RadiusDistribution::constant(g.radius);
  if (g.distribution == "lognormal") {
    const double median = std::sqrt(g.radius * g.radius_max);
    // bounds at +/- 2 standard deviations of ln r
    return grains::RadiusDistribution::lognormal(median, std::log(g.radius_max / g.radius) / 4.0, g.radius,
                                                 g.radius_max);
  }
  return grains::RadiusDistribution::uniform(g.radius, g.radius_max);
}

// Rotation of an offset by a random orientation (2D: angle; 3D: random unit quaternion).
template <int dim>
void random_rotation(grains::Random& random, const std::vector<Vec<dim>>& offsets, std::vector<Vec<dim>>& out) {
  out.resize(offsets.size());
  if constexpr (dim == 2) {
    const double a = random.uniform(0.0, 2.0 * std::numbers::pi);
    for (std::size_t i = 0; i < offsets.size(); ++i) out[i] = Dim<2>::rotate(a, offsets[i]);
  } else {
    Eigen::Quaterniond q(random.normal(), random.normal(), random.normal(), random.normal());
    q.normalize();
    for (std::size_t i = 0; i < offsets.size(); ++i) out[i] = q * offsets[i];
  }
}

// Clusters (rods, tetrominoes) on a lattice or at random positions, each randomly oriented: the
// lattice's sites in order, or (random) a random permutation of them, each site's body drawn (radius,
// piece, orientation) in turn until `count` are placed (0: every site). A body any of whose spheres would
// meet a wall already in system.boundaries (grains::WallClearance) or a grain already in the system (an
// earlier set's, free or fixed: grains::GrainClearance) is not placed, its site left empty and its draws
// made, and the next site is taken: the bodies that meet neither are, bit for bit, those of the fill
// without the walls and earlier grains (a set with their count of sites more), and where none meets one the
// fill is unchanged. In a periodic box (`periodic`, the box the case sets after the grains) a body any of
// whose spheres would overlap a periodic image of a grain (an earlier set's or this fill's:
// grains::ImageClearance) is skipped likewise. A fixed set's bodies are built as given (avoid_walls false,
// as fill_lattice's).
template <int dim>
void add_clusters(const GrainSetCase& g, const std::string& key, grains::GrainSystem<dim>& system, double density,
                  int material, bool avoid_walls, const grains::PeriodicBox<dim>& periodic) {
  grains::Random random(std::uint64_t(g.seed));
  const Vec<dim> lo = to_vec<dim>(g.min), hi = to_vec<dim>(g.max), v = to_vec<dim>(g.velocity);
  const bool any_tetromino = g.shape == "tetromino";
  double extent = 0;  // bounding radius of the shape in units of r
  for (int k = 0; k < (any_tetromino ? 7 : 1); ++k)
    for (const auto& o : shape_offsets<dim>(g.shape, g.rod_spheres, k)) extent = std::max(extent, o.norm() + 1.0);
  const double r_max = g.radius_max > 0 ? g.radius_max : g.radius;
  const double cell = 2.0 * extent * r_max * 1.02;
  // every sphere's centre lies in [lo, hi] (a body within its cell), its radius at most r_max
  const grains::Boundaries<dim> none;
  const grains::WallClearance<dim> walls(avoid_walls ? system.boundaries : none, lo, hi, r_max, periodic);
  const grains::GrainClearance<dim> earlier =  // the grains of the earlier sets (this fill's own never meet)
      avoid_walls ? grains::GrainClearance<dim>(system, lo, hi, r_max) : grains::GrainClearance<dim>();
  grains::ImageClearance<dim> images =  // the periodic images of the earlier grains and of this fill's
      avoid_walls ? grains::ImageClearance<dim>(periodic, periodic.shift(system.time), system, lo, hi, r_max)
                  : grains::ImageClearance<dim>();
  std::vector<Vec<dim>> rotated, centres;
  std::vector<double> radii;
  auto place = [&](const Vec<dim>& centre) {  // false: a sphere would meet a wall, an earlier grain or an image
    const double r = random.radius(radii_of(g));
    const int k = any_tetromino ? int(random.uniform(0.0, 7.0)) % 7 : 0;
    random_rotation<dim>(random, shape_offsets<dim>(g.shape, g.rod_spheres, k), rotated);
    centres.clear();
    radii.clear();
    for (const auto& o : rotated) centres.push_back(centre + r * o), radii.push_back(r);
    const bool in_span = images.in_span(centre);  // outside: refused by the check, naming it
    for (const auto& x : centres)
      if (!walls.clear(x, r, in_span) || !earlier.clear(x, r) || (in_span && !images.clear(x, r))) return false;
    system.add_cluster(centres, radii, density, material, v);
    for (const auto& x : centres) images.add(x, r);
    return true;
  };
  std::array<int, dim> n{};
  long n_sites = 1;
  for (int a = 0; a < dim; ++a) {
    n[std::size_t(a)] = int(std::floor((hi[a] - lo[a]) / cell));
    n_sites *= n[std::size_t(a)];
  }
  if (n_sites <= 0)
    throw Error("the region is smaller than one " + g.shape, key + "min/max", "enlarge the region or reduce radius");
  const long wanted = g.count > 0 ? g.count : n_sites;
  if (wanted > n_sites)
    throw Error("only " + std::to_string(n_sites) + " " + g.shape + " fit in the region, count = " +
                    std::to_string(g.count),
                key + "count", "enlarge the region or lower count");
  // lattice: sites in order; random: a random choice of sites (no overlap by construction)
  std::vector<long> sites(static_cast<std::size_t>(n_sites));
  for (long s = 0; s < n_sites; ++s) sites[std::size_t(s)] = s;
  if (g.generator == "random")
    for (long s = n_sites - 1; s > 0; --s)
      std::swap(sites[std::size_t(s)], sites[std::size_t(long(random.uniform(0.0, double(s + 1))) % (s + 1))]);
  long placed = 0;
  for (long k = 0; k < n_sites && placed < wanted; ++k) {
    long s = sites[std::size_t(k)];
    Vec<dim> centre;
    for (int a = 0; a < dim; ++a) {
      const int i = int(s % n[std::size_t(a)]);
      s /= n[std::size_t(a)];
      centre[a] = lo[a] + (i + 0.5) * cell;
    }
    placed += place(centre);
  }
  if (g.count > 0 && placed < wanted)
    throw Error("only " + std::to_string(placed) + " " + g.shape +
                    " fit in the region clear of the walls that cut it and the earlier sets' grains" +
                    (periodic.any() ? std::string(" and the periodic images") : std::string()) + " (" +
                    std::to_string(n_sites - placed) + " of its " + std::to_string(n_sites) +
                    " sites meet one), count = " + std::to_string(g.count),
                key + "count", "enlarge the region, lower count or move the walls or earlier grains out of it");
}

// Adds grain set `index`; returns the number of bodies added and what they are ("disks, fixed (base)"),
// for build_system's log line.
// fixed_tags: c.fixed_tags(), computed once for all the sets; periodic: the box the fills keep clear of
// the images in (build_system); csv_lines: a CSV set's line of each particle (load_csv).
template <int dim>
std::pair<std::size_t, std::string> add_grain_set(const Case& c, std::size_t index, grains::GrainSystem<dim>& system,
                                                  const Names& names, const std::vector<std::string>& fixed_tags,
                                                  const grains::PeriodicBox<dim>& periodic,
                                                  std::vector<int>& csv_lines) {
  const GrainSetCase& g = c.grains[index];
  const std::string key = "grains[" + std::to_string(index) + "].";
  const int material = material_id(names, g.material);
  double density = 2500;
  for (const auto& m : c.materials)
    if (m.name == g.material) density = m.density;
  const std::size_t first_body = system.n_bodies();
  const Vec<dim> v = to_vec<dim>(g.velocity);
  try {
    if (g.shape != "sphere" && g.generator != "single" && g.generator != "csv") {
      add_clusters(g, key, system, density, material, !g.fixed, periodic);  // a fixed set's body: as given
    } else if (g.shape != "sphere" && g.generator == "single") {
      const auto offsets = shape_offsets<dim>(g.shape, g.rod_spheres, 0);
      std::vector<Vec<dim>> centres;
      std::vector<double> radii;
      for (const auto& o : offsets) centres.push_back(to_vec<dim>(g.position) + g.radius * o), radii.push_back(g.radius);
      system.add_cluster(centres, radii, density, material, v);
    } else if (g.generator == "lattice") {
      const int n = grains::fill_lattice(system, to_vec<dim>(g.min), to_vec<dim>(g.max), radii_of(g), density, material,
                                         std::uint64_t(g.seed), g.count, 0.01, 0.0, !g.fixed, periodic);
      if (g.count > 0 && n < g.count)
        throw Error("only " + std::to_string(n) +
                        " grains fit in the region clear of the walls that cut it and the earlier sets' grains" +
                        (periodic.any() ? std::string(" (and the periodic images)") : std::string()) +
                        ", count = " + std::to_string(g.count),
                    key + "count", "enlarge the region, lower count, use smaller grains or move the walls or "
                    "earlier grains out of it");
    } else if (g.generator == "random") {
      grains::fill_random(system, to_vec<dim>(g.min), to_vec<dim>(g.max), radii_of(g), g.count, density, material,
                          std::uint64_t(g.seed), 1000, !g.fixed, periodic);  // a fixed set's body: as given
    } else if (g.generator == "single") {
      system.add_grain(to_vec<dim>(g.position), g.radius, density, material, v);
    } else {
      grains::load_csv(system, resolve_relative(c.source, g.file), density, material, &csv_lines);
    }
  } catch (const Error& e) {
    throw Error(e.message(), e.where().empty() ? c.source + ": " + key : e.where() + " (" + c.source + ": " + key + ")",
                e.hint());
  }
  if (!g.velocity.empty())
    for (std::size_t b = first_body; b < system.n_bodies(); ++b) system.bodies.v[b] = v;
  if (!g.angular_velocity.empty()) {
    typename Dim<dim>::Spin w;
    for (int k = 0; k < Dim<dim>::n_spin; ++k) w[k] = g.angular_velocity[std::size_t(k)];
    for (std::size_t b = first_body; b < system.n_bodies(); ++b) system.bodies.omega[b] = w;
  }
  if (g.fixed) {  // its group: the index of its tag among the fixed sets' (Case::fixed_tags)
    const int group = int(std::find(fixed_tags.begin(), fixed_tags.end(), c.fixed_set_tag(index)) - fixed_tags.begin());
    try {
      for (std::size_t b = first_body; b < system.n_bodies(); ++b) system.set_fixed_group(int(b), group);
    } catch (const Error& e) {
      throw Error(e.message(), c.source + ": " + key + "tag", e.hint());
    }
  }
  return {system.n_bodies() - first_body,
          (g.shape == "sphere" ? (dim == 2 ? "disks" : "spheres") : g.shape + " clusters") +
              (g.fixed ? ", fixed (" + c.fixed_set_tag(index) + ")" : "")};
}

// The sets' log lines: one per set, but one per run of consecutive `single` sets of one kind and
// material (a base of 40 one-grain fixed sets: "grains[1-40]: 40 disks, fixed (base)").
template <int dim>
void add_grain_sets(const Case& c, grains::GrainSystem<dim>& system, Names& names,
                    const grains::PeriodicBox<dim>& periodic, bool log_sets) {
  std::size_t first = 0, count = 0;
  std::string kind, key;  // key: what must match to join the run (empty: a set that joins none)
  auto flush = [&](std::size_t last) {
    if (last == first || !log_sets) return;
    const std::string sets = last - first == 1 ? std::to_string(first)
                                               : std::to_string(first) + "-" + std::to_string(last - 1);
    std::string what = kind;  // "disks, ...": one body, "disk, ..."
    if (count == 1) what.erase(std::min(what.find(','), what.size()) - 1, 1);
    log::info("  grains[" + sets + "]: " + std::to_string(count) + " " + what);
  };
  const std::vector<std::string> fixed_tags = c.fixed_tags();
  names.set_first_body.clear();
  names.csv_lines.assign(c.grains.size(), {});
  for (std::size_t i = 0; i < c.grains.size(); ++i) {
    names.set_first_body.push_back(system.n_bodies());
    auto [n, k] = add_grain_set(c, i, system, names, fixed_tags, periodic, names.csv_lines[i]);
    const GrainSetCase& g = c.grains[i];
    const std::string set_key = g.generator == "single" ? k + "|" + g.material : std::string();
    if (i > first && (set_key.empty() || set_key != key)) {
      flush(i);
      first = i;
      count = 0;
    }
    kind = std::move(k);
    key = set_key;
    count += n;
  }
  flush(c.grains.size());
}

template <int dim>
void add_boundary(const Case& c, std::size_t index, grains::GrainSystem<dim>& system, const Names& names) {
  const BoundaryCase& b = c.boundaries[index];
  const std::string key = "boundaries[" + std::to_string(index) + "].";
  auto& walls = system.boundaries;
  const int tag = walls.add_tag(b.name, material_id(names, b.material));
  std::vector<Vec<dim>> points;
  std::vector<std::array<int, dim>> elements;
  if (b.shape == "box") {
    const Vec<dim> lo = to_vec<dim>(b.min), hi = to_vec<dim>(b.max);
    if constexpr (dim == 2) {
      points = {Vec2(lo.x(), hi.y()), Vec2(lo.x(), lo.y()), Vec2(hi.x(), lo.y()), Vec2(hi.x(), hi.y())};
      elements = {{0, 1}, {1, 2}, {2, 3}};
      if (!b.open_top) elements.push_back({3, 0});
    } else {
      for (int k = 0; k < 8; ++k)
        points.push_back(Vec3(k & 1 ? hi.x() : lo.x(), k & 2 ? hi.y() : lo.y(), k & 4 ? hi.z() : lo.z()));
      // faces as corner quads: -z, -x, +x, -y, +y, then +z (top)
      const int faces[6][4] = {{0, 1, 3, 2}, {0, 2, 6, 4}, {1, 5, 7, 3}, {0, 4, 5, 1}, {2, 3, 7, 6}, {4, 6, 7, 5}};
      for (int f = 0; f < (b.open_top ? 5 : 6); ++f) {
        elements.push_back({faces[f][0], faces[f][1], faces[f][2]});
        elements.push_back({faces[f][0], faces[f][2], faces[f][3]});
      }
    }
  } else if (b.shape == "polyline") {
    if constexpr (dim == 2) {
      for (std::size_t i = 0; i + 1 < b.points.size(); i += 2) points.push_back(Vec2(b.points[i], b.points[i + 1]));
      for (int i = 0; i + 1 < int(points.size()); ++i) elements.push_back({i, i + 1});
      if (b.closed) elements.push_back({int(points.size()) - 1, 0});
    }
  } else if (b.shape == "triangles") {
    if constexpr (dim == 3) {
      for (std::size_t i = 0; i + 2 < b.points.size(); i += 3)
        points.push_back(Vec3(b.points[i], b.points[i + 1], b.points[i + 2]));
      for (int i = 0; i + 2 < int(points.size()); i += 3) elements.push_back({i, i + 1, i + 2});
    }
  } else {
    const auto geometry = mesh::read_gmsh_boundary<dim>(resolve_relative(c.source, b.file), b.groups);
    for (const auto& p : geometry.points) points.push_back(b.scale * p);
    elements = geometry.facets;
    if (elements.empty())
      throw Error("the mesh has no boundary elements in the requested groups", c.source + ": " + key + "groups",
                  "check the physical group names in the .geo/.msh file");
  }
  walls.add_mesh(points, elements, std::vector<int>(elements.size(), tag));
  if (b.motion_start == 0) start_motion(b, system);
}

}  // namespace

template <int dim>
void start_motion(const BoundaryCase& b, grains::GrainSystem<dim>& system, double start) {
  if (b.velocity.empty() && b.angular_velocity.empty()) return;
  typename Dim<dim>::Spin w = Dim<dim>::Spin::Zero();
  for (int a = 0; a < Dim<dim>::n_spin && a < int(b.angular_velocity.size()); ++a) w[a] = b.angular_velocity[std::size_t(a)];
  // the case key's 0 is "never"; the API's end is a time (infinity for never)
  const double end = b.motion_end > 0 ? b.motion_end : std::numeric_limits<double>::infinity();
  system.boundaries.set_motion(system.boundaries.tag(b.name), to_vec<dim>(b.velocity), w, to_vec<dim>(b.centre), end,
                               start);
}

std::string resolve_relative(const std::string& case_path, const std::string& file) {
  std::filesystem::path p(file);
  if (p.is_absolute() || case_path.empty()) return file;
  return (std::filesystem::path(case_path).parent_path() / p).string();
}

grains::SolverParameters solver_parameters(const ContactCase& contact) {
  grains::SolverParameters p;
  p.tolerance_relative = contact.tolerance;
  p.max_iterations = contact.max_iterations;
  p.min_substeps = contact.min_substeps;
  p.max_halvings = int(std::ceil(std::log2(double(contact.max_substeps) / contact.min_substeps)));
  if (contact.alert_distance > 0) p.alert_absolute = contact.alert_distance;
  p.network_solver = contact.solver == "apgd";
  p.network_correction = contact.solver == "gauss-seidel-cg";
  p.allowed_overlap = contact.allowed_overlap;
  p.rest_tolerance = contact.rest_tolerance;
  p.relaxation = contact.relaxation;
  p.worklist = contact.worklist;
  p.warm_start_extrapolation = contact.warm_start_extrapolation;
  p.anderson_depth = contact.anderson_depth;
  p.anderson_delay = contact.anderson_delay;
  return p;
}

template <int dim>
std::vector<Vec<dim>> shape_offsets(const std::string& shape, int rod_spheres, int tetromino_index) {
  using V = Vec<dim>;
  std::vector<V> out;
  auto cell = [](double i, double j) {
    V v = V::Zero();
    v[0] = 2.0 * i;
    v[1] = 2.0 * j;
    return v;
  };
  if (shape == "sphere") {
    out.push_back(V::Zero());
  } else if (shape == "rod") {
    for (int i = 0; i < rod_spheres; ++i) out.push_back(cell(i, 0));
  } else {
    static const std::array<std::string, 7> names{"I", "O", "T", "S", "Z", "L", "J"};
    static const int cells[7][4][2] = {{{0, 0}, {1, 0}, {2, 0}, {3, 0}}, {{0, 0}, {1, 0}, {0, 1}, {1, 1}},
                                       {{0, 0}, {1, 0}, {2, 0}, {1, 1}}, {{0, 0}, {1, 0}, {1, 1}, {2, 1}},
                                       {{0, 1}, {1, 1}, {1, 0}, {2, 0}}, {{0, 0}, {1, 0}, {2, 0}, {2, 1}},
                                       {{0, 0}, {1, 0}, {2, 0}, {0, 1}}};
    int k = tetromino_index % 7;
    if (shape.size() > 10) {  // "tetromino-X"
      for (int i = 0; i < 7; ++i)
        if (shape.substr(10) == names[std::size_t(i)]) k = i;
    }
    for (const auto& c : cells[k]) out.push_back(cell(c[0], c[1]));
  }
  V centroid = V::Zero();
  for (const auto& o : out) centroid += o;
  centroid /= double(out.size());
  for (auto& o : out) o -= centroid;
  return out;
}

namespace {
// The key a free set's refusal by the grain system names (a grains::FixedSetError: set_fixed_motion, and
// check_fixed_motions through set_fixed_motions and set_periodic): grains[i].free_rotation for a refusal
// about a rotating set's rotation (its inertia, torque, axis or pivot, its grains' mass, its bodies' reach
// as it turns; FixedSetError::rotation), also where it has free axes too, else grains[i].free; a set that
// only rotates freely: .free_rotation for every refusal (before session 23 a set with both was named .free
// for every refusal).
std::string free_set_key(const GrainSetCase& g, bool rotation) {
  if (g.free_rotation && (rotation || g.free.empty())) return ".free_rotation";
  return g.free.empty() ? "" : ".free";
}

// The [[grains]] entry that added body b (set_first_body: each entry's first body, Names), or -1 where
// unknown (an entry that added none shares its first body with the next: the last of those)
int grains_entry(const std::vector<std::size_t>& set_first_body, std::size_t b) {
  const auto it = std::upper_bound(set_first_body.begin(), set_first_body.end(), b);
  return it == set_first_body.begin() ? -1 : int(it - set_first_body.begin() - 1);
}

// Grain p as a case names it: its [[grains]] entry (-1 where unknown) and "grain p (body b)", a CSV grain
// with its row, "grain p (body b, pack.csv:7)" (the file as the case names it), a lattice or random fill's
// grain with its position, which alone finds it among the fill's ("grain p (body b, initially at (x, y) m)",
// GrainAt; left out where not finite: a diverged grain), and so is a member of a single cluster (a `single` entry
// of another shape than a sphere: its body is the entry's one, its position finds it among the members; session
// 27, H5)
struct NamedGrain {
  int entry;
  std::string grain;
};
template <int dim>
NamedGrain named_grain(const Case& c, const Names& names, const grains::GrainSystem<dim>& system, int p,
                       GrainAt at = GrainAt::start) {
  const std::size_t b = std::size_t(system.particles.body[std::size_t(p)]);
  const int entry = grains_entry(names.set_first_body, b);
  std::string grain = "grain " + std::to_string(p) + " (body " + std::to_string(b);
  if (entry >= 0 && std::size_t(entry) < names.csv_lines.size() && !names.csv_lines[std::size_t(entry)].empty()) {
    const std::vector<int>& lines = names.csv_lines[std::size_t(entry)];
    const std::size_t first = std::size_t(system.bodies.first_particle[names.set_first_body[std::size_t(entry)]]);
    const std::size_t row = std::size_t(p) - first;  // (its particles: one a row, in order)
    if (std::size_t(p) >= first && row < lines.size())
      grain += ", " + c.grains[std::size_t(entry)].file + ":" + std::to_string(lines[row]);
  } else if (entry >= 0 && std::size_t(entry) < c.grains.size() &&
             (c.grains[std::size_t(entry)].generator == "lattice" ||
              c.grains[std::size_t(entry)].generator == "random" ||
              (c.grains[std::size_t(entry)].generator == "single" && c.grains[std::size_t(entry)].shape != "sphere"))) {
    const Vec<dim> x = system.particle_position(p);
    if (x.allFinite()) {
      char text[96];
      if constexpr (dim == 2)
        std::snprintf(text, sizeof text, "(%.6g, %.6g)", x[0], x[1]);
      else
        std::snprintf(text, sizeof text, "(%.6g, %.6g, %.6g)", x[0], x[1], x[2]);
      grain += std::string(at == GrainAt::start ? ", initially at " : ", now at ") + text + " m";
    }
  }
  return NamedGrain{entry, grain + ")"};
}

std::string grain_text(const NamedGrain& n) {
  return (n.entry >= 0 ? "grains[" + std::to_string(n.entry) + "], " : std::string()) + n.grain;
}

// A grain refused by an initial check (grains::GrainError), as a case names it (named_grain):
// "grains[i], grain p (body b)"; two grains (an overlap: GrainError::other) "grains[i], grain p (body b) and
// grains[j], grain q (body d)", the entry said once where both are in one, with the pair's words
// (GrainError::pair_message). `key`: after the grains (" (key periodic)").
template <int dim>
Error grain_refusal(const Case& c, const Names& names, const grains::GrainSystem<dim>& system,
                    const grains::GrainError& e, const std::string& key = "", GrainAt at = GrainAt::start) {
  const NamedGrain a = named_grain(c, names, system, e.particle(), at);
  if (e.other() < 0) return Error(e.message(), c.source + ": " + grain_text(a) + key, e.hint());
  const NamedGrain b = named_grain(c, names, system, e.other(), at);
  return Error(e.pair_message().empty() ? e.message() : e.pair_message(),
               c.source + ": " + grain_text(a) + " and " + (b.entry == a.entry ? b.grain : grain_text(b)) + key,
               e.hint());
}
}  // namespace

template <int dim>
std::string grain_name(const Case& c, const Names& names, const grains::GrainSystem<dim>& system, int p, GrainAt at) {
  return grain_text(named_grain(c, names, system, p, at));
}

template <int dim>
Error run_refusal(const Case& c, const Names& names, const grains::GrainSystem<dim>& system,
                  const grains::GrainError& e, long step, double t, double dt) {
  const Error named = grain_refusal(c, names, system, e, "", GrainAt::now);
  char at[128];
  std::snprintf(at, sizeof at, "in step %ld (t = %.6g s to %.6g s): ", step + 1, t, t + dt);
  return Error(at + named.message(), named.where(), named.hint());
}

template <int dim>
Error setup_refusal(const Case& c, const Names& names, const grains::GrainSystem<dim>& system,
                    const grains::GrainError& e, const std::string& when, GrainAt at) {
  const Error named = grain_refusal(c, names, system, e, "", at);
  return Error(when + named.message(), named.where(), named.hint());
}

template <int dim>
DivergenceError run_divergence(const Case& c, const Names& names, const grains::GrainSystem<dim>& system,
                               const grains::GrainDivergenceError& e, long step, double t, double dt) {
  char at[128];
  std::snprintf(at, sizeof at, "in step %ld (t = %.6g s to %.6g s): ", step + 1, t, t + dt);
  if (e.particle() < 0) return DivergenceError(at + e.message(), e.where(), e.hint());
  return DivergenceError(at + e.message() + ", in " + std::to_string(e.n_bodies()) + " of " +
                             std::to_string(system.bodies.size()) + " bodies (the first named)",
                         c.source + ": " + grain_name(c, names, system, e.particle(), GrainAt::now), e.hint());
}

template <int dim>
grains::PeriodicBox<dim> periodic_box(const Case& c) {
  grains::PeriodicBox<dim> box;
  const std::vector<double>* span[] = {&c.periodic.x, &c.periodic.y, &c.periodic.z};
  for (int k = 0; k < dim; ++k)
    if (span[k]->size() == 2) {
      box.axis[static_cast<std::size_t>(k)] = true;
      box.lo[k] = (*span[k])[0];
      box.hi[k] = (*span[k])[1];
    }
  box.lees_edwards = c.periodic.shear_rate != 0.0;
  box.shear_rate = c.periodic.shear_rate;
  return box;
}

template <int dim>
grains::PeriodicBox<dim> coupled_periodic_box(const Case& c, const Vec<dim>& mesh_lo, const Vec<dim>& mesh_hi) {
  static const char* axis_name[] = {"x", "y", "z"};
  grains::PeriodicBox<dim> box;
  box.lo = mesh_lo;
  box.hi = mesh_hi;
  const double size = (mesh_hi - mesh_lo).norm();
  auto text = [](double x) {
    std::ostringstream o;
    o << x;
    return o.str();
  };
  for (std::size_t i = 0; i < c.fluid.boundaries.size(); ++i) {
    const auto& b = c.fluid.boundaries[i];
    if (b.type != "periodic") continue;
    const std::string key = "fluid.boundaries[" + std::to_string(i) + "].offset";
    const Vec<dim> offset = to_vec<dim>(b.offset);
    int axis = -1, n_axes = 0;
    for (int k = 0; k < dim; ++k)
      if (std::abs(offset[k]) > 1e-9 * size) axis = k, ++n_axes;
    if (n_axes != 1)
      throw Error("key " + key + " is not along one axis: grains in a fluid are periodic only in an axis-aligned box",
                  c.source, "give the periodic pairs offsets along x, y or z (a box periodic along its axes)");
    const double period = std::abs(offset[axis]), extent = mesh_hi[axis] - mesh_lo[axis];
    if (std::abs(period - extent) > 1e-9 * size)
      throw Error("key " + key + " (" + text(period) + " m along " + axis_name[axis] +
                      ") is not the fluid mesh's length along that axis (" + text(extent) +
                      " m): the grains' periodic box is the mesh's bounding box",
                  c.source, "make the periodic faces the mesh's opposite faces");
    box.axis[static_cast<std::size_t>(axis)] = true;
  }
  const grains::PeriodicBox<dim> given = periodic_box<dim>(c);
  for (int k = 0; k < dim; ++k) {
    const std::string key = std::string("periodic.") + axis_name[k];
    if (given.axis[static_cast<std::size_t>(k)] && !box.axis[static_cast<std::size_t>(k)])
      throw Error("key " + key + " is given but the fluid is not periodic along " + axis_name[k], c.source,
                  "give the fluid a periodic boundary pair along that axis (fluid.boundaries type = \"periodic\"), or "
                  "remove " +
                      key);
    if (given.axis[static_cast<std::size_t>(k)] &&
        (std::abs(given.lo[k] - box.lo[k]) > 1e-9 * size || std::abs(given.hi[k] - box.hi[k]) > 1e-9 * size))
      throw Error("key " + key + " = [" + text(given.lo[k]) + ", " + text(given.hi[k]) +
                      "] does not agree with the fluid's periodic faces along " + axis_name[k] + " ([" +
                      text(box.lo[k]) + ", " + text(box.hi[k]) + "], from fluid.boundaries and fluid.mesh)",
                  c.source, "remove " + key + " (the fluid's periodic pairs give it) or correct it");
  }
  for (int k = 0; k < dim; ++k)
    if (!box.axis[static_cast<std::size_t>(k)]) box.lo[k] = box.hi[k] = 0.0;
  return box;
}

template <int dim>
void set_periodic(const Case& c, const grains::PeriodicBox<dim>& box, grains::GrainSystem<dim>& system,
                  bool initial_overlaps, const Names& names) {
  const std::vector<std::string> tags = c.fixed_tags();
  try {
    system.set_periodic(box, tags, initial_overlaps);  // (fixed group g is the set of tag tags[g])
  } catch (const grains::GrainError& e) {
    // a grain overlapping another across a face or a wall's image (periodic_overlaps, validate_wall_images),
    // a free set's grain another set's or a wall's (validate_free_set_images), a body outside the span, a
    // fixed body outside a Lees-Edwards box's y span (check_lees_edwards): its [[grains]] entry (a pair: both)
    throw grain_refusal(c, names, system, e, " (key periodic)");
  } catch (const grains::FixedSetError& e) {
    // a free set the box does not take (GrainSystem::check_fixed_motions): its grain set's key
    const std::size_t g = std::size_t(e.group());
    for (std::size_t i = 0; i < c.grains.size(); ++i)
      if (c.grains[i].fixed && g < tags.size() && c.fixed_set_tag(i) == tags[g])
        throw Error(e.message(),
                    c.source + ": grains[" + std::to_string(i) + "]" + free_set_key(c.grains[i], e.rotation()) +
                        " (with key periodic)",
                    e.hint());
    throw Error(e.message(), c.source + ": " + e.where() + " (key periodic)", e.hint());
  } catch (const Error& e) {  // the box's own (a span, a wall on a face or longer than the period)
    throw Error(e.message(), c.source + ": " + e.where() + " (key periodic)", e.hint());
  }
  // The minimum image's period length, checked by the first list build too: here `check` sees it.
  try {
    system.check_period_lengths();
  } catch (const Error& e) {
    std::string key = "periodic";
    for (int k = 0; k < dim; ++k)
      if (box.axis[std::size_t(k)] && e.message().find(std::string("along ") + "xyz"[k] + " ") != std::string::npos)
        key += std::string(".") + "xyz"[k];
    throw Error(e.message(), c.source + ": key " + key, e.hint());
  }
  // A motion from motion_start > 0 is set by the run loop in the step that holds its start, after the
  // box's checks (the grain system checks it then too): refused here already, so that `check` sees it.
  static const char* axis_name[] = {"x", "y", "z"};
  for (std::size_t i = 0; i < c.boundaries.size(); ++i) {
    const BoundaryCase& b = c.boundaries[i];
    if (!(b.motion_start > 0) || (b.velocity.empty() && b.angular_velocity.empty())) continue;
    typename Dim<dim>::Spin w = Dim<dim>::Spin::Zero();
    for (int a = 0; a < Dim<dim>::n_spin && a < int(b.angular_velocity.size()); ++a)
      w[a] = b.angular_velocity[std::size_t(a)];
    const int k = box.moved_axis(Vec<dim>::Zero(), w);  // a translation may slide it along the axis
    if (k >= 0)
      throw Error(
          std::string("the boundary's prescribed rotation (from motion_start) moves it along the periodic axis ") +
              axis_name[k],
          c.source + ": boundary " + b.name + " (key boundaries[" + std::to_string(i) + "])",
          "walls repeat with the periodic box: supported are translations (also along the periodic axes, a "
          "sliding wall) and, in 3D, rotations about the periodic axis");
  }
}

template <int dim>
Names build_system(const Case& c, grains::GrainSystem<dim>& system) {
  // a coupled case's box is the fluid's: CoupledRun passes it (coupled_run.cpp); without it, none
  const bool coupled = c.fluid.enabled() && !c.grains.empty();
  return build_system(c, system, coupled ? grains::PeriodicBox<dim>{} : periodic_box<dim>(c));
}

namespace {
// build_system's work; log_sets: its log lines of the sets and of a case with no grains (not when restart_names
// builds them again)
template <int dim>
Names build_system(const Case& c, grains::GrainSystem<dim>& system, const grains::PeriodicBox<dim>& fill_box,
                   bool log_sets) {
  Names names;
  for (const auto& m : c.materials) names.materials.push_back(m.name);
  for (const char* builtin : {"grain", "wall"})
    if (std::find(names.materials.begin(), names.materials.end(), builtin) == names.materials.end())
      names.materials.push_back(builtin);
  const int n = int(names.materials.size());
  system.set_n_materials(n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      system.set_friction(i, j, c.contact.friction);
      system.set_rolling_friction(i, j, c.contact.rolling_friction);
    }
  for (const auto& f : c.friction) {
    system.set_friction(material_id(names, f.pair[0]), material_id(names, f.pair[1]), f.mu);
    system.set_rolling_friction(material_id(names, f.pair[0]), material_id(names, f.pair[1]), f.rolling_friction);
  }
  system.gravity = to_vec<dim>(c.gravity_vector());
  system.parameters = solver_parameters(c.contact);
  for (std::size_t i = 0; i < c.boundaries.size(); ++i) add_boundary(c, i, system, names);
  add_grain_sets(c, system, names, fill_box, log_sets);
  set_fixed_motions(c, system);
  if (system.n_bodies() == 0 && log_sets) log::warning("the case has no grains");
  Vec<dim> lo = Vec<dim>::Zero(), hi = Vec<dim>::Zero();
  if (!c.domain_min.empty()) lo = to_vec<dim>(c.domain_min), hi = to_vec<dim>(c.domain_max);
  try {
    // (fixed group g is the set of tag fixed_tags()[g])
    system.validate(grains::initial_overlap_tolerance, lo, hi, c.fixed_tags());
  } catch (const grains::GrainError& e) {
    // a grain overlapping another or a wall, or outside; a free set's grain another set's or a wall: its
    // entry (a pair: both)
    throw grain_refusal(c, names, system, e);
  } catch (const Error& e) {
    throw Error(e.message(), c.source + ": " + e.where(), e.hint());
  }
  const bool coupled = c.fluid.enabled() && !c.grains.empty();
  // a coupled case: the fluid's (coupled_run.cpp)
  if (!coupled) set_periodic(c, periodic_box<dim>(c), system, true, names);
  if (c.periodic.affine_velocity) {  // Lees-Edwards: the grains start on the affine field (case.cpp)
    const auto& box = system.periodic();
    const double y_mid = 0.5 * (box.lo[1] + box.hi[1]);
    for (std::size_t b = 0; b < system.n_bodies(); ++b)  // a fixed set keeps its own velocity
      if (!system.bodies.fixed[b]) system.bodies.v[b][0] += box.shear_rate * (system.bodies.x[b][1] - y_mid);
  }
  return names;
}
}  // namespace

template <int dim>
Names build_system(const Case& c, grains::GrainSystem<dim>& system, const grains::PeriodicBox<dim>& fill_box) {
  return build_system(c, system, fill_box, true);
}

template <int dim>
Names restart_names(const Case& c, const grains::GrainSystem<dim>& system, const grains::PeriodicBox<dim>& fill_box) {
  try {
    grains::GrainSystem<dim> built;
    Names names = build_system(c, built, fill_box, false);
    // every grain of the same body and radius (neither changes in a run): a CSV file changed since the run
    // began with its row count kept (rows swapped or edited) would name other rows
    if (built.n_bodies() == system.n_bodies() && built.particles.body == system.particles.body &&
        built.particles.radius == system.particles.radius)
      return names;
  } catch (const std::exception&) {  // a CSV file gone or unreadable since the run began: the index naming
  }
  return {};
}

template <int dim>
void set_fixed_motions(const Case& c, grains::GrainSystem<dim>& system) {
  const std::vector<std::string> fixed_tags = c.fixed_tags();
  for (std::size_t i = 0; i < c.grains.size(); ++i) {
    const GrainSetCase& g = c.grains[i];
    if (!g.fixed || (g.motion_start == 0 && g.motion_end == 0 && g.free.empty() && !g.free_rotation)) continue;
    const int group = int(std::find(fixed_tags.begin(), fixed_tags.end(), c.fixed_set_tag(i)) - fixed_tags.begin());
    typename grains::GrainSystem<dim>::FixedMotion m;
    m.velocity = to_vec<dim>(g.velocity);
    if (!g.free_rotation)  // a freely rotating set starts at its bodies' angular velocity (build_grain_set)
      for (std::size_t k = 0; k < g.angular_velocity.size(); ++k) m.angular_velocity[int(k)] = g.angular_velocity[k];
    if (g.motion_start > 0) m.start = g.motion_start;
    if (g.motion_end > 0) m.end = g.motion_end;
    for (const auto& a : g.free) m.free[std::size_t(a[0] - 'x')] = true;
    if (!g.load.empty()) m.load = to_vec<dim>(g.load);
    m.mass = g.mass;
    if (g.free_rotation) {  // free rotation (fixed_sets.cpp)
      m.free_rotation = true;
      if (dim == 3)  // any direction (set_fixed_motion normalises it); 2D: z
        m.rotation_axis = Eigen::Vector3d(g.rotation_axis[0], g.rotation_axis[1], g.rotation_axis[2]);
      m.has_pivot = !g.pivot.empty();
      if (m.has_pivot) m.pivot = to_vec<dim>(g.pivot);
      m.torque = g.torque;
      m.inertia = g.inertia;
    }
    try {
      system.set_fixed_motion(group, m);
    } catch (const grains::FixedSetError& e) {
      throw Error(e.message(), c.source + ": grains[" + std::to_string(i) + "]" + free_set_key(g, e.rotation()),
                  e.hint());
    } catch (const Error& e) {
      throw Error(e.message(), c.source + ": grains[" + std::to_string(i) + "]" + free_set_key(g, false), e.hint());
    }
  }
}

template std::string grain_name<2>(const Case&, const Names&, const grains::GrainSystem<2>&, int, GrainAt);
template std::string grain_name<3>(const Case&, const Names&, const grains::GrainSystem<3>&, int, GrainAt);
template DivergenceError run_divergence<2>(const Case&, const Names&, const grains::GrainSystem<2>&,
                                           const grains::GrainDivergenceError&, long, double, double);
template DivergenceError run_divergence<3>(const Case&, const Names&, const grains::GrainSystem<3>&,
                                           const grains::GrainDivergenceError&, long, double, double);
template Error setup_refusal<2>(const Case&, const Names&, const grains::GrainSystem<2>&, const grains::GrainError&,
                                const std::string&, GrainAt);
template Error setup_refusal<3>(const Case&, const Names&, const grains::GrainSystem<3>&, const grains::GrainError&,
                                const std::string&, GrainAt);
template Error run_refusal<2>(const Case&, const Names&, const grains::GrainSystem<2>&, const grains::GrainError&, long,
                              double, double);
template Error run_refusal<3>(const Case&, const Names&, const grains::GrainSystem<3>&, const grains::GrainError&, long,
                              double, double);
template void set_fixed_motions<2>(const Case&, grains::GrainSystem<2>&);
template void set_fixed_motions<3>(const Case&, grains::GrainSystem<3>&);
template void start_motion<2>(const BoundaryCase&, grains::GrainSystem<2>&, double);
template void start_motion<3>(const BoundaryCase&, grains::GrainSystem<3>&, double);
template Names build_system<2>(const Case&, grains::GrainSystem<2>&);
template grains::PeriodicBox<2> periodic_box<2>(const Case&);
template grains::PeriodicBox<3> periodic_box<3>(const Case&);
template grains::PeriodicBox<2> coupled_periodic_box<2>(const Case&, const Vec<2>&, const Vec<2>&);
template grains::PeriodicBox<3> coupled_periodic_box<3>(const Case&, const Vec<3>&, const Vec<3>&);
template void set_periodic<2>(const Case&, const grains::PeriodicBox<2>&, grains::GrainSystem<2>&, bool, const Names&);
template void set_periodic<3>(const Case&, const grains::PeriodicBox<3>&, grains::GrainSystem<3>&, bool, const Names&);
template Names build_system<3>(const Case&, grains::GrainSystem<3>&);
template Names build_system<2>(const Case&, grains::GrainSystem<2>&, const grains::PeriodicBox<2>&);
template Names build_system<3>(const Case&, grains::GrainSystem<3>&, const grains::PeriodicBox<3>&);
template Names restart_names<2>(const Case&, const grains::GrainSystem<2>&, const grains::PeriodicBox<2>&);
template Names restart_names<3>(const Case&, const grains::GrainSystem<3>&, const grains::PeriodicBox<3>&);
template std::vector<Vec<2>> shape_offsets<2>(const std::string&, int, int);
template std::vector<Vec<3>> shape_offsets<3>(const std::string&, int, int);

}  // namespace grainflow::sim
