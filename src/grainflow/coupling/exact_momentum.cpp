// The exact momentum exchange's kick (CoupledParameters::exact_momentum; coupled_stepper.hpp, "Exact momentum";
// docs/coupling.md "How momentum is exchanged"): after the grains' sub-steps, give_backward_euler_impulse hands the
// fluid each unresolved law grain's backward-Euler impulse dt beta (v^{n+1} - v^n) through its node shares (the copies
// of a periodic node as one node; at a node with a velocity condition, to its boundary's force). A member of
// CoupledStepper moved out of coupled_stepper.cpp as it was (session 25), instantiated below for 2D and 3D.

#include <cstddef>
#include <vector>

#include "grainflow/coupling/coupled_stepper.hpp"

namespace grainflow::coupling {

template <int dim>
void CoupledStepper<dim>::give_backward_euler_impulse(double dt) {
  // exact_momentum (file comment): grain q's drag as its sub-steps solved it is beta_q (u^{n+1}(x_q) -
  // v_q^n) - beta_q (v_b^{n+1} - v_b^n) (hold_forces: m (1 + a) dv = dt (m g + F) + sum R, a = dt sum
  // beta / m over the body b's particles); the fluid received minus the first part (drag_step, lumped).
  // The second goes to the fluid now, through the grain's node shares, as a velocity change of the
  // nodes with the fluid's own mass weights int rho eps_h N_i (the row sums of its mass matrix, whose
  // change over a step is the fluid's discrete momentum change: tests/coupling/test_momentum.cpp).
  // Unresolved law grains only (no penalisation, no shell law). A node with a velocity condition keeps it,
  // its part goes to the boundary's force (below; test_wall_kick.cpp). A periodic node's copies share
  // one kick (their impulses over their summed mass, below): exact there too (test_free_sets_periodic.cpp,
  // with the copies' one pressure gradient of evaluate_fluid_fields), and the field stays periodic.
  // A wheel (free axes and free_rotation, hold_driven_sets): its drag's change over the step at grain q is
  // -beta_q J_q dV, J_q dV = P dv_c + dw n x r_q (P its free axes, dv_c its centre of mass's velocity change,
  // r_q the lever arm from that centre at the step's start), which its implicit step took as A - M_g =
  // theta dt sum_q beta_q J_q^T J_q (theta = 1 here): the fluid gets dt beta_q J_q dV at grain q, so that
  // the set's free momentum and its angular momentum about c change by what the fluid loses.
  const auto& g = *grains_;
  const auto n_nodes = static_cast<std::size_t>(mesh_->n_nodes());
  const int n_groups = g.n_fixed_groups();
  wheel_dv_.assign(static_cast<std::size_t>(n_groups), Point::Zero());  // a member: no allocation per step
  for (int group = 0; group < n_groups; ++group) {
    const auto* motion = g.fixed_motion(group);
    if (!motion || !motion->free_rotation || !motion->any_free()) continue;
    // dv_c from the mass-weighted means of the bodies' velocities (fixed_set_velocity), at the start and now
    Point start = Point::Zero(), now = Point::Zero();
    double mass = 0.0;
    for (std::size_t b = 0; b < g.n_bodies(); ++b)
      if (g.bodies.fixed[b] == group + 1 && g.bodies.inverse_mass[b] > 0.0) {
        const double m = 1.0 / g.bodies.inverse_mass[b];
        start += m * body_velocity_start_[b];
        now += m * g.bodies.v[b];
        mass += m;
      }
    if (!(mass > 0.0)) continue;
    Point dv = (now - start) / mass;
    for (int c = 0; c < dim; ++c)
      if (!motion->free[static_cast<std::size_t>(c)]) dv[c] = 0.0;
    wheel_dv_[static_cast<std::size_t>(group)] = dv;
  }
  // A free cluster (a body of several grains, not fixed; hold_forces, GrainSystem::implicit_cluster; session 28): its
  // implicit step took the drag's backward-Euler part theta dt K dV, K = sum_q beta_q J_q^T J_q, J_q dV = dv_b + dw_b x
  // r_q (r_q = x_q - x_b^n, the arms hold_forces used; theta = 1 here), exactly (the generalised mass M + theta dt K,
  // its contacts included): grain q's drag changed by -beta_q J_q dV over the step, so the fluid gets dt beta_q (dv_b
  // + dw_b x r_q) at grain q, and the cluster's momentum and its angular momentum about x_b^n change by what the fluid
  // loses (the wheels' rule, below). (Session 27 held the torque with the translation's 1 / (1 + a) and returned the
  // part it took, Q = dt (a T_h - s x dv_b), as a turn about the grains' beta-weighted centre: replaced.) x_q are the
  // grains' own positions (its centre plus their offsets, not wrapped into a periodic box): the arms are the cluster's
  // own across a periodic face. Single grains (no arms) and bodies without the implicit rotation keep dt beta_q dv_b.
  const bool clusters = g.implicit_cluster.size() == g.n_bodies();
  correction_impulse_.assign(dim * n_nodes, 0.0);
  boundary_impulse_.assign(dim * n_nodes, 0.0);
  bool any = false;
  for (std::size_t q = 0; q < x_.size(); ++q) {
    if (beta_resolved_[q] > 0.0 || shell_blend_[q] > 0.0 || shell_target_[q] > 0.0 || beta_stiff_[q] == 0.0) continue;
    const auto b = static_cast<std::size_t>(g.particles.body[q]);
    Point change = g.bodies.v[b] - body_velocity_start_[b];
    if (g.bodies.fixed[b]) {
      // A set with free axes (hold_driven_sets): its backward Euler along them; fixed axes have none.
      // A freely rotating set: its rotational backward Euler, the drag's change dw n x r_q at the
      // grain's lever arm at the step's start (x_, the centre hold_driven_sets used), whose moment
      // beta_q |r_q,perp|^2 dw is what the set's implicit factor took from the fluid's torque.
      const int group = g.bodies.fixed[b] - 1;
      const auto* motion = g.fixed_motion(group);
      if (motion && motion->free_rotation) {
        const Spin dw = g.bodies.omega[b] - body_omega_start_[b];
        change = Dim<dim>::spin_cross(
            dw, g.fixed_set_offset(group, Point(x_[q] - rotating_centre_[static_cast<std::size_t>(group)])));
        if (motion->any_free()) change += wheel_dv_[static_cast<std::size_t>(group)];  // a wheel: P dv_c too
      } else {
        if (!motion || !motion->any_free()) continue;
        for (int c = 0; c < dim; ++c)
          if (!motion->free[static_cast<std::size_t>(c)]) change[c] = 0.0;
      }
    } else if (clusters && g.implicit_cluster[b]) {  // a free cluster's rotational part (above)
      change +=
          Dim<dim>::spin_cross(Spin(g.bodies.omega[b] - body_omega_start_[b]), Point(x_[q] - body_position_start_[b]));
    }
    const Point impulse = dt * beta_stiff_[q] * change;
    for (int k = share_offsets_[q]; k < share_offsets_[q + 1]; ++k) {
      const auto i = static_cast<std::size_t>(share_node_[static_cast<std::size_t>(k)]);
      for (std::size_t c = 0; c < dim; ++c)
        correction_impulse_[dim * i + c] += share_[static_cast<std::size_t>(k)] * impulse[static_cast<Eigen::Index>(c)];
    }
    any = true;
  }
  if (!any) return;
  // int rho eps_h N_i = rho sum_e |e| (sum_{j in e} eps_j + eps_i) / ((dim + 1)(dim + 2)) (P1 products).
  const auto& eps = fluid_->porosity();
  const double rho = fluid_->parameters().density;
  fluid_node_mass_.assign(n_nodes, 0.0);
  for (int e = 0; e < mesh_->n_simplices(); ++e) {
    const auto& s = mesh_->simplices()[static_cast<std::size_t>(e)];
    double sum = 0.0;
    for (int i : s) sum += eps[static_cast<std::size_t>(i)];
    const double c = rho * mesh_->measure(e) / ((dim + 1) * (dim + 2));
    for (int i : s) fluid_node_mass_[static_cast<std::size_t>(i)] += c * (sum + eps[static_cast<std::size_t>(i)]);
  }
  // A periodic node's copies are one node of the fluid (an image's rows join its source's): its kick is the copies'
  // impulses over their summed mass, the same velocity change at every copy, so that the field stays periodic and is
  // the kick of the same grains away from the face (each copy's own impulse over its own mass, before session 24, kept
  // the momentum but left the field non-periodic until the next solve, and the next step's grains read it there: a
  // straddling wheel's w off by 8.5 % of the same wheel's away from the face after 30 steps,
  // test_periodic_set_combinations.cpp).
  // A node with a velocity condition keeps it (session 25): the part of its kick along its prescribed directions
  // (all of them at a wall or velocity node, a slip node's normals) goes to its boundary, added to the fluid's
  // force there (fluid::Solver::add_boundary_impulse, force(name): monitors.csv's fluid_force_<name>_*), as the
  // drag assembled in the node's rows goes to the boundary through its reaction; the rest is its velocity change.
  // (Written into the node until session 25, the kick showed in the step's output and in the next step's grains,
  // and the next solve took it away through the mass rows: the boundary's force did not show it when it came.)
  // A periodic image that is itself a wall or velocity node is a node of its own (its velocity rows are not
  // joined to its source's); the other copies follow their representative's condition.
  const auto& copies = pcm_.periodic_nodes();
  // Per node its velocity condition's prescribed directions, and the node whose velocity it follows: itself, or
  // for a periodic image that is no wall or velocity node its representative.
  follow_node_.resize(n_nodes);
  constraint_count_.resize(n_nodes);
  for (std::size_t i = 0; i < n_nodes; ++i) {
    follow_node_[i] = static_cast<int>(i);
    Eigen::Matrix<double, dim, dim> frame;
    constraint_count_[i] = static_cast<signed char>(fluid_->velocity_constraint(static_cast<int>(i), frame));
  }
  for (std::size_t k = 0; k < copies.image.size(); ++k) {
    const auto i = static_cast<std::size_t>(copies.image[k]);
    if (constraint_count_[i] < dim) follow_node_[i] = copies.representative[k];
  }
  for (std::size_t k = 0; k < copies.image.size(); ++k) {
    const auto i = static_cast<std::size_t>(copies.image[k]), r = static_cast<std::size_t>(copies.representative[k]);
    if (follow_node_[i] == static_cast<int>(i)) continue;
    fluid_node_mass_[r] += fluid_node_mass_[i];
    for (std::size_t c = 0; c < dim; ++c) correction_impulse_[dim * r + c] += correction_impulse_[dim * i + c];
  }
  for (std::size_t i = 0; i < n_nodes; ++i) {
    if (follow_node_[i] != static_cast<int>(i) || constraint_count_[i] == 0) continue;
    Eigen::Map<Point> impulse(&correction_impulse_[dim * i]);
    if (impulse.isZero(0.0)) continue;
    Eigen::Matrix<double, dim, dim> frame;
    const int n_prescribed = fluid_->velocity_constraint(static_cast<int>(i), frame);
    Point given = Point::Zero();
    if (n_prescribed == dim)
      given = impulse;
    else
      for (int k = 0; k < n_prescribed; ++k) given += frame.col(k).dot(impulse) * frame.col(k);
    impulse -= given;
    for (std::size_t c = 0; c < dim; ++c) boundary_impulse_[dim * i + c] = given[static_cast<Eigen::Index>(c)];
    fluid_->add_boundary_impulse(static_cast<int>(i), given, dt);
  }
  for (std::size_t k = 0; k < copies.image.size(); ++k) {
    const auto i = static_cast<std::size_t>(copies.image[k]), r = static_cast<std::size_t>(copies.representative[k]);
    if (follow_node_[i] == static_cast<int>(i)) continue;
    fluid_node_mass_[i] = fluid_node_mass_[r];
    for (std::size_t c = 0; c < dim; ++c) correction_impulse_[dim * i + c] = correction_impulse_[dim * r + c];
  }
  auto& u = fluid_->velocity_data();
  for (std::size_t i = 0; i < n_nodes; ++i) {
    // a wall or velocity node, or a copy that follows one, keeps its velocity: nothing is written into it
    if (constraint_count_[static_cast<std::size_t>(follow_node_[i])] == dim) continue;
    if (fluid_node_mass_[i] > 0.0)
      for (std::size_t c = 0; c < dim; ++c) u[dim * i + c] += correction_impulse_[dim * i + c] / fluid_node_mass_[i];
  }
}

template void CoupledStepper<2>::give_backward_euler_impulse(double);
template void CoupledStepper<3>::give_backward_euler_impulse(double);

}  // namespace grainflow::coupling
