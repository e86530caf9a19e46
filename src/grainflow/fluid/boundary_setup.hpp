#pragma once
// Internal to the fluid module (solver.cpp and its tests): the parts of Solver::setup() that read the boundary
// conditions by physical name, as functions of the mesh and the conditions. docs/fluid.md "Boundary conditions".
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "grainflow/fluid/solver.hpp"
#include "grainflow/mesh/mesh.hpp"

namespace grainflow::fluid::detail {

template <int dim>
using Conditions = std::map<std::string, BoundaryCondition<dim>>;

// A facet listed once, with the first condition that lists it (facets_once).
template <int dim>
struct ListedFacet {
  int facet;
  const BoundaryCondition<dim>* condition;
};

// The facets of the conditions `selected` takes, each piece of boundary once (a gmsh entity in two physical groups
// is listed once per group), in the order of the names and then of their facets, each with the first condition
// that lists it; `again(first, other, facet)` sees every further condition listing a facet (may be empty).
// on_boundary: only facets of the mesh's boundary (no baffles: a named facet with elements on both sides).
template <int dim>
std::vector<ListedFacet<dim>> facets_once(
    const mesh::Mesh<dim>& mesh, const Conditions<dim>& conditions,
    const std::function<bool(const BoundaryCondition<dim>&)>& selected, bool on_boundary,
    const std::function<void(const BoundaryCondition<dim>&, const BoundaryCondition<dim>&, int)>& again);

// Throws grainflow::Error where two conditions on one facet contradict each other: an open name and any other
// condition, or a velocity and a wall or another velocity, except where both hold u = 0 before the run (a wall, a
// velocity set as the constant zero: BoundaryCondition::zero_velocity). The message names the first such pair (a
// clash with an open name first), the number of facets they share and where the first is.
template <int dim>
void check_facet_clashes(const mesh::Mesh<dim>& mesh, const Conditions<dim>& conditions);

// A slip normal held at a node: an area-weighted normal sum, and the slip names (their order among the slip
// conditions) whose facet groups it holds.
template <int dim>
struct HeldNormal {
  Vec<dim> sum;
  std::vector<int> names;
};

// The merge between slip names at one node: `groups` holds each name's facet groups at the node (one name each, in
// the order of the names), the result the sums the node holds, in the order of their first group. Of the sums of no
// common name within 17.5 degrees (the Gram-Schmidt bound) of each other, the closest two join, until none are left:
// the same sums in any order of the names; sums sharing a name never join.
template <int dim>
std::vector<HeldNormal<dim>> merge_slip_normals(const std::vector<HeldNormal<dim>>& groups);

// The slip constraint of every node: `n_normals[i]` normals (0: not a slip node) and `frame[i]`, an orthonormal
// basis with the normals first, from the slip conditions' facets. `prescribed[i]` marks the nodes of a wall or
// velocity (they hold no normal); source_of as Solver::periodic_sources (an image's facets go to its source).
template <int dim>
void slip_frames(const mesh::Mesh<dim>& mesh, const Conditions<dim>& conditions, const std::vector<int>& source_of,
                 const std::vector<char>& prescribed, std::vector<Eigen::Matrix<double, dim, dim>>& frame,
                 std::vector<int>& n_normals);

}  // namespace grainflow::fluid::detail
