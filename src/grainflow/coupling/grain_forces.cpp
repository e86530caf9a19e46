// The fluid's force on the grains after the fluid step, and the forces held over their sub-steps (coupled_stepper.hpp,
// (d) and (e)): evaluate_fluid_fields (the fluid velocity at each grain and its pressure force, the adjoint of the
// fluid's pressure rows with exact_momentum), the resolved grains' reaction, exchange_forces, force_step, hold_forces
// (the implicit drag's held force and factor per body) and hold_driven_sets (fixed sets with free axes and freely
// rotating sets, with rotation_centre and rotation_axis), and the fixed sets' report (sum_fixed_sets). Members of
// CoupledStepper moved out of coupled_stepper.cpp as they were (session 25), instantiated below for 2D and 3D.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include "grainflow/core/error.hpp"
#include "grainflow/coupling/coupled_stepper.hpp"
#include "grainflow/coupling/stepper_weights.hpp"

namespace grainflow::coupling {

namespace {
// Potential flow's added-mass coefficient of a translating cylinder (2D) or sphere (3D): the fluid
// around a resolved grain that the fluid step accelerates with it (force_step, hold_forces).
template <int dim>
constexpr double added_mass_coefficient_v = dim == 2 ? 1.0 : 0.5;
}  // namespace

using detail::element_size_weight;
using detail::total_force_fade;

template <int dim>
void CoupledStepper<dim>::evaluate_fluid_fields() {
  const std::size_t n = x_.size();
  const auto& u = velocity_for_grains();
  const auto& p = fluid_->pressure();
  u_grain_.assign(n, Point::Zero());
  pressure_force_.assign(n, Point::Zero());
  shell_pressure_.assign(n, Point::Zero());
  for (std::size_t q = 0; q < n; ++q) {
    for (int k = share_offsets_[q]; k < share_offsets_[q + 1]; ++k) {
      const auto i = static_cast<std::size_t>(share_node_[static_cast<std::size_t>(k)]);
      u_grain_[q] += share_[static_cast<std::size_t>(k)] * Eigen::Map<const Point>(&u[dim * i]);
    }
    // -integral over the grain of grad p: P1 gradient of each element times the grain's volume in it
    // (exact; its moment about the centre vanishes for a disk or ball, as for any continuous p).
    Point grad_p = Point::Zero();
    for (int k = element_offsets_[q]; k < element_offsets_[q + 1]; ++k) {
      const int e = element_id_[static_cast<std::size_t>(k)];
      const auto grad = basis_gradients(e);
      const auto& s = mesh_->simplices()[static_cast<std::size_t>(e)];
      Point grad_e = Point::Zero();
      for (int j = 0; j <= dim; ++j)
        grad_e += p[static_cast<std::size_t>(s[static_cast<std::size_t>(j)])] * grad[static_cast<std::size_t>(j)];
      grad_p += element_fraction_[static_cast<std::size_t>(k)] * grad_e;
    }
    pressure_force_[q] = -volume_[q] * grad_p;
    if (shell_offsets_[q] != shell_offsets_[q + 1]) {
      // Shell-sampled grain (file comment): the pressure gradient averaged over its shell, where the
      // disturbance of its own Stokes flow (a dipole, harmonic) averages to zero: the ambient gradient
      // (its own pressure drag is in the law's force).
      grad_p = Point::Zero();
      const int first = shell_offsets_[q] / (dim + 1), last = shell_offsets_[q + 1] / (dim + 1);
      for (int k = first; k < last; ++k) {
        const int e = shell_element_[static_cast<std::size_t>(k)];
        const auto grad = basis_gradients(e);
        const auto& s = mesh_->simplices()[static_cast<std::size_t>(e)];
        for (int j = 0; j <= dim; ++j)
          grad_p += p[static_cast<std::size_t>(s[static_cast<std::size_t>(j)])] * grad[static_cast<std::size_t>(j)] /
                    static_cast<double>(last - first);
      }
      // Blended (sigma < 1): sigma of the shell's, (1 - sigma) w0 = w - sigma of the grain's own; the
      // loop below multiplies by w (and adds the penalised part's buoyancy), hence the division.
      // The total-force blend blends the two models' pressure forces (below).
      const double sigma = shell_blend_[q], w = law_weight_[q];
      if (shell_target_[q] > 0.0)
        shell_pressure_[q] = -volume_[q] * grad_p;
      else
        pressure_force_[q] = (sigma * (-volume_[q] * grad_p) + (w - sigma) * pressure_force_[q]) / w;
    }
  }
  if (parameters_.exact_momentum) {
    // Exact momentum (file comment): the fluid's momentum rows sum to int p_h grad eps_h = sum_i phi_i
    // int N_i grad p_h (eps = 1 - phi, phi_i = sum_g V_g s_gi / V_i; periodic or where phi vanishes at
    // the boundary), so the adjoint pressure force of a law grain is -V_g sum_i s_gi G_i, G_i =
    // int N_i grad p_h / V_i the lumped projection of the P1 gradient (the same for a linear p).
    const auto n_nodes = static_cast<std::size_t>(mesh_->n_nodes());
    const auto& volume = pcm_.nodal_volume();
    nodal_pressure_gradient_.assign(dim * n_nodes, 0.0);
    for (int e = 0; e < mesh_->n_simplices(); ++e) {
      const auto& grad = basis_gradients(e);
      const auto& s = mesh_->simplices()[static_cast<std::size_t>(e)];
      Point grad_e = Point::Zero();
      for (int j = 0; j <= dim; ++j)
        grad_e += p[static_cast<std::size_t>(s[static_cast<std::size_t>(j)])] * grad[static_cast<std::size_t>(j)];
      grad_e *= mesh_->measure(e) / (dim + 1);
      for (int node : s)
        for (std::size_t c = 0; c < dim; ++c)
          nodal_pressure_gradient_[dim * static_cast<std::size_t>(node) + c] += grad_e[static_cast<Eigen::Index>(c)];
    }
    // A periodic node's copies are one node of the fluid's rows (an image's rows join its source's) and of
    // the transfer (phi_i is the copies' sum over their summed volume): its G is their integrals summed over
    // their summed volume, the same at every copy (each copy's own integral over its own volume, as before
    // session 23, missed the adjoint at grains near a periodic face by up to 4e-3 of their momentum a step).
    const auto& copies = pcm_.periodic_nodes();
    for (std::size_t k = 0; k < copies.image.size(); ++k)
      for (std::size_t c = 0; c < dim; ++c)
        nodal_pressure_gradient_[dim * static_cast<std::size_t>(copies.representative[k]) + c] +=
            nodal_pressure_gradient_[dim * static_cast<std::size_t>(copies.image[k]) + c];
    const std::vector<double>& node_volume = copies.empty() ? volume : copies.volume;
    for (std::size_t i = 0; i < n_nodes; ++i)
      for (std::size_t c = 0; c < dim; ++c) nodal_pressure_gradient_[dim * i + c] /= node_volume[i];
    for (std::size_t k = 0; k < copies.image.size(); ++k)
      for (std::size_t c = 0; c < dim; ++c)
        nodal_pressure_gradient_[dim * static_cast<std::size_t>(copies.image[k]) + c] =
            nodal_pressure_gradient_[dim * static_cast<std::size_t>(copies.representative[k]) + c];
    for (std::size_t q = 0; q < n; ++q) {
      if (law_weight_[q] < 1.0 || shell_blend_[q] > 0.0 || shell_target_[q] > 0.0) continue;
      Point grad_p = Point::Zero();
      for (int k = share_offsets_[q]; k < share_offsets_[q + 1]; ++k) {
        const auto i = static_cast<std::size_t>(share_node_[static_cast<std::size_t>(k)]);
        grad_p += share_[static_cast<std::size_t>(k)] * Eigen::Map<const Point>(&nodal_pressure_gradient_[dim * i]);
      }
      pressure_force_[q] = -volume_[q] * grad_p;
    }
  }
  // Resolved grains (w < 1): the penalised part is a body in clear fluid (eps = 1 there, porosity_step),
  // which the penalisation holds against the dynamic pressure and the viscous stress, so both reach the
  // grain through its reaction; what the fluid does not carry is the buoyancy of the grain's volume,
  // -V_g rho_f g (the fluid inside it is in hydrostatic balance). (With the grain's volume in eps the
  // fluid's viscosity eps mu fell in the cut elements: a slip layer, half the drag deficit of the
  // masks that preceded, docs/coupling.md.)
  const Point rho_g = fluid_->parameters().density * fluid_->parameters().gravity;
  for (std::size_t q = 0; q < n; ++q) {
    const double w = law_weight_[q];
    if (w < 1.0 && shell_target_[q] == 0.0)
      pressure_force_[q] = w * pressure_force_[q] - (1.0 - w) * volume_[q] * rho_g;
  }
  // The total-force blend (coupled_stepper.hpp): P_default + sigma_T (P_shell - P_default), P_default
  // the default model's at its full weight, w0 (-V_g grad p) - (1 - w0) V_g rho_f g (the penalised part's
  // buoyancy), whatever lambda the fluid holds it at: in hydrostatic balance both are Archimedes'.
  for (std::size_t q = 0; q < n; ++q) {
    const double sigma_t = shell_target_[q];
    if (sigma_t == 0.0) continue;
    const double w0 = element_size_weight(radius_[q], element_size_[q]), lambda = total_force_fade(sigma_t);
    const double mix = shell_mix_[q], law = law_weight_[q] - shell_blend_[q], penalised = 1.0 - law_weight_[q];
    const Point buoyancy = -volume_[q] * rho_g, own = pressure_force_[q];
    const Point p_default = w0 * own + (1.0 - w0) * buoyancy;
    const Point total_force = buoyancy + lambda * (p_default - buoyancy) + sigma_t * (shell_pressure_[q] - buoyancy);
    // The linear blend's share 1 - mu in the ramps: its shell part, and the fluid's law and penalised
    // parts less the total-force blend's lambda w0 and lambda (1 - w0).
    pressure_force_[q] = mix * total_force + shell_linear_[q] * shell_pressure_[q] + (law - mix * lambda * w0) * own +
                         (penalised - mix * lambda * (1.0 - w0)) * buoyancy;
  }
}

template <int dim>
void CoupledStepper<dim>::resolved_reaction(std::size_t q, const std::vector<double>& u, const Point& v,
                                            const Spin& omega, Point& force, Spin& torque) const {
  // The fluid assembles the drag lumped (drag_step): node a receives V_a gamma_a (v_d,a - u_a), and grain
  // q's part of it at its nodes a is V_a gamma_qa (v_q(x_a) - u_a), v_q(x) = v_q + omega_q x (x - x_q)
  // its rigid velocity. The exact reaction of that part on the grain is
  //   F = sum_a V_a gamma_qa (u_a - v_q(x_a)),  T = sum_a V_a gamma_qa (x_a - x_q) x (u_a - v_q(x_a)).
  const auto& volume = pcm_.nodal_volume();
  force = Point::Zero();
  torque = Spin::Zero();
  for (int k = resolved_offsets_[q]; k < resolved_offsets_[q + 1]; ++k) {
    const auto a = static_cast<std::size_t>(resolved_node_[static_cast<std::size_t>(k)]);
    const double c = volume[a] * resolved_gamma_[static_cast<std::size_t>(k)];
    const Point ra = from_grain(q, resolved_node_[static_cast<std::size_t>(k)]);
    const Point slip = Eigen::Map<const Point>(&u[dim * a]) - v - Dim<dim>::spin_cross(omega, ra);
    force += c * slip;
    torque += c * Dim<dim>::cross_to_spin(ra, slip);
  }
}

template <int dim>
void CoupledStepper<dim>::exchange_forces(const std::vector<Point>& u, const std::vector<double>& u_nodal,
                                          const std::vector<Point>& v_held, const std::vector<Spin>& omega_held) {
  // F = F_p + w beta_law (u - v) + the penalisation's exact reaction (resolved_reaction), which also
  // gives the torque. Unresolved grains (w = 1) get the law's drag with their share-averaged u and no
  // torque: the existing model.
  const std::size_t n = x_.size();
  force_.assign(n, Point::Zero());
  torque_.assign(n, Spin::Zero());
  for (std::size_t q = 0; q < n; ++q) {
    if (share_offsets_[q] == share_offsets_[q + 1]) continue;
    force_[q] = pressure_force_[q] + (beta_[q] - beta_resolved_[q]) * (u[q] - v_[q]) + shell_explicit_[q];
    if (beta_resolved_[q] == 0.0) continue;
    Point f;
    resolved_reaction(q, u_nodal, v_held[q], omega_held[q], f, torque_[q]);
    force_[q] += f;
  }
}

template <int dim>
void CoupledStepper<dim>::hold_forces(double dt, double theta, const std::vector<Point>& centres, CoupledReport& report,
                                      const std::vector<Point>* predicted) {
  auto& g = *grains_;
  auto& bodies = g.bodies;
  const std::size_t n = force_.size(), n_bodies = g.n_bodies();
  bodies.force.assign(n_bodies, Point::Zero());
  bodies.torque.assign(n_bodies, grains::GrainSystem<dim>::Spin::Zero());
  beta_body_.assign(n_bodies, 0.0);
  using D = Dim<dim>;
  // Rotational stiffness of the resolved grains' fluid torque, estimated by the Stokes torque on a
  // rotating cylinder (2D, 4 pi mu R^2 per unit length) or sphere (3D, 8 pi mu R^3), weighted 1 - w:
  // the torque is held with it backward Euler as the force is with beta_stiff.
  rotation_body_.assign(n_bodies, 0.0);
  // The added mass of the fluid around a resolved grain (force_step gives its lagged inertia back),
  // taken implicitly: potential flow's c_a rho_f V_g (c_a = 1 for a cylinder, 1/2 for a sphere).
  added_mass_body_.assign(n_bodies, 0.0);
  const double mu = fluid_->parameters().viscosity;
  // Free clusters (bodies of >= 2 grains, not fixed) with implicit drag: their rotation's backward Euler (below) needs
  // s = sum_q beta_q r_q and B = sum_q beta_q [r_q]x^T [r_q]x (2D: sum_q beta_q |r_q|^2), r_q = x_q - x_b the arms at
  // the step's start (`centres`: the corrector's too, as the rotating sets' stiffness, hold_driven_sets).
  using SpinMatrix = typename grains::GrainSystem<dim>::SpinMatrix;
  const auto free_cluster = [&](std::size_t b) { return !bodies.fixed[b] && bodies.n_particles[b] >= 2; };
  bool any_cluster = false;
  if (parameters_.implicit_grain_drag)
    for (std::size_t b = 0; b < n_bodies && !any_cluster; ++b) any_cluster = free_cluster(b);
  if (any_cluster) {
    cluster_first_.assign(n_bodies, Point::Zero());
    cluster_stiffness_.assign(n_bodies, SpinMatrix::Zero());
    g.implicit_cluster.assign(n_bodies, 0);
    g.implicit_cluster_cross.assign(n_bodies, Point::Zero());
    g.implicit_cluster_rotation.assign(n_bodies, SpinMatrix::Zero());
  } else {
    g.implicit_cluster.clear();
    g.implicit_cluster_cross.clear();
    g.implicit_cluster_rotation.clear();
  }
  for (std::size_t q = 0; q < n; ++q) {
    const auto b = static_cast<std::size_t>(g.particles.body[q]);
    bodies.force[b] += force_[q];
    if (any_cluster && free_cluster(b)) {
      const Point r = centres[q] - bodies.x[b];
      cluster_first_[b] += beta_stiff_[q] * r;
      for (int k = 0; k < D::n_spin; ++k)  // column k: r x (e_k x r) = (|r|^2 1 - r r^T) e_k (2D: |r|^2)
        cluster_stiffness_[b].col(k) += beta_stiff_[q] * D::cross_to_spin(r, D::spin_cross(Spin(Spin::Unit(k)), r));
    }
    // The corrector's held torque: the mean force at the mean of the start's and the predicted lever arms
    // about the body's centre (as hold_driven_sets' for a rotating set; hpp). A single grain's arms are 0
    // at both ends (its centre is its body's), so its torque is unchanged bit for bit.
    const Point arm = centres[q] - bodies.x[b];
    const Point torque_arm = predicted ? Point(0.5 * (arm + ((*predicted)[q] - predicted_body_centre_[b]))) : arm;
    bodies.torque[b] += D::cross_to_spin(torque_arm, force_[q]) + torque_[q];
    beta_body_[b] += beta_stiff_[q];
    if (beta_resolved_[q] > 0.0) {
      const double r = radius_[q];
      rotation_body_[b] += (1.0 - law_weight_[q]) *
                           (dim == 2 ? 4.0 * std::numbers::pi * mu * r * r : 8.0 * std::numbers::pi * mu * r * r * r);
      if (q < inner_given_.size() && inner_given_[q])  // force_step gave it (1 + c_a) times its inner inertia
        added_mass_body_[b] +=
            (1.0 - law_weight_[q]) * added_mass_coefficient_v<dim> * fluid_->parameters().density * volume_[q];
    }
  }
  // Semi-implicit drag on the grain side (file comment): held = (F - theta a m g) / (1 + theta a).
  // The explicit alternative keeps a_b to count, after the grain step, the bodies beyond its limit.
  implicit_factor_.assign(n_bodies, 0.0);
  g.implicit_drag_factor.assign(n_bodies, 0.0);
  for (std::size_t b = 0; b < n_bodies; ++b) {
    const double inverse_mass = bodies.fixed[b] ? 0.0 : bodies.inverse_mass[b];
    const double a = dt * inverse_mass * beta_body_[b];
    implicit_factor_[b] = a;
    report.max_implicit_factor = std::max(report.max_implicit_factor, a);
    if (parameters_.implicit_grain_drag && a > 0.0) {
      const double m = 1.0 / inverse_mass;
      const double k = theta * a + (bodies.fixed[b] ? 0.0 : added_mass_body_[b] * inverse_mass);
      bodies.force[b] = (bodies.force[b] - k * m * g.gravity) / (1.0 + k);
      g.implicit_drag_factor[b] = k;  // the contacts' impulses see the same implicit drag (and added mass)
      if (any_cluster && free_cluster(b)) {
        // A free cluster (file comment of grains::GrainSystem::implicit_cluster; docs/coupling.md, "A free
        // cluster's rotation"): the drag on grain q at its velocity v + w x r_q, backward Euler with weight theta,
        // is the generalised stiffness K = sum_q beta_q J_q^T J_q, J_q = [1, -[r_q]x]: translation sum beta 1,
        // rotation B, cross -[s]x, s = sum_q beta_q r_q (zero only when the grains' beta-weighted centre is the
        // mass centre). (M + theta dt K) dV = dt (G + F(V^n), T_F) + sum J^T R is solved exactly on the grain side
        // (step.cpp: the rigid body of mass m' and inertia J' about x + C / m'), so the torque T_F is held as it is
        // (no factor) and the cluster gets C = theta dt s and theta dt B (plus the resolved grains' rotational
        // stiffness, isotropic, as for a single grain below). The held force is the translation's as before.
        g.implicit_cluster[b] = 1;
        g.implicit_cluster_cross[b] = theta * dt * cluster_first_[b];
        g.implicit_cluster_rotation[b] =
            theta * dt * (cluster_stiffness_[b] + rotation_body_[b] * SpinMatrix::Identity());
        continue;
      }
      // A single grain (its arms are 0: K has no cross term and no B): its torque, the resolved part's only, divided
      // by 1 + theta (a + a_rotation) as before (bit for bit).
      const double a_rotation = bodies.fixed[b] ? 0.0 : dt * rotation_body_[b] * bodies.inverse_inertia[b].maxCoeff();
      bodies.torque[b] /= (1.0 + theta * (a + a_rotation));
    }
  }
  hold_driven_sets(dt, theta, centres, report, predicted);
}

template <int dim>
typename CoupledStepper<dim>::Point CoupledStepper<dim>::rotation_centre(int group) const {
  return grains_->fixed_set_rotation_centre(group);
}

template <int dim>
typename CoupledStepper<dim>::Spin CoupledStepper<dim>::rotation_axis(int group) const {
  return grains_->fixed_set_axis(group);  // its unit axis (2D: z; 3D: any direction)
}

template <int dim>
void CoupledStepper<dim>::hold_driven_sets(double dt, double theta, const std::vector<Point>& centres,
                                           CoupledReport& report, const std::vector<Point>* predicted) {
  // Fixed sets with free axes (GrainSystem::set_fixed_motion; docs/coupling.md, "Free sets in a fluid"):
  // along its free axes the set is ONE body of mass M under M g, its load L, its contacts and the fluid's
  // force F = sum_q (F_p,q + beta_q (u_q - v^n)) on its grains (force_, as for a free body: the drag
  // at the set's velocity v^n, which every grain of it has). The drag is implicit as a free body's with
  // a = dt sum_q beta_q / M over its grains: M (1 + theta a)(v^{n+1} - v^n) = dt (M g + L + F) + sum R,
  // i.e. the held force (F - theta a (M g + L)) / (1 + theta a) over its bodies (GrainSystem sums
  // them with L) and the contacts' inverse mass 1 / (M (1 + theta a)) (implicit_drag_factor of its
  // bodies). The imposed axes ignore both. Resolved and shell-sampled grains are refused: their
  // penalisation's added mass and the shell law's blend are written for free bodies only.
  // A freely rotating set (free_rotation, no free axes: its centre imposed, or a pivot) turns as ONE
  // body about its axis n through its centre c (pivot or centre of mass) under the fluid's torque
  // T_F = n . sum_q r_q x F_q, r_q = x_q - c, F_q = F_p,q + beta_q (u_q - v_q^n) at each grain's own
  // velocity v_q^n = v_c + w^n n x r_q (the bodies' velocities). Its drag is implicit as one rotating
  // body's: the drag's change with w is -beta_q dw n x r_q, whose moment is -beta_q |r_q,perp|^2 dw, so
  // I (1 + theta b)(w^{n+1} - w^n) = dt (T + T_F) + sum r x R, b = dt sum_q beta_q |r_q,perp|^2 / I:
  // the held torque T_F n on its first body (bodies.torque; GrainSystem adds it to its `torque`), and
  // its implicit_rotation_factor theta b, with which the grain side turns it at 1 / (I (1 + theta b))
  // for every torque (its `torque`, the weight's moment about a pivot at each sub-step's pose, T_F) and
  // its contacts. With free axes too (a wheel) the drag couples translation and rotation through
  // C = theta dt P sum_q beta_q n x r_q: the set's generalised mass is A = [[M (1 + theta a) P, C], [C^T,
  // I (1 + theta b)]]; the coupling holds F (each body's sum, unscaled) and T_F and sets the factors theta a,
  // theta b and C (implicit_drag_cross), and the grain side solves with A exactly (fixed_sets.cpp,
  // begin_fixed_motions, setup_driven_contacts). With exact_momentum the fluid receives the set's
  // backward-Euler part theta dt D dV, D = sum_q beta_q J_q^T J_q, grain by grain (give_backward_euler_impulse).
  auto& g = *grains_;
  auto& bodies = g.bodies;
  const int n_groups = g.n_fixed_groups();
  rotating_centre_.assign(static_cast<std::size_t>(n_groups), Point::Zero());
  bool any_rotating = false;
  for (int group = 0; group < n_groups; ++group)
    if (const auto* motion = g.fixed_motion(group); motion && motion->free_rotation) any_rotating = true;
  g.implicit_rotation_factor.assign(any_rotating ? g.n_bodies() : 0, 0.0);
  bool any_wheel = false;  // a set both free along axes and rotating freely
  for (int group = 0; group < n_groups; ++group)
    if (const auto* motion = g.fixed_motion(group); motion && motion->free_rotation && motion->any_free())
      any_wheel = true;
  g.implicit_drag_cross.assign(any_wheel ? g.n_bodies() : 0, Point::Zero());
  for (int group = 0; group < n_groups; ++group) {
    const auto* motion = g.fixed_motion(group);
    if (!motion || !(motion->any_free() || motion->free_rotation)) continue;
    // In a plain periodic box the set's lever arms go through the images (GrainSystem::fixed_set_offset);
    // a Lees-Edwards box (the case file refuses it with a fluid) has no fluid written for its sheared images.
    if (g.periodic().lees_edwards)
      throw Error(fixed_set_name(group) +
                      (motion->free_rotation ? ", a freely rotating fixed set," : ", a fixed set with free axes,") +
                      " is in a Lees-Edwards box with a fluid",
                  "free fixed set in a fluid",
                  "the fluid coupling has no sheared images: give the grains a plain periodic box (no Lees-Edwards "
                  "shear) or impose the set's motion (leave out its `free` and `free_rotation`)");
    const auto tag = static_cast<unsigned char>(group + 1);
    for (std::size_t q = 0; q < force_.size(); ++q)
      if (bodies.fixed[static_cast<std::size_t>(g.particles.body[q])] == tag &&
          (beta_resolved_[q] > 0.0 || shell_blend_[q] > 0.0 || shell_target_[q] > 0.0)) {
        const std::string name = fixed_set_name(group);
        char figures[160];
        std::snprintf(figures, sizeof figures, "d / h = %.3g (d = %.4g m, the element size h = %.4g m)",
                      2.0 * radius_[q] / element_size_[q], 2.0 * radius_[q], element_size_[q]);
        const bool resolved = beta_resolved_[q] > 0.0;
        const char* kind = motion->free_rotation ? ", a freely rotating fixed set," : ", a fixed set with free axes,";
        throw grains::GrainError(
            int(q),  // (a case names its [[grains]] entry and CSV row: sim::run_refusal)
            name + kind + " has grains " +
                (resolved ? "wider than the fluid's elements" : "in the shell-sampled drag's range") + ": " + figures +
                " at its grain " + std::to_string(q) +
                " (the first): the set's motion is written for the drag law's force alone",
            motion->free_rotation ? "freely rotating fixed set in a fluid" : "fixed set with free axes in a fluid",
            resolved ? "a free set's grains must be unresolved, d <= h: mesh the fluid with elements at "
                       "least as wide as its grains where it moves (fluid.mesh, fluid.mesh_size_factor), or "
                       "impose its velocity on every axis "
                       "(leave out its `free`)"
                     : "a free set's grains must use the drag law alone: set coupling.shell_sampled_drag = "
                       "false, mesh the fluid with elements at least 3 d wide where it moves, or impose its "
                       "velocity on every axis (leave out its `free`)");
      }
    if (motion->free_rotation) {
      const Point c = rotation_centre(group);
      const Spin n = rotation_axis(group);
      rotating_centre_[static_cast<std::size_t>(group)] = c;
      double torque = 0.0, stiffness = 0.0;  // T_F and sum_q beta_q |r_q,perp|^2
      // The corrector's held torque: the mean force at the mean of the start's and the predicted lever
      // arms (the force's time level and its arm's alike, second order; hpp).
      const Point c_predicted = predicted ? predicted_rotation_centre_[static_cast<std::size_t>(group)] : c;
      for (std::size_t q = 0; q < force_.size(); ++q) {
        if (bodies.fixed[static_cast<std::size_t>(g.particles.body[q])] != tag) continue;
        const Point r = g.fixed_set_offset(group, Point(centres[q] - c));  // through the images (periodic)
        const Point arm =
            predicted ? Point(0.5 * (r + g.fixed_set_offset(group, Point((*predicted)[q] - c_predicted)))) : r;
        torque += n.dot(Dim<dim>::cross_to_spin(arm, force_[q]) + torque_[q]);
        const Point lever = Dim<dim>::spin_cross(n, r);  // n x r, of length |r_perp|
        stiffness += beta_stiff_[q] * lever.squaredNorm();
      }
      const double b = dt * stiffness * (1.0 / g.fixed_set_inertia(group));
      report.max_implicit_factor = std::max(report.max_implicit_factor, b);
      // With free axes too (a wheel): the translation's a = dt sum beta / M and the cross term
      // C = theta dt sum_q beta_q (n x r_q) (the grain side masks it to the free axes); bodies.force keeps
      // each body's sum of the fluid's force (hold_forces: a fixed body's is not scaled), F in total, which
      // the grain side solves with the set's generalised mass (fixed_sets.cpp, begin_fixed_motions).
      double a = 0.0;
      Point cross = Point::Zero();
      if (motion->any_free()) {
        const DrivenSetSums sums = driven_set_sums(group);
        if (sums.mass > 0.0) a = dt * sums.beta / sums.mass;
        for (std::size_t q = 0; q < force_.size(); ++q)
          if (bodies.fixed[static_cast<std::size_t>(g.particles.body[q])] == tag)
            cross += beta_stiff_[q] * Dim<dim>::spin_cross(n, g.fixed_set_offset(group, Point(centres[q] - c)));
        cross *= theta * dt;
        report.max_implicit_factor = std::max(report.max_implicit_factor, a);
      }
      bool first = true;
      for (std::size_t body = 0; body < g.n_bodies(); ++body)
        if (bodies.fixed[body] == tag) {
          bodies.torque[body] = first ? Spin(torque * n) : Spin(Spin::Zero());
          if (first) implicit_factor_[body] = std::max(a, b);  // the set counted once (n_explicit_unstable)
          g.implicit_rotation_factor[body] = parameters_.implicit_grain_drag ? theta * b : 0.0;
          if (motion->any_free() && parameters_.implicit_grain_drag) {
            g.implicit_drag_factor[body] = theta * a;
            g.implicit_drag_cross[body] = cross;
          }
          first = false;
        }
      continue;
    }
    const DrivenSetSums sums = driven_set_sums(group);
    const double mass = sums.mass, beta = sums.beta;
    const int n_members = sums.n_members;
    if (!(mass > 0.0)) continue;  // GrainSystem::step refuses it
    const double a = dt * beta / mass;
    report.max_implicit_factor = std::max(report.max_implicit_factor, a);
    for (std::size_t b = 0; b < g.n_bodies(); ++b)
      if (bodies.fixed[b] == tag) {
        implicit_factor_[b] = a;  // the set counted once (n_explicit_unstable): on its first body
        break;
      }
    if (!parameters_.implicit_grain_drag || a == 0.0) continue;
    const double k = theta * a;
    const Point share = k * (mass * g.gravity + motion->load) / n_members;
    for (std::size_t b = 0; b < g.n_bodies(); ++b)
      if (bodies.fixed[b] == tag) {
        bodies.force[b] = (bodies.force[b] - share) / (1.0 + k);
        g.implicit_drag_factor[b] = k;
      }
  }
}

template <int dim>
void CoupledStepper<dim>::force_step(double dt, CoupledReport& report) {
  evaluate_fluid_fields();
  // The fluid inside a resolved grain is plain fluid held rigid by the penalisation (eps = 1,
  // porosity_step): the reaction carries its inertia, which the fluid gave it over this step, and the
  // grain would feel it one step late (the partitioned added-mass instability: ten Cate's sphere,
  // rho_p / rho_f = 1.155, oscillated and grew without this). The grain gets that momentum change
  // back, (1 - w) rho_f d/dt int_{V_g} u and its moment, from the fluid's own velocity (Kempe &
  // Froehlich 2012, J. Comput. Phys. 231), int_{V_g} f = V_g sum_i s_gi f_i with the overlap shares,
  // over the nodes that the last step held too: those deeper inside than twice this step's travel
  // (a node the grain has just covered goes from the outer flow to the rigid velocity, which is not
  // an acceleration of the grain: counted, it pushed the settling disk of examples/sedimentation-2d
  // 2% faster), scaled from their share to the whole grain. The fluid step accelerates the fluid around
  // the grain with it too, its added mass c_a rho_f V_g (potential flow), so the force gets (1 + c_a)
  // times the inner momentum change and hold_forces takes c_a rho_f V_g implicitly (with the inner part
  // alone E1 kept a zig-zag of +-16% step to step). Counted with the pressure force: the part of the
  // fluid's force the drag exchange does not carry, like the buoyancy.
  // The added mass is only taken where it is implicit (hold_forces: implicit grain drag) and only for
  // the grains whose inner momentum change was given back (inner_given_): elsewhere the factor is 1.
  inner_torque_.assign(x_.size(), Spin::Zero());
  inner_given_.assign(x_.size(), 0);
  if (!u_nodal_start_.empty()) {
    const auto& u = fluid_->velocity();
    const double rho = fluid_->parameters().density;
    for (std::size_t q = 0; q < x_.size(); ++q) {
      if (beta_resolved_[q] == 0.0) continue;
      const double travel = 2.0 * (v_[q].norm() + radius_[q] * omega_[q].norm()) * dt;
      double deep = 0.0;
      Point momentum = Point::Zero();
      Spin moment = Spin::Zero();
      for (int k = share_offsets_[q]; k < share_offsets_[q + 1]; ++k) {
        const auto i = static_cast<std::size_t>(share_node_[static_cast<std::size_t>(k)]);
        const Point ri = from_grain(q, share_node_[static_cast<std::size_t>(k)]);
        if (ri.norm() - radius_[q] > -travel) continue;
        const double s = share_[static_cast<std::size_t>(k)];
        const Point change =
            s * (Eigen::Map<const Point>(&u[dim * i]) - Eigen::Map<const Point>(&u_nodal_start_[dim * i]));
        deep += s;
        momentum += change;
        moment += Dim<dim>::cross_to_spin(ri, change);
      }
      if (deep == 0.0) continue;
      const double c = (1.0 - law_weight_[q]) * rho * volume_[q] / (deep * dt);
      // A fixed body takes no added mass in hold_forces (its velocity is prescribed): its inner momentum
      // change once, so that its fluid force (fixed_fluid_force) is the penalisation's reaction plus it.
      const bool fixed = grains_->bodies.fixed[static_cast<std::size_t>(grains_->particles.body[q])] != 0;
      inner_given_[q] = parameters_.implicit_grain_drag && !fixed ? 1 : 0;
      pressure_force_[q] += (1.0 + (inner_given_[q] ? added_mass_coefficient_v<dim> : 0.0)) * c * momentum;
      inner_torque_[q] += c * moment;
    }
  }
  exchange_forces(u_grain_, fluid_->velocity(), v_, omega_);
  for (std::size_t q = 0; q < x_.size(); ++q) torque_[q] += inner_torque_[q];
  sum_fixed_sets(x_);
  hold_forces(dt, 1.0, x_, report);
}

template <int dim>
void CoupledStepper<dim>::sum_fixed_sets(const std::vector<Point>& centres) {
  const auto& g = *grains_;
  const auto n_groups = static_cast<std::size_t>(g.n_fixed_groups());
  fixed_force_.assign(n_groups, Point::Zero());
  fixed_torque_.assign(n_groups, Spin::Zero());
  if (n_groups == 0) return;
  // A freely rotating set's torque about its centre of rotation (pivot or centre of mass), as its
  // grains' report (torque_<tag>_*) and its motion; other sets' as before, each body's about its centre.
  rotating_report_centre_.assign(n_groups, Point::Zero());
  rotating_report_.assign(n_groups, 0);
  for (std::size_t k = 0; k < n_groups; ++k)
    if (const auto* m = g.fixed_motion(static_cast<int>(k)); m && m->free_rotation) {
      rotating_report_[k] = 1;
      rotating_report_centre_[k] = rotation_centre(static_cast<int>(k));
    }
  for (std::size_t q = 0; q < force_.size(); ++q) {
    const auto b = static_cast<std::size_t>(g.particles.body[q]);
    if (!g.bodies.fixed[b]) continue;
    const std::size_t group = g.bodies.fixed[b] - 1u;
    fixed_force_[group] += force_[q];
    // (a rotating set's arm through the images, as its motion's: GrainSystem::fixed_set_offset)
    const Point arm = rotating_report_[group] ? g.fixed_set_offset(static_cast<int>(group),
                                                                   Point(centres[q] - rotating_report_centre_[group]))
                                              : Point(centres[q] - g.bodies.x[b]);
    fixed_torque_[group] += Dim<dim>::cross_to_spin(arm, force_[q]) + torque_[q];
  }
}

template void CoupledStepper<2>::evaluate_fluid_fields();
template void CoupledStepper<2>::resolved_reaction(std::size_t, const std::vector<double>&, const Point&, const Spin&,
                                                   Point&, Spin&) const;
template void CoupledStepper<2>::exchange_forces(const std::vector<Point>&, const std::vector<double>&,
                                                 const std::vector<Point>&, const std::vector<Spin>&);
template void CoupledStepper<2>::hold_forces(double, double, const std::vector<Point>&, CoupledReport&,
                                             const std::vector<Point>*);
template CoupledStepper<2>::Point CoupledStepper<2>::rotation_centre(int) const;
template CoupledStepper<2>::Spin CoupledStepper<2>::rotation_axis(int) const;
template void CoupledStepper<2>::hold_driven_sets(double, double, const std::vector<Point>&, CoupledReport&,
                                                  const std::vector<Point>*);
template void CoupledStepper<2>::force_step(double, CoupledReport&);
template void CoupledStepper<2>::sum_fixed_sets(const std::vector<Point>&);
template void CoupledStepper<3>::evaluate_fluid_fields();
template void CoupledStepper<3>::resolved_reaction(std::size_t, const std::vector<double>&, const Point&, const Spin&,
                                                   Point&, Spin&) const;
template void CoupledStepper<3>::exchange_forces(const std::vector<Point>&, const std::vector<double>&,
                                                 const std::vector<Point>&, const std::vector<Spin>&);
template void CoupledStepper<3>::hold_forces(double, double, const std::vector<Point>&, CoupledReport&,
                                             const std::vector<Point>*);
template CoupledStepper<3>::Point CoupledStepper<3>::rotation_centre(int) const;
template CoupledStepper<3>::Spin CoupledStepper<3>::rotation_axis(int) const;
template void CoupledStepper<3>::hold_driven_sets(double, double, const std::vector<Point>&, CoupledReport&,
                                                  const std::vector<Point>*);
template void CoupledStepper<3>::force_step(double, CoupledReport&);
template void CoupledStepper<3>::sum_fixed_sets(const std::vector<Point>&);

}  // namespace grainflow::coupling
