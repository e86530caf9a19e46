#include "grainflow/sim/fluid_fields.hpp"

#include <cmath>
#include <cstdio>

#include "grainflow/core/error.hpp"
#include "grainflow/sim/expression.hpp"

namespace grainflow::sim {

namespace {

std::string where(const Case& c, const std::string& key) { return c.source + ": key " + key; }

std::string position_text(const double* x, int dim, double t) {
  char s[160];
  if (dim == 2)
    std::snprintf(s, sizeof s, "(x, y) = (%.6g, %.6g) m, t = %.6g s", x[0], x[1], t);
  else
    std::snprintf(s, sizeof s, "(x, y, z) = (%.6g, %.6g, %.6g) m, t = %.6g s", x[0], x[1], x[2], t);
  return s;
}

}  // namespace

template <int dim>
FluidFields<dim>::FluidFields(const Case& c, const mesh::Mesh<dim>& mesh) : case_(c), mesh_(mesh) {
  const FluidCase& f = c.fluid;
  porosity_ = std::make_unique<Expression>(f.porosity, where(c, "fluid.porosity"), dim);
  drag_ = std::make_unique<Expression>(f.drag, where(c, "fluid.drag"), dim);
  solid_velocity_ = std::make_unique<VectorExpression>(f.solid_velocity, where(c, "fluid.solid_velocity"), dim);
  body_force_ = std::make_unique<VectorExpression>(f.body_force, where(c, "fluid.body_force"), dim);
  initial_velocity_ = std::make_unique<VectorExpression>(f.initial_velocity, where(c, "fluid.initial_velocity"), dim);
  for (std::size_t i = 0; i < f.boundaries.size(); ++i)
    boundary_velocities_.push_back(std::make_shared<VectorExpression>(
        f.boundaries[i].velocity, where(c, "fluid.boundaries[" + std::to_string(i) + "].velocity"), dim));
  const int n = mesh.n_nodes();
  region_of_node_.assign(std::size_t(n), -1);
  for (int i = 0; i < n; ++i)
    for (std::size_t r = 0; r < f.regions.size(); ++r)
      if (f.regions[r].contains(mesh.nodes()[std::size_t(i)].data(), dim)) region_of_node_[std::size_t(i)] = int(r);
}

template <int dim>
FluidFields<dim>::~FluidFields() = default;

template <int dim>
bool FluidFields<dim>::depend_on_time() const {
  return porosity_->depends_on_time() || drag_->depends_on_time() || solid_velocity_->depends_on_time() ||
         body_force_->depends_on_time();
}

template <int dim>
void FluidFields<dim>::apply(fluid::Solver<dim>& solver, double t) {
  const FluidCase& f = case_.fluid;
  const std::size_t n = std::size_t(mesh_.n_nodes());
  std::vector<double> eps(n);
  gamma_.assign(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const double* x = mesh_.nodes()[i].data();
    const int r = region_of_node_[i];
    eps[i] = r >= 0 ? f.regions[std::size_t(r)].porosity : (*porosity_)(x, t);
    gamma_[i] = r >= 0 ? f.regions[std::size_t(r)].drag : (*drag_)(x, t);
    if (!(eps[i] > 0 && eps[i] <= 1))
      throw Error("key fluid.porosity = \"" + f.porosity + "\" gives " + std::to_string(eps[i]) + " at " +
                      position_text(x, dim, t) + ", outside (0, 1]",
                  case_.source, "the fluid volume fraction must be positive and at most 1 at every node");
    if (!(gamma_[i] >= 0))
      throw Error("key fluid.drag = \"" + f.drag + "\" gives " + std::to_string(gamma_[i]) + " at " +
                      position_text(x, dim, t) + ", a negative drag coefficient",
                  case_.source, "the drag coefficient must be zero or positive at every node");
  }
  std::vector<double> v(dim * n, 0.0), phi_v(dim * n, 0.0);
  if (!solid_velocity_->empty())
    for (std::size_t i = 0; i < n; ++i) {
      solid_velocity_->evaluate(mesh_.nodes()[i].data(), t, &v[dim * i]);
      for (int k = 0; k < dim; ++k) phi_v[dim * i + std::size_t(k)] = (1 - eps[i]) * v[dim * i + std::size_t(k)];
    }
  solver.set_porosity(std::move(eps));
  solver.set_solid_flux(std::move(phi_v));
  solver.set_drag(gamma_, std::move(v));
  if (!body_force_->empty()) {
    std::vector<double> force(dim * n);
    for (std::size_t i = 0; i < n; ++i) body_force_->evaluate(mesh_.nodes()[i].data(), t, &force[dim * i]);
    solver.set_body_force_field(std::move(force));
  }
}

template <int dim>
std::function<Vec<dim>(const Vec<dim>&, double)> FluidFields<dim>::boundary_velocity(
    std::size_t i, std::function<double(const Point&)> shape) const {
  const auto& b = case_.fluid.boundaries[i];
  std::shared_ptr<VectorExpression> u = boundary_velocities_[i];
  const double ramp = b.ramp_time;
  return [u, shape = std::move(shape), ramp](const Point& x, double t) -> Point {
    const double r = t >= ramp ? 1.0 : 0.5 * (1 - std::cos(M_PI * t / ramp));
    Point value;
    u->evaluate(x.data(), t, value.data());
    return r * shape(x) * value;
  };
}

template <int dim>
bool FluidFields<dim>::boundary_velocity_is_zero(std::size_t i) const {
  const VectorExpression& u = *boundary_velocities_[i];
  if (u.empty() || !u.is_constant()) return false;
  const Point x = Point::Zero();
  Point value;
  u.evaluate(x.data(), 0.0, value.data());
  return (value.array() == 0.0).all();
}

template <int dim>
bool FluidFields<dim>::has_initial_velocity() const {
  return !initial_velocity_->empty();
}

template <int dim>
std::function<Vec<dim>(const Vec<dim>&)> FluidFields<dim>::initial_velocity() const {
  const VectorExpression* u = initial_velocity_.get();
  return [u](const Point& x) -> Point {
    Point value = Point::Zero();
    if (!u->empty()) u->evaluate(x.data(), 0.0, value.data());
    return value;
  };
}

template class FluidFields<2>;
template class FluidFields<3>;

}  // namespace grainflow::sim
