#include "grainflow/fluid/boundary_setup.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <utility>

#include "grainflow/core/error.hpp"

namespace grainflow::fluid::detail {

template <int dim>
std::vector<ListedFacet<dim>> facets_once(
    const mesh::Mesh<dim>& mesh, const Conditions<dim>& conditions,
    const std::function<bool(const BoundaryCondition<dim>&)>& selected, bool on_boundary,
    const std::function<void(const BoundaryCondition<dim>&, const BoundaryCondition<dim>&, int)>& again) {
  // A named facet inside the mesh (a baffle) has an element on each side.
  const auto inside = [&](int f) {
    const auto& fc = mesh.facets()[static_cast<std::size_t>(f)];
    const int e = mesh.facet_element(f);
    const auto& s = mesh.simplices()[static_cast<std::size_t>(e)];
    for (int k = 0; k <= dim; ++k)
      if (std::find(fc.begin(), fc.end(), s[static_cast<std::size_t>(k)]) == fc.end()) return mesh.neighbour(e, k) >= 0;
    return false;
  };
  std::vector<ListedFacet<dim>> listed;
  std::vector<std::pair<std::array<int, dim>, std::size_t>> keyed;  // sorted nodes, position in listed
  for (const auto& [name, bc] : conditions)
    if (selected(bc))
      for (int f : mesh.facets_of(name))
        if (!on_boundary || (mesh.facet_element(f) >= 0 && !inside(f))) {
          auto key = mesh.facets()[static_cast<std::size_t>(f)];
          std::sort(key.begin(), key.end());
          keyed.emplace_back(key, listed.size());
          listed.push_back({f, &bc});
        }
  std::sort(keyed.begin(), keyed.end());  // equal keys: the first listed first
  std::vector<char> keep(listed.size(), 1);
  for (std::size_t j = 1; j < keyed.size(); ++j)
    if (keyed[j].first == keyed[j - 1].first) {
      const std::size_t first = keyed[j - 1].second, other = keyed[j].second;
      keyed[j].second = first;  // a third name compares with the first too
      if (again) again(*listed[first].condition, *listed[other].condition, listed[other].facet);
      keep[other] = 0;
    }
  std::size_t n = 0;
  for (std::size_t j = 0; j < keep.size(); ++j)
    if (keep[j]) listed[n++] = listed[j];
  listed.resize(n);
  return listed;
}

template <int dim>
void check_facet_clashes(const mesh::Mesh<dim>& mesh, const Conditions<dim>& conditions) {
  const auto name_of = [&](const BoundaryCondition<dim>* bc) {
    for (const auto& [name, c] : conditions)
      if (&c == bc) return name;
    return std::string();
  };
  // An open name and another condition on one facet contradict each other (a prescribed traction, so flow through the
  // facet, against no penetration or a prescribed velocity): the other won at the nodes (slip, wall and velocity all
  // come before open), so the outlet a user meant was a closed wall or an inflow, and with slip the open pressure term
  // <eps p0, w . n> still reached the nodes' tangential rows (zero on a straight wall, not on a curved one). So it is
  // refused, as two open names that disagree are (SharedFacets.AnOpenAndA*NameOnOneFacetAreRefused*). So are a
  // velocity and a wall, or two velocities, on one facet: the wall (or the later velocity name) won at the nodes,
  // silently, and a velocity given as a function (of time, or a Python callable) cannot be compared with the other
  // one here, so they are refused even where they would agree (SharedFacets.AVelocityAndAWall*). Two walls agree, and
  // so do a wall and a velocity set as the constant zero, or two such velocities: u = 0 either way, at every node of
  // the facet, whichever wins there (BoundarySetup.AZeroVelocityOnAWallsFacet*; before 2026-12-16 refused). A
  // slip and a wall or velocity name on one facet are not refused: the wall or velocity wins there, as at a node, with
  // no term left over. Names meeting at nodes only (a lid's end on the side walls) keep the priority above.
  const auto prescribed = [](const BoundaryCondition<dim>& bc) {
    return bc.type == BoundaryType::wall || bc.type == BoundaryType::velocity;
  };
  const auto at_rest = [](const BoundaryCondition<dim>& bc) {  // u = 0, known before the run
    return bc.type == BoundaryType::wall || (bc.type == BoundaryType::velocity && bc.zero_velocity);
  };
  // The pair in the message's order (the open one first, else a velocity first), or nullptrs where they agree.
  const auto clash =
      [&](const BoundaryCondition<dim>& a,
          const BoundaryCondition<dim>& b) -> std::pair<const BoundaryCondition<dim>*, const BoundaryCondition<dim>*> {
    if ((a.type == BoundaryType::open) != (b.type == BoundaryType::open))
      return a.type == BoundaryType::open ? std::pair{&a, &b} : std::pair{&b, &a};
    if (&a != &b && prescribed(a) && prescribed(b) &&
        (a.type == BoundaryType::velocity || b.type == BoundaryType::velocity) && !(at_rest(a) && at_rest(b)))
      return a.type == BoundaryType::velocity ? std::pair{&a, &b} : std::pair{&b, &a};
    return {nullptr, nullptr};
  };
  // The first clash of each kind (0: with an open name, reported first; 1: of two prescribed velocities or a velocity
  // and a wall), the count of its facets and the first one.
  const BoundaryCondition<dim>* pairs[2][2] = {{nullptr, nullptr}, {nullptr, nullptr}};
  int counts[2] = {0, 0}, first_facets[2] = {-1, -1};
  facets_once<dim>(
      mesh, conditions, [](const BoundaryCondition<dim>&) { return true; }, false,
      [&](const BoundaryCondition<dim>& a, const BoundaryCondition<dim>& b, int f) {
        const auto [one, other_bc] = clash(a, b);
        if (!one) return;
        const int k = one->type == BoundaryType::open ? 0 : 1;
        if (!pairs[k][0]) pairs[k][0] = one, pairs[k][1] = other_bc, first_facets[k] = f;
        if (pairs[k][0] == one && pairs[k][1] == other_bc) ++counts[k];
      });
  const int k = pairs[0][0] ? 0 : 1;
  const auto* const* pair = pairs[k];
  const int shared = counts[k], first_facet = first_facets[k];
  if (pair[0]) {
    Vec<dim> centre = Vec<dim>::Zero();
    for (int i : mesh.facets()[static_cast<std::size_t>(first_facet)])
      centre += mesh.nodes()[static_cast<std::size_t>(i)];
    centre /= dim;
    std::string at;
    for (int d = 0; d < dim; ++d) {
      char c[32];
      std::snprintf(c, sizeof c, "%s%g", d ? ", " : "(", centre[d]);
      at += c;
    }
    const auto kind_of = [](BoundaryType t) {
      return t == BoundaryType::slip ? "slip" : t == BoundaryType::wall ? "wall" : "velocity";
    };
    const BoundaryType other = pair[1]->type;
    const std::string where =
        " share " + std::to_string(shared) + (shared == 1 ? " facet" : " facets") + ", the first at " + at + "): ";
    const std::string hint =
        "take the shared facets out of one of the two physical groups, so that each facet has one condition: in "
        "gmsh, put each curve or surface in one group" +
        std::string(other == BoundaryType::wall
                        ? "; a group without a condition in [[fluid.boundaries]] is a no-slip wall"
                        : "");
    if (pair[0]->type == BoundaryType::open) {
      char p0[48];
      std::snprintf(p0, sizeof p0, " (pressure %g Pa)", pair[0]->pressure);
      const std::string why = other == BoundaryType::slip
                                  ? "a slip facet does not; slip would win there, closing the outlet"
                              : other == BoundaryType::wall
                                  ? "a no-slip wall holds it at rest; the wall would win there, closing the outlet"
                                  : "a velocity facet prescribes the velocity; the prescribed velocity would win there";
      throw Error("the open boundary \"" + name_of(pair[0]) + "\"" + p0 + " and the " + kind_of(other) +
                      " boundary \"" + name_of(pair[1]) + "\"" + where + "an open facet lets the fluid through, " + why,
                  "fluid::Solver boundary conditions", hint);
    }
    // A velocity and a wall or another velocity: the wall wins at the nodes, or of two velocities the later name
    // (conditions is ordered by name, the later one assigned last).
    const std::string why =
        other == BoundaryType::wall
            ? "a velocity facet prescribes the velocity, a no-slip wall u = 0; the wall would win there (only a "
              "velocity of the constant zero agrees with a wall: numbers, or expressions of neither position nor "
              "time, that give 0)"
            : "each prescribes the velocity there, and they cannot be compared before the run (a function of "
              "position and time); \"" +
                  std::max(name_of(pair[0]), name_of(pair[1])) +
                  "\" would win there (only two velocities of the constant zero agree)";
    throw Error("the velocity boundary \"" + name_of(pair[0]) + "\" and the " + kind_of(other) + " boundary \"" +
                    name_of(pair[1]) + "\"" + where + why,
                "fluid::Solver boundary conditions", hint);
  }
}
namespace {

// The bounds of the slip normals (slip_frames): a direction counts as new when its part off the span already held
// exceeds new_direction (0.3, the sine of 17.5 degrees); the cosine of the feature angle within one name (34.9
// degrees); the cosine of 17.5 degrees, the bound between names.
constexpr double new_direction = 0.3;
constexpr double same_direction = 1 - 2 * new_direction * new_direction;
const double same_between_names = std::sqrt(1 - new_direction * new_direction);

// |a x b| (2D: |a0 b1 - a1 b0|), the same bits for (b, a).
template <int dim>
double cross_norm(const Vec<dim>& a, const Vec<dim>& b) {
  if constexpr (dim == 2) {
    return std::abs(a[0] * b[1] - a[1] * b[0]);
  } else {
    return a.cross(b).norm();
  }
}

// Which of the sums held at a node span its slip constraint, chosen from their directions alone, not from their
// order (RH3, session 28): the two furthest apart (the largest |d_j x d_l|, so the best-conditioned pair), if more than
// new_direction (17.5 degrees) apart, else the first sum alone (all within 17.5 degrees of one line); in 3D then the
// sum furthest off their plane, if more than new_direction off it. The others lie within new_direction of the span so
// chosen. Gram-Schmidt in the sums' order took the first two and dropped a third near their plane, so that where three
// sums stay apart but near one plane the tangent, or whether the node held u = 0, followed the order of the names
// (BoundarySetup.ThreeSlipFacesNearOnePlane*). Exact ties of |d_j x d_l| go to the first pair in the sums' order.
template <int dim>
std::vector<char> spanning_sums(const std::vector<HeldNormal<dim>>& held) {
  std::vector<char> use(held.size(), 0);
  use[0] = 1;
  if (held.size() == 1) return use;
  std::vector<Vec<dim>> d;
  for (const HeldNormal<dim>& h : held) d.push_back(h.sum.normalized());
  std::size_t best_j = 0, best_l = 0;
  double best = -1;
  for (std::size_t j = 0; j < d.size(); ++j)
    for (std::size_t l = j + 1; l < d.size(); ++l)
      if (const double c = cross_norm<dim>(d[j], d[l]); c > best) best = c, best_j = j, best_l = l;
  if (best <= new_direction) return use;
  use[0] = 0, use[best_j] = 1, use[best_l] = 1;
  if constexpr (dim == 3) {
    const Vec<dim> c = d[best_j].cross(d[best_l]);  // (l, j): -c, the same |c . d|
    std::size_t third = d.size();
    double off = new_direction * c.norm();  // |c . d| / |c|, the part of d off the pair's plane, beyond new_direction
    for (std::size_t q = 0; q < d.size(); ++q)
      if (!use[q] && std::abs(c.dot(d[q])) > off) off = std::abs(c.dot(d[q])), third = q;
    if (third < d.size()) use[third] = 1;
  }
  return use;
}

}  // namespace

// Between names, groups within the Gram-Schmidt bound of each other (the part of one off the other at most
// new_direction: 17.5 degrees) join into one sum, so that names meeting almost flat hold the normal one name over all
// of them would (SlipNames.*; before 2026-12-16, the first name's normal alone, and mass crossed the others there).
// Closest first: of all the pairs of sums that share no name, the two whose directions are closest join, and the
// joined sum is compared again with the others, until no two are within the bound (agglomerative clustering). So the
// result does not depend on the order of the names: before, a group joined the first sum held within the bound (then
// a grown sum the first other within it), and a name within 17.5 degrees of two others that are further apart joined
// the one whose name came first, not the nearer one: renaming the groups moved the constrained plane at a 3D node
// (BoundarySetup.ANameBetweenTwoOthersJoinsTheNearerInAnyOrder*). Four names meeting at a node join into one sum in
// any order (SlipNames.FourSlipNames*). Sums sharing a name never join (the grouping within a name, by the feature
// angle, is kept), nor do sums further apart (a 90-degree corner: one normal per face). A joined sum adds its groups'
// sums in the order of the groups, and the sums are listed in the order of their first group, so that two names that
// join give the sum, and Gram-Schmidt the frame, of before bit for bit. Gram-Schmidt (slip_frames) would drop any of
// the joined directions anyway, each lying within 17.5 degrees of one held.
template <int dim>
std::vector<HeldNormal<dim>> merge_slip_normals(const std::vector<HeldNormal<dim>>& groups) {
  const auto apart = [](const HeldNormal<dim>& a, const HeldNormal<dim>& b) {
    for (int k : a.names)
      if (std::find(b.names.begin(), b.names.end(), k) != b.names.end()) return false;
    return true;
  };
  std::vector<HeldNormal<dim>> held = groups;
  std::vector<std::vector<std::size_t>> members(held.size());  // per sum, its groups (positions in `groups`)
  for (std::size_t j = 0; j < held.size(); ++j) members[j] = {j};
  for (;;) {
    std::size_t best_j = held.size(), best_l = 0;
    double best = same_between_names;  // the closest pair: the largest cosine, at least the bound's
    for (std::size_t j = 0; j < held.size(); ++j)
      for (std::size_t l = j + 1; l < held.size(); ++l) {
        if (!apart(held[j], held[l])) continue;
        const double c = held[j].sum.normalized().dot(held[l].sum.normalized());
        if (c > best || (c == best && best_j == held.size())) best = c, best_j = j, best_l = l;
      }
    if (best_j == held.size()) return held;
    auto& joined = members[best_j];
    joined.insert(joined.end(), members[best_l].begin(), members[best_l].end());
    std::sort(joined.begin(), joined.end());
    HeldNormal<dim>& h = held[best_j];
    h.sum = groups[joined[0]].sum;
    for (std::size_t k = 1; k < joined.size(); ++k) h.sum += groups[joined[k]].sum;
    h.names.insert(h.names.end(), held[best_l].names.begin(), held[best_l].names.end());
    held.erase(held.begin() + static_cast<std::ptrdiff_t>(best_l));
    members.erase(members.begin() + static_cast<std::ptrdiff_t>(best_l));
  }
}

// Slip: per node, the normals of each slip boundary through it, then an orthonormal basis of their
// span (a corner of two slip walls constrains both normals). A direction counts as new when its part
// off the span already held exceeds new_direction (0.3, the sine of 17.5 degrees). Within one
// boundary, the facets at a node are grouped by direction: a facet joins the first group whose area-weighted
// mean normal m it meets at no more than the feature angle, n.m >= 1 - 2 new_direction^2 (34.9
// degrees: averaging two facets at that angle leaves each one's normal exactly new_direction off the
// held one, the bound Gram-Schmidt applies between boundaries). A finely meshed curved wall (a
// circle of 11 or more segments turns at most 32.7 degrees per node) keeps one mean normal, so that
// it slides (the normals of a polygon held one by one at each vertex would pin the vertices: no
// slip); a sharp edge or corner of the boundary (a box's 90 degrees) holds one normal per face, so
// that no fluid passes through either face there (2D corner and 3D vertex: u = 0; 3D edge: u along
// the edge). Greedy in facet order, but independent of it at a node whose facet normals all lie within
// the feature angle of one another (each running mean is then within it of every facet). Between names, the groups
// at a node merge as merge_slip_normals says; which of the merged sums span the constraint, spanning_sums.
template <int dim>
void slip_frames(const mesh::Mesh<dim>& mesh, const Conditions<dim>& conditions, const std::vector<int>& source_of,
                 const std::vector<char>& prescribed, std::vector<Eigen::Matrix<double, dim, dim>>& frame,
                 std::vector<int>& n_normals) {
  using Point = Vec<dim>;
  const int n_nodes = mesh.n_nodes();
  frame.assign(n_nodes, Eigen::Matrix<double, dim, dim>::Zero());
  n_normals.assign(n_nodes, 0);
  // At a periodic seam a node's facets lie on both sides: those of a (non-wall) image go to its source's groups, moved
  // by the period (a translation: the same normals), so the tied node holds the normal an interior node of the wall
  // would (SlipSeam.CurvedSlipFloorAcrossAPeriodicSeamPassesNoMass*; before, the source's side only, and the image's
  // normal, up to 10.6 degrees off on a wavy floor of 16 segments, dropped by Gram-Schmidt below: mass crossed there).
  const auto grouped_at = [&](int i) { return source_of[i] >= 0 && !prescribed[i] ? source_of[i] : i; };
  std::vector<std::vector<HeldNormal<dim>>> named(n_nodes);  // per node, each name's groups, in the names' order
  std::vector<std::vector<Point>> groups(n_nodes);           // per node, the area-weighted normal sum of each group
  int name_index = -1;
  for (const auto& [name, bc] : conditions) {
    if (bc.type != BoundaryType::slip) continue;
    const auto nodes = mesh.nodes_of(name);
    ++name_index;
    for (int i : nodes) groups[grouped_at(i)].clear();
    for (int f : mesh.facets_of(name)) {
      double area;
      const Point n = mesh.facet_normal(f, &area);
      for (int i : mesh.facets()[f]) {
        i = grouped_at(i);
        auto same = std::find_if(groups[i].begin(), groups[i].end(), [&](const Point& sum) {
          return sum.norm() > 0 && sum.normalized().dot(n) >= same_direction;
        });
        if (same == groups[i].end()) same = groups[i].insert(groups[i].end(), Point::Zero());
        *same += area * n;  // from zero, as one sum per boundary was: unchanged where no edge is sharp
      }
    }
    for (int i : nodes)
      if (!prescribed[i] && grouped_at(i) == i)
        for (const Point& sum : groups[i])
          if (sum.norm() > 0) named[i].push_back({sum, {name_index}});
    for (int i : nodes) {  // a source off this name whose image is on it (the seam of a name on the image side only)
      const int src = grouped_at(i);
      if (src != i && !prescribed[src] && !std::binary_search(nodes.begin(), nodes.end(), src)) {
        for (const Point& sum : groups[src])
          if (sum.norm() > 0) named[src].push_back({sum, {name_index}});
        groups[src].clear();  // once, were it the source of several images (a doubly periodic corner)
      }
    }
  }
  // So a periodic image on a slip boundary (the edge of a periodic face and a slip face) holds no normal and is tied to
  // its source like a free image, its rows joining the source's, its facets constraining the source: kept as a slip
  // node of its own, its tangential rows would be half rows with a traction-free face, through which the flow leaves.
  for (int i = 0; i < n_nodes; ++i) {
    if (named[i].empty()) continue;
    const std::vector<HeldNormal<dim>> held = merge_slip_normals<dim>(named[i]);
    Eigen::Matrix<double, dim, dim> Q;
    // Gram-Schmidt over the sums `use` takes, in their order (that of their first names).
    const auto gram_schmidt = [&](const std::vector<char>& use) {
      int k = 0;
      for (std::size_t h = 0; h < held.size(); ++h) {
        if (!use[h]) continue;
        Point n = held[h].sum.normalized();
        for (int j = 0; j < k; ++j) n -= Q.col(j).dot(n) * Q.col(j);
        if (n.norm() > new_direction && k < dim) Q.col(k++) = n.normalized();
      }
      return k;
    };
    int k = gram_schmidt(std::vector<char>(held.size(), 1));
    const std::vector<char> spanning = spanning_sums<dim>(held);
    // A full frame both ways is u = 0 either way: the frame of before, bit for bit.
    if (!(k == dim && std::count(spanning.begin(), spanning.end(), 1) == dim)) k = gram_schmidt(spanning);
    n_normals[i] = k;
    // Complete with tangents.
    for (int axis = 0; axis < dim && k < dim; ++axis) {
      Point t = Point::Unit(axis);
      for (int j = 0; j < k; ++j) t -= Q.col(j).dot(t) * Q.col(j);
      if (t.norm() > 0.3) Q.col(k++) = t.normalized();
    }
    frame[i] = Q;
  }
}

#define GRAINFLOW_BOUNDARY_SETUP(dim)                                                                                  \
  template std::vector<ListedFacet<dim>> facets_once<dim>(                                                             \
      const mesh::Mesh<dim>&, const Conditions<dim>&, const std::function<bool(const BoundaryCondition<dim>&)>&, bool, \
      const std::function<void(const BoundaryCondition<dim>&, const BoundaryCondition<dim>&, int)>&);                  \
  template void check_facet_clashes<dim>(const mesh::Mesh<dim>&, const Conditions<dim>&);                              \
  template std::vector<HeldNormal<dim>> merge_slip_normals<dim>(const std::vector<HeldNormal<dim>>&);                  \
  template void slip_frames<dim>(const mesh::Mesh<dim>&, const Conditions<dim>&, const std::vector<int>&,              \
                                 const std::vector<char>&, std::vector<Eigen::Matrix<double, dim, dim>>&,              \
                                 std::vector<int>&);
GRAINFLOW_BOUNDARY_SETUP(2)
GRAINFLOW_BOUNDARY_SETUP(3)
#undef GRAINFLOW_BOUNDARY_SETUP

}  // namespace grainflow::fluid::detail
