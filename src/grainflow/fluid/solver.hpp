#pragma once
// Stabilised P1-P1 finite elements for the incompressible (volume-averaged) Navier-Stokes equations.
//
// Unknowns: the interstitial fluid velocity u and the pressure p at the mesh nodes. With the fluid
// volume fraction (porosity) eps = 1 - phi, the solid volume flux phi v (nodal fields) and a volume
// drag coefficient gamma (nodal, implicit), the equations are (model A of the MigFlow seed, written
// in non-conservative form, which equals the conservative one when mass is conserved):
//   div(eps u) + div(phi v) = s
//   rho eps (du/dt + (u . grad) u) = -eps grad p + div(eps mu grad u) + gamma (v_d - u) + eps rho g + f
// (with Parameters::symmetric_stress, div(eps mu (grad u + grad u^T)) instead). s and f are optional
// source terms (manufactured solutions); v_d is the solid velocity seen by the drag.
// Weak form: the pressure term is integrated by parts, -(p, div(eps w)) + <eps p0, w.n> on open
// boundaries (traction -p0 n, "do nothing"); continuity (q, div(eps u)). Open boundaries also get the
// backflow stabilisation - beta <rho eps (a . n)_- u, w>, (a . n)_- = min(a . n, 0) with a the advecting
// velocity (Bazilevs et al. 2009, CMAME 198; Esmaily Moghadam et al. 2011, Comput. Mech. 48): zero
// where the fluid leaves; where it enters, it outweighs the convective inflow of kinetic energy
// (rho eps / 2)(u . n)|u|^2 for beta >= 1/2, which otherwise makes backflow diverge.
// Stabilisation (Tezduyar 1992; Tezduyar & Osawa 2000, CMAME 190): SUPG and PSPG with
//   tau = ((2/dt)^2 + (2|u|/h)^2 + (4 nu/h^2)^2 + (gamma/(rho eps))^2)^(-1/2),
// the drag term added as in MigFlow, and LSIC (grad-div) with tau_c = h |u| / 2.
// Time: backward Euler or BDF2; one linearised (Oseen/Picard) solve per step by default, or Picard/Newton
// iterations to a tolerance; a steady mode without the time derivative and a Stokes mode without
// convection.
#include <functional>
#include <iosfwd>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "grainflow/fluid/linear_solver.hpp"
#include "grainflow/mesh/mesh.hpp"

namespace grainflow::fluid {

enum class Linearisation { picard, newton };
// Backward Euler (first order, L-stable), or BDF2 (second order: du/dt = (a0 u^{n+1} + a1 u^n + a2 u^{n-1}) / dt
// with the variable-step coefficients of omega = dt_n / dt_{n-1}; its first step is a backward-Euler step). With
// BDF2 the first iterate's convecting velocity is extrapolated, (1 + omega) u^n - omega u^{n-1}, so that
// one linearised solve per step stays second order (semi-implicit BDF2; e.g. Karniadakis, Israeli &
// Orszag 1991, J. Comput. Phys. 97).
enum class TimeScheme { backward_euler, bdf2 };

template <int dim>
struct Parameters {
  double density = 1.0;                 // rho [kg/m^3]
  double viscosity = 1.0;               // mu, dynamic viscosity [Pa s]
  Vec<dim> gravity = Vec<dim>::Zero();  // g [m/s^2]
  bool stokes = false;                  // drop the convective term
  bool steady = false;                  // drop the time derivative (solve_steady, or step() ignoring dt)
  bool symmetric_stress = false;        // viscous term div(eps mu (grad u + grad u^T)) instead of div(eps mu grad u)
  Linearisation linearisation = Linearisation::picard;
  TimeScheme time_scheme = TimeScheme::backward_euler;
  int max_iterations = 1;   // non-linear iterations per step (1: one linearised solve per step)
  double tolerance = 1e-8;  // on the relative change of (u, p) between iterations
  bool supg = true, pspg = true, lsic = true;
  double divergence_growth = 1e3;  // update growth between iterations that counts as divergence
  // Solid mass exchange div(phi v) = d eps / dt, taken as (eps - eps_previous) / dt with eps_previous
  // the porosity of the last step (MigFlow's discretisation), instead of the given solid flux phi v.
  bool solid_flux_from_porosity_change = false;
  // Reuse the last numeric factorisation (UMFPACK only; FactorisationReuse in linear_solver.hpp,
  // docs/fluid.md): each solve is GMRES on the current matrix, preconditioned by the factorisation of
  // an earlier one, to a relative residual of reuse_tolerance; a fresh factorisation when GMRES would
  // need more than reuse_max_iterations, and at the first solve after setup, save and load. On by
  // default; no effect with a linear solver that has no factorisation to keep (PETSc: see
  // LinearSolver::reuses_factorisations).
  bool reuse_factorisation = true;
  int reuse_max_iterations = 20;
  double reuse_tolerance = 1e-12;
  // The reuse's back-off (FactorisationReuse::backoff_after, backoff_first, backoff_max): after
  // reuse_backoff_after failed reuses in a row (0: never back off), reuse_backoff_first direct solves,
  // doubling while the probes fail, up to reuse_backoff_max.
  int reuse_backoff_after = 3;
  int reuse_backoff_first = 4;
  int reuse_backoff_max = 32;
};

enum class BoundaryType { wall, slip, velocity, open };

template <int dim>
struct BoundaryCondition {
  BoundaryType type = BoundaryType::wall;
  std::function<Vec<dim>(const Vec<dim>& x, double t)> velocity;  // type velocity
  double pressure = 0.0;                                          // type open [Pa]
  double backflow = 1.0;  // type open: beta of the backflow stabilisation (0: none)
  // type velocity: set as the constant zero (set_velocity with a Point of zeros), which agrees with a wall's u = 0
  // where the two share a facet; a function, even one that returns zero, is not compared.
  bool zero_velocity = false;
};

// Monitors of the last step (or steady solve).
struct StepReport {
  int n_iterations = 0;         // non-linear iterations (linear solves)
  int n_linear_iterations = 0;  // Krylov iterations summed over those solves (a direct solve counts 1)
  int n_factorisations = 0;     // numeric factorisations (UMFPACK; fewer than n_iterations with reuse)
  int n_backoff_solves = 0;     // of those, solves made direct by the reuse's back-off
  int backoff_solves_left = 0;  // after the step: direct solves the back-off still holds (0: none)
  double change = 0.0;          // relative change of (u, p) in the last iteration
  double assembly_seconds = 0.0, solve_seconds = 0.0;
  double divergence_norm = 0.0;  // L2 norm of div(eps u) + div(phi v) - s
};

template <int dim>
class Solver {
 public:
  using Point = Vec<dim>;
  using VectorFunction = std::function<Point(const Point& x, double t)>;
  using ScalarFunction = std::function<double(const Point& x, double t)>;

