// CoupledStepper::choose_drag_linearisation: drag_linearisation = automatic's weight theta per free body and
// driven set (coupled_stepper.hpp, "Drag linearisation"; docs/coupling.md "Picard or Newton", `auto`), in a file
// of its own so that coupled_stepper.cpp keeps the step itself.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <vector>

#include "grainflow/coupling/coupled_stepper.hpp"
#include "grainflow/coupling/drag_screen.hpp"

namespace grainflow::coupling {

template <int dim>
void CoupledStepper<dim>::choose_drag_linearisation(double dt, CoupledReport& report) {
  // DragAmplification's sums for each mode (hpp), the fluid's velocity held. A free body: its translation along
  // the direction e where ring is largest, the top eigenvector of S = sum_q p_q k_q s_q s_q^T (a lone grain: its
  // slip; ring = dt lambda_max(S) / m, across = dt (tr S - lambda_max) / m, a = dt sum beta_stiff / m; the other
  // directions ring less; a cluster's rotation, whose torque is held scaled by the translation's 1 / (1 + a), is
  // not a mode of its own here). A driven fixed set: its translation along its free axes (S projected on them, M
  // its mass) and its rotation about its axis (t_q = n x r_q, M its moment of inertia), the larger weight of the
  // two (the factor grows with theta: neither mode then rings). Prescribed bodies (no motion of their own):
  // picard. Screen: ring <= k_max a with k_max the largest k of the grains, so a mode with a <= 1 / auto_k_bound
  // cannot ring for k below auto_k_bound = 2 (every law's k is at most 1.000 over eps in [0.3, 1] and below 1.52
  // over eps in [0.01, 1], i.e. max_solid_fraction <= 0.99, Re in [1e-3, 1e5]: AutoDrag.SlipExponentStaysWell-
  // BelowTheScreensBound; Beetstra's reaches 2.35 at eps 0.001): k is evaluated only for the grains of the other
  // bodies and sets (heavy grains at ordinary steps, a ~ 0.01-0.1, cost the sums alone).
  constexpr double auto_k_bound = 2.0;
  const auto& g = *grains_;
  const auto& bodies = g.bodies;
  const std::size_t n = x_.size(), n_bodies = g.n_bodies();
  const int n_groups = g.n_fixed_groups();
  using Matrix = Eigen::Matrix<double, dim, dim>;
  auto largest = [](const Matrix& m) {
    Eigen::SelfAdjointEigenSolver<Matrix> solver;
    solver.computeDirect(m, Eigen::EigenvaluesOnly);
    return solver.eigenvalues().maxCoeff();
  };
  auto ring_part = [&](std::size_t q) {  // p k s s^T / |s|^2
    const double s2 = auto_slip_[q].squaredNorm();
    return Matrix(s2 > 0.0 ? Matrix(auto_law_[q] * auto_k_[q] / s2 * (auto_slip_[q] * auto_slip_[q].transpose()))
                           : Matrix(Matrix::Zero()));
  };
  auto_body_theta_.assign(n_bodies, 0.0);
  auto_group_theta_.assign(static_cast<std::size_t>(n_groups), 0.0);
  auto& stiff = auto_body_stiff_;
  auto& trace = auto_body_trace_;
  stiff.assign(n_bodies, 0.0);
  trace.assign(n_bodies, 0.0);
  auto_body_count_.assign(n_bodies, 0);
  // A driven set's modes: translation (its free axes; mass M) and rotation (axis n about c; inertia I).
  auto set_mass = [&](int group) {
    double mass = 0.0;
    const auto tag = static_cast<unsigned char>(group + 1);
    for (std::size_t b = 0; b < n_bodies; ++b)
      if (bodies.fixed[b] == tag) mass += g.mass(static_cast<int>(b));
    const auto* motion = g.fixed_motion(group);
    return motion->mass > 0.0 ? motion->mass : mass;
  };
  // The screen's implicit factors: per free body dt sum beta_stiff / m; per driven set the larger of its modes'.
  for (std::size_t q = 0; q < n; ++q) {
    const auto b = static_cast<std::size_t>(g.particles.body[q]);
    stiff[b] += beta_stiff_[q];
  }
  std::vector<double>& set_factor = auto_group_factor_;
  set_factor.assign(static_cast<std::size_t>(n_groups), 0.0);
  for (int group = 0; group < n_groups; ++group) {
    const auto* motion = g.fixed_motion(group);
    if (!motion || !motion->driven()) continue;
    const auto tag = static_cast<unsigned char>(group + 1);
    double a = 0.0;
    if (motion->any_free()) {
      double sum = 0.0;
      for (std::size_t b = 0; b < n_bodies; ++b)
        if (bodies.fixed[b] == tag) sum += stiff[b];
      const double mass = set_mass(group);
      if (mass > 0.0) a = dt * sum / mass;
    }
    if (motion->free_rotation) {
      const Point c = rotation_centre(group);
      const Spin axis = rotation_axis(group);
      double sum = 0.0;
      for (std::size_t q = 0; q < n; ++q)
        if (bodies.fixed[static_cast<std::size_t>(g.particles.body[q])] == tag)
          sum += beta_stiff_[q] * Dim<dim>::spin_cross(axis, g.fixed_set_offset(group, Point(x_[q] - c))).squaredNorm();
      const double inertia = g.fixed_set_inertia(group);
      if (inertia > 0.0) a = std::max(a, dt * sum / inertia);
    }
    set_factor[static_cast<std::size_t>(group)] = a;
  }
  // k for the grains of the bodies and sets the screen keeps (drag_step's arguments: bit for bit newton's k).
  const double rho = fluid_->parameters().density, mu = fluid_->parameters().viscosity;
  bool any = false;
  // The Reynolds screen (drag_screen.hpp): a free body with a <= 2 whose eligible grains are all at eps >= 0.01 and
  // Re <= Re_half has every k <= 1/2, so ring <= a / 2 <= 1: no k for it (its particles are contiguous: checked once,
  // at its first eligible grain).
  const double re_half = half_slip_exponent_reynolds(parameters_.drag);
  visit_drag_law(parameters_.drag, [&](auto law) {
    using Law = decltype(law);
    std::size_t screened_body = n_bodies;  // the body the last check was for, and its verdict
    bool slow = false;
    for (std::size_t q = 0; q < n; ++q) {
      if (!(auto_beta_sphere_[q] > 0.0)) continue;  // not eligible (drag_step)
      const auto b = static_cast<std::size_t>(g.particles.body[q]);
      double a = 0.0;
      if (!bodies.fixed[b])
        a = bodies.inverse_mass[b] > 0.0 ? dt * bodies.inverse_mass[b] * stiff[b] : 0.0;
      else
        a = set_factor[static_cast<std::size_t>(bodies.fixed[b] - 1)];
      if (!(a * auto_k_bound > 1.0)) continue;
      if (!bodies.fixed[b] && a <= 2.0 && re_half > 0.0) {
        if (screened_body != b) {
          screened_body = b;
          slow = true;
          const auto first = static_cast<std::size_t>(bodies.first_particle[b]);
          const auto end = first + static_cast<std::size_t>(bodies.n_particles[b]);
          for (std::size_t p = first; p < end && slow; ++p)
            if (auto_beta_sphere_[p] > 0.0)
              slow = auto_eps_[p] >= auto_screen_min_eps &&
                     Law::reynolds(2.0 * radius_[p], auto_eps_[p], auto_slip_[p].norm(), rho, mu) <= re_half;
        }
        if (slow) continue;
      }
      auto_k_[q] = std::max(
          0.0, slip_exponent<Law>(2.0 * radius_[q], auto_eps_[q], auto_slip_[q].norm(), rho, mu, auto_beta_sphere_[q]));
      any = any || auto_k_[q] > 0.0;
    }
  });
  if (!any) return;  // picard for every grain
  // Free bodies: ring and across per body (a lone grain's S has rank one: lambda_max = tr S).
  for (std::size_t q = 0; q < n; ++q) {
    const auto b = static_cast<std::size_t>(g.particles.body[q]);
    if (bodies.fixed[b] || !(auto_k_[q] > 0.0)) continue;
    trace[b] += auto_law_[q] * auto_k_[q];
    ++auto_body_count_[b];
  }
  bool clusters = false;
  for (std::size_t b = 0; b < n_bodies; ++b) clusters = clusters || auto_body_count_[b] > 1;
  if (clusters) {
    auto_ring_.assign(n_bodies, Matrix::Zero());
    for (std::size_t q = 0; q < n; ++q) {
      const auto b = static_cast<std::size_t>(g.particles.body[q]);
      if (!bodies.fixed[b] && auto_body_count_[b] > 1 && auto_k_[q] > 0.0) auto_ring_[b] += ring_part(q);
    }
  }
  for (std::size_t b = 0; b < n_bodies; ++b) {
    if (!(trace[b] > 0.0)) continue;
    const double scale = dt * bodies.inverse_mass[b];
    const double top = auto_body_count_[b] > 1 ? largest(auto_ring_[b]) : trace[b];
    auto_body_theta_[b] = DragAmplification{scale * stiff[b], scale * top, scale * (trace[b] - top)}.tangent_weight();
  }
  // Driven fixed sets.
  for (int group = 0; group < n_groups; ++group) {
    const auto* motion = g.fixed_motion(group);
    if (!motion || !motion->driven() || !(set_factor[static_cast<std::size_t>(group)] * auto_k_bound > 1.0)) continue;
    const auto tag = static_cast<unsigned char>(group + 1);
    double theta = 0.0;
    if (motion->any_free()) {
      double sum_stiff = 0.0, sum_trace = 0.0;
      Matrix s = Matrix::Zero();
      for (std::size_t q = 0; q < n; ++q) {
        if (bodies.fixed[static_cast<std::size_t>(g.particles.body[q])] != tag) continue;
        sum_stiff += beta_stiff_[q];
        if (auto_k_[q] > 0.0) {
          s += ring_part(q);
          sum_trace += auto_law_[q] * auto_k_[q];
        }
      }
      Matrix free = Matrix::Zero();
      for (int axis = 0; axis < dim; ++axis)
        free(axis, axis) = motion->free[static_cast<std::size_t>(axis)] ? 1.0 : 0.0;
      const double mass = set_mass(group);
      if (mass > 0.0 && sum_trace > 0.0) {
        const double scale = dt / mass, top = largest(Matrix(free * s * free));
        theta = DragAmplification{scale * sum_stiff, scale * top, scale * (sum_trace - top)}.tangent_weight();
      }
    }
    if (motion->free_rotation) {
      const Point c = rotation_centre(group);
      const Spin axis = rotation_axis(group);
      double sum_stiff = 0.0, ring = 0.0, across = 0.0;
      for (std::size_t q = 0; q < n; ++q) {
        if (bodies.fixed[static_cast<std::size_t>(g.particles.body[q])] != tag) continue;
        const Point lever = Dim<dim>::spin_cross(axis, g.fixed_set_offset(group, Point(x_[q] - c)));  // n x r
        const double t2 = lever.squaredNorm(), s2 = auto_slip_[q].squaredNorm();
        sum_stiff += beta_stiff_[q] * t2;
        if (auto_k_[q] > 0.0 && s2 > 0.0) {
          const double along = auto_slip_[q].dot(lever) * auto_slip_[q].dot(lever) / s2;
          ring += auto_law_[q] * auto_k_[q] * along;
          across += auto_law_[q] * auto_k_[q] * (t2 - along);
        }
      }
      const double inertia = g.fixed_set_inertia(group);
      if (inertia > 0.0 && ring > 0.0) {
        const double scale = dt / inertia;
        theta = std::max(theta, DragAmplification{scale * sum_stiff, scale * ring, scale * across}.tangent_weight());
      }
    }
    auto_group_theta_[static_cast<std::size_t>(group)] = theta;
  }
  // The tangent with weight theta (drag_step's newton arithmetic with theta k for k) for the bodies' and sets'
  // grains where theta > 0.
  for (std::size_t q = 0; q < n; ++q) {
    if (!(auto_k_[q] > 0.0)) continue;
    const auto b = static_cast<std::size_t>(g.particles.body[q]);
    const double theta =
        bodies.fixed[b] ? auto_group_theta_[static_cast<std::size_t>(bodies.fixed[b] - 1)] : auto_body_theta_[b];
    const double k = theta * auto_k_[q];
    if (!(k > 0.0)) continue;
    beta_[q] = auto_shell_[q] + auto_law_[q] * (1.0 + k) + beta_resolved_[q];
    beta_stiff_[q] = auto_shell_[q] + auto_law_[q] * (1.0 + k) + auto_free_[q];
    shell_explicit_[q] -= auto_law_[q] * k * auto_slip_[q];
    ++report.n_newton_drag;
  }
}

template void CoupledStepper<2>::choose_drag_linearisation(double, CoupledReport&);
template void CoupledStepper<3>::choose_drag_linearisation(double, CoupledReport&);

}  // namespace grainflow::coupling
