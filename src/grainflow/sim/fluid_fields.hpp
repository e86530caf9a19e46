#pragma once
// The given fields of a fluid case as nodal arrays of the solver: porosity eps, drag coefficient
// gamma, solid velocity v (with the solid flux phi v = (1 - eps) v) and body force f, each a number
// or an expression of (x, y, z, t) (expression.hpp) from the [fluid] table, with [[fluid.regions]]
// overriding eps and gamma; and the prescribed boundary velocities and the initial velocity. The
// expressions are compiled once (here) and evaluated at every node when the fields are set: once
// for fields that do not depend on t, before every step for those that do.
#include <functional>
#include <memory>
#include <vector>

#include "grainflow/core/types.hpp"
#include "grainflow/fluid/solver.hpp"
#include "grainflow/mesh/mesh.hpp"
#include "grainflow/sim/case.hpp"

namespace grainflow::sim {

class Expression;
class VectorExpression;

template <int dim>
class FluidFields {
 public:
  using Point = Vec<dim>;

  // Compiles the expressions; throws grainflow::Error naming the file, the key and the character of
  // a wrong expression. The mesh must outlive this object.
  FluidFields(const Case& c, const mesh::Mesh<dim>& mesh);
  ~FluidFields();

  // Evaluates eps, gamma, v and f at the nodes at time t and hands them to the solver. Throws Error
  // naming the key, the node's position and t for a porosity outside (0, 1] or a negative drag.
  void apply(fluid::Solver<dim>& solver, double t);
  // Whether any of these fields changes with t (apply is then needed before every step).
  bool depend_on_time() const;
  // The drag coefficient of the last apply, per node [kg/(m^3 s)] (written to the output).
  const std::vector<double>& drag() const { return gamma_; }

  // The velocity of [[fluid.boundaries]] entry i (type velocity): its expression times the profile
  // shape and the ramp factor. Evaluated by the solver, one thread at a time.
  std::function<Point(const Point&, double)> boundary_velocity(std::size_t i,
                                                               std::function<double(const Point&)> shape) const;
  // Whether entry i's velocity is the constant zero (numbers, or expressions of neither position nor time, all 0):
  // set as such, it agrees with a wall on a shared facet (fluid::Solver::set_velocity, docs/fluid.md).
  bool boundary_velocity_is_zero(std::size_t i) const;
  // fluid.initial_velocity at x (t = 0); zero when the key is empty.
  std::function<Point(const Point&)> initial_velocity() const;
  bool has_initial_velocity() const;

 private:
  const Case& case_;
  const mesh::Mesh<dim>& mesh_;
  std::unique_ptr<Expression> porosity_, drag_;
  std::unique_ptr<VectorExpression> solid_velocity_, body_force_, initial_velocity_;
  std::vector<std::shared_ptr<VectorExpression>> boundary_velocities_;  // per [[fluid.boundaries]] entry
  std::vector<int> region_of_node_;                                     // last region holding the node, -1 if none
  std::vector<double> gamma_;
};

extern template class FluidFields<2>;
extern template class FluidFields<3>;

}  // namespace grainflow::sim