  // The mesh must outlive the solver. Throws grainflow::Error for non-positive density or viscosity.
  Solver(const mesh::Mesh<dim>& mesh, Parameters<dim> parameters,
         std::unique_ptr<LinearSolver> linear_solver = make_default_linear_solver());
  ~Solver();
  Solver(const Solver&) = delete;
  Solver& operator=(const Solver&) = delete;

  // Boundary conditions by physical name (an unknown name is an error listing the known ones).
  // Where boundaries meet at a node, wall and velocity win over slip, slip over open. On one facet, open and another
  // condition, or a velocity and a wall or another velocity, are an error at setup, except a velocity set as the
  // constant zero with a wall or another such velocity (they agree).
  void set_wall(const std::string& name);
  void set_slip(const std::string& name);
  void set_velocity(const std::string& name, const Point& u);
  void set_velocity(const std::string& name, VectorFunction u);
  void set_open(const std::string& name, double pressure = 0.0);
  // Backflow stabilisation factor beta >= 0 of an open boundary already set (set_open sets 1; 0
  // removes it). Throws if `name` is not open or beta is negative or not finite.
  void set_backflow_stabilisation(const std::string& name, double beta);
  // Periodic pair: every node of `image` is the node of `source` translated by `offset`
  // (x_image = x_source + offset); the image's velocity and pressure follow the source's. Nodes of
  // the image that carry another condition (wall, velocity, slip) keep it. Throws if a node has no
  // partner within 1e-8 of the mesh size.
  void set_periodic(const std::string& source, const std::string& image, const Point& offset);
  // The conditions set so far, by physical name (the coupling keeps its porosity smoothing off the
  // nodes of a prescribed velocity).
  const std::map<std::string, BoundaryCondition<dim>>& boundary_conditions() const { return conditions_; }
  // The periodic pairs of set_periodic, node by node: for each node the node it is an image of (the
  // end of a chain at the corners of doubly periodic boxes), -1 for a node that is no image. Computed
  // from the mesh on each call (throws as setup does for a node without a partner).
  std::vector<int> periodic_sources() const;

  // Nodal fields (n_nodes values; vectors node-major, dim per node). Defaults: eps = 1, phi v = 0,
  // gamma = 0, v_d = 0. Porosity must lie in (0, 1].
  void set_porosity(std::vector<double> eps);
  void set_porosity(const std::function<double(const Point&)>& eps);
  void set_solid_flux(std::vector<double> phi_v);
  // DragAssembly::lumped assembles the drag Galerkin term with the nodal (vertex) rule: row a gets
  // V_a gamma_a (v_d,a - u_a), V_a the lumped nodal volume (sum of |e| / (dim + 1)), so that its
  // integral is sum_a V_a gamma_a (v_d,a - u_a) exactly for any u (the coupled stepper's discrete
  // momentum balance with the grains; docs/coupling.md); SUPG/PSPG see gamma u and gamma v_d
  // interpolated linearly. interpolated (default): int gamma_h (v_d,h - u_h) w with gamma and v_d
  // interpolated separately.
  enum class DragAssembly { interpolated, lumped };
  void set_drag(std::vector<double> gamma, std::vector<double> solid_velocity,
                DragAssembly assembly = DragAssembly::interpolated);
  // The integral of the drag term as assembled, int gamma (v_d - u) [N] (per unit depth in 2D), at the
  // current velocity: the momentum the fluid receives from the drag per unit time.
  Point drag_source() const;
  void set_drag(const std::function<double(const Point&)>& gamma,
                const std::function<Point(const Point&)>& solid_velocity);
  // Pressure coupling (coupled stepper, added mass): the solid flux phi v becomes phi v - kappa
  // grad(p^{n+1} - p^n), kappa >= 0 nodal [m^3 s/kg] (the grains' velocity response to a pressure
  // gradient times phi), i.e. the continuity rows get + (grad q, kappa grad(p^{n+1} - p^n)) with zero
  // normal correction flux on the boundary. An empty vector (default) removes it. An input like the
  // porosity: not saved by save(). divergence_norm does not include the correction (its divergence is
  // not a pointwise P1 quantity).
  void set_pressure_coupling(std::vector<double> kappa);
  // Extra source terms (manufactured solutions): momentum f(x, t) [N/m^3], mass s(x, t) [1/s].
  // Called from several threads at once.
  void set_body_force(VectorFunction f) { body_force_ = std::move(f); }
  void set_mass_source(ScalarFunction s) { mass_source_ = std::move(s); }
  // Body force as a nodal field (dim values per node, node-major) [N/m^3], interpolated linearly
  // inside the elements; added to set_body_force's. An empty vector removes it.
  void set_body_force_field(std::vector<double> f);

  // Initial state: velocity from a function, or both fields as nodal arrays (dim * n_nodes values
  // for u, n_nodes for p; an empty p leaves the pressure as it is).
  void set_velocity_field(const std::function<Point(const Point&)>& u);
  void set_state(std::vector<double> u, std::vector<double> p = {});
  void set_time(double t) { time_ = t; }

  // Pattern, geometry, colouring and symbolic factorisation; called by the first step if needed.
  void setup();
  // One backward-Euler step from time() to time() + dt. On divergence throws DivergenceError and
  // keeps the state of the last good step.
  StepReport step(double dt);
  // Steady solution (Parameters::steady) by non-linear iterations to the tolerance.
  StepReport solve_steady();
  // Assembles (and constrains) the linearised system of a step dt from the current state without
  // solving it; returns the seconds spent (benchmarks, diagnostics).
  double assemble(double dt);
  const CsrMatrix& system_matrix() const;
  const std::vector<double>& system_rhs() const;  // of the last assembly (tests: residuals, error bounds)

  // State, node-major: velocity()[dim * i + k], pressure()[i].
  const std::vector<double>& velocity() const { return u_; }
  const std::vector<double>& pressure() const { return p_; }
  const std::vector<double>& porosity() const { return eps_; }
  const std::vector<double>& solid_flux() const { return solid_flux_; }
  // The same state, writable in place (the Python module's NumPy views). The sizes are fixed; the
  // values are not checked (set_porosity checks them).
  std::vector<double>& velocity_data() { return u_; }
  std::vector<double>& pressure_data() { return p_; }
  std::vector<double>& porosity_data() { return eps_; }
  std::vector<double>& solid_flux_data() { return solid_flux_; }
  Point velocity_at_node(int i) const;
  double time() const { return time_; }
  long step_index() const { return step_; }
  const mesh::Mesh<dim>& mesh() const { return *mesh_; }
  const Parameters<dim>& parameters() const { return parameters_; }
  const StepReport& last_report() const { return report_; }
  const LinearSolver& linear_solver() const { return *linear_solver_; }

  // Monitors on a named boundary: volume flux integral of eps u . n [m^3/s] (n outward) and the
  // force of the liquid on the boundary [N] (pressure + viscous), from the discrete reactions of the
  // momentum equations at its nodes (consistent, first order more accurate than stress
  // integration), plus the pressure on the boundary's solid share, int p_h phi_h N_i n at each node
  // (phi = 1 - eps; the reactions hold the fluid phase's oint eps p n, the liquid wets the whole wall:
  // docs/coupling.md "How momentum is exchanged"; zero where phi = 0); valid on wall, velocity and
  // slip boundaries. A node on several of them counts in the force of each (reaction and share).
  double flux(const std::string& name) const;
  Point force(const std::string& name) const;
  // The moment of the same node forces about `centre` [N m; N m/m in 2D]: sum over the boundary's nodes of (x_a -
  // centre) x f_a, f_a the node's reaction plus its solid-share pressure as force(name) sums them (2D: the z
  // component). So torque(name, c') = torque(name, c) - (c' - c) x force(name) to round-off. A node's arm is its own
  // position (a wall image at a periodic seam holds its own reaction). With the Laplacian viscous form (the default;
  // not Parameters::symmetric_stress) the reactions hold the pseudo-traction mu dn u - p n, not sigma n: its moment
  // differs from the stress's where the wall's velocity has a rotation (docs/fluid.md "Running, output, restart").
  typename Dim<dim>::Spin torque(const std::string& name, const Point& centre) const;
  // The velocity condition of node i as setup() made it (the first step calls it; throws before): the number of
  // its velocity's prescribed directions, dim at a wall or velocity node, a slip node's normals (1, or more where
  // slip walls meet), 0 where the velocity is solved (inside, on an open boundary, a periodic image that follows
  // its source: its source's condition holds it). `frame`: an orthonormal basis, those directions first.
  int velocity_constraint(int node, Eigen::Matrix<double, dim, dim>& frame) const;
  // Momentum given to the fluid at a node with a velocity condition after the solve, which the condition passes
  // on to the boundary (the coupled stepper's exact_momentum kick, coupled_stepper.hpp): `impulse` [N s; N s/m
  // in 2D] over the step dt is added to the fluid's force on the boundaries through the node (force(name)) until
  // the next solve, as the drag assembled in its rows is. Throws for a node of no wall, velocity or slip boundary.
  void add_boundary_impulse(int node, const Point& impulse, double dt);

  // Exact restart: binary state (time, step, u, p, the last step's porosity, and with BDF2 the
  // velocity and step of the step before). The fields and boundary conditions are inputs, set again by
  // the caller. With Parameters::reuse_factorisation both also drop the kept factorisation (which is
  // not saved): the next solve refactorises in the run that saved and in the one that loads, so a
  // restart from a state that the uninterrupted run saved too is that run to the bit. So saving is
  // not free of effects then (const only on the fluid's state): with reuse on, runs that save at
  // other times (or never) agree with each other to the GMRES tolerance, not bit for bit.
  void save(std::ostream& out) const;
  void load(std::istream& in);
  // The next solve makes a fresh factorisation (Parameters::reuse_factorisation; nothing without it).
  void refresh_factorisation() { linear_solver_->refresh_factorisation(); }

 private:
  struct Impl;
  void assemble_system(const std::vector<double>& advection, double dt, double t);  // old velocity: u_
  void apply_boundary_conditions(double t);
  void compute_reactions();       // the residuals of the boundary nodes' momentum rows at the solution
  void compute_solid_pressure();  // the boundary nodes' int p_h phi_h N_i n at the solution (force())
  StepReport iterate(double dt, double t_new, int max_iterations);

  const mesh::Mesh<dim>* mesh_;
  Parameters<dim> parameters_;
  std::unique_ptr<LinearSolver> linear_solver_;
  std::unique_ptr<Impl> impl_;
  std::map<std::string, BoundaryCondition<dim>> conditions_;
  struct PeriodicPair {
    std::string source, image;
    Point offset;
  };
  std::vector<PeriodicPair> periodic_;
  std::vector<double> u_, p_, eps_, solid_flux_, gamma_, drag_velocity_;
  DragAssembly drag_assembly_ = DragAssembly::interpolated;
  std::vector<double> eps_previous_;  // porosity of the last committed step (empty before the first)
  std::vector<double> body_force_field_;  // nodal body force (empty: none)
  std::vector<double> pressure_coupling_;  // nodal kappa of set_pressure_coupling (empty: none)
  std::vector<double> u_previous_;        // BDF2: velocity of the step before the last (empty before)
  double dt_previous_ = 0.0;              // BDF2: the last step's dt
  double bdf_[3] = {1.0, 1.0, 0.0};       // du/dt = (bdf_[0] u - bdf_[1] u_ - bdf_[2] u_previous_) / dt this step
  VectorFunction body_force_;
  ScalarFunction mass_source_;
  double time_ = 0.0;
  long step_ = 0;
  StepReport report_;
};

extern template class Solver<2>;
extern template class Solver<3>;

}  // namespace grainflow::fluid
