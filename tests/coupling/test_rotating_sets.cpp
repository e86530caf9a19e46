// A freely rotating fixed set in a fluid (GrainSystem::set_fixed_motion with free_rotation, turned by
// CoupledStepper::hold_driven_sets; docs/coupling.md, "Free sets in a fluid"): about its centre of mass
// (its centre's velocity imposed) or a pivot, the set turns as one rigid body under its torque, the
// weight's moment about a pivot and the fluid's torque on its grains (each grain's drag at its own
// velocity v_c + w x r_i), the drag implicit as one rotating body's, I (1 + theta b) dw = dt (T + T_F),
// b = dt sum beta_i |r_i,perp|^2 / I, and with exact_momentum the fluid receives exactly the reaction.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "grainflow/core/error.hpp"
#include "grainflow/coupling/coupled_stepper.hpp"
#include "grainflow/mesh/mesh.hpp"
#include "grainflow/mesh/point_locator.hpp"
#include "model_force.hpp"
#include "node_masses.hpp"

using namespace grainflow;
using namespace grainflow::coupling;

namespace {

constexpr double rho_f = 1000.0, mu = 1e-2, rho_s = 2500.0, g = 9.81, r = 1.5e-4;  // disks d = 0.3 mm
using Motion = grains::GrainSystem<2>::FixedMotion;

fluid::Parameters<2> water(double gravity, bool stokes = false) {
  fluid::Parameters<2> fp;
  fp.density = rho_f;
  fp.viscosity = mu;
  fp.gravity = Vec<2>(0.0, -gravity);
  fp.stokes = stokes;
  return fp;
}

void close_box(fluid::Solver<2>& fluid) {
  for (const char* side : {"bottom", "top", "left", "right"}) fluid.set_wall(side);
}

// The fluid at rest at its hydrostatic pressure rho_f g (H - y).
void hydrostatic(fluid::Solver<2>& fluid, const mesh::Mesh<2>& m, double H) {
  std::vector<double> p(static_cast<std::size_t>(m.n_nodes()));
  for (int i = 0; i < m.n_nodes(); ++i) p[std::size_t(i)] = rho_f * g * (H - m.nodes()[std::size_t(i)].y());
  fluid.set_state(std::vector<double>(2 * p.size(), 0.0), p);
}

double cross(const Vec<2>& a, const Vec<2>& b) { return a.x() * b.y() - a.y() * b.x(); }

// The fluid's force on a grain at x moving at v as the coupling's model A gives it (PCM, staggered;
// model_force.hpp), recomputed from the fields, independently of the stepper.
using GrainForce = test::ModelForce<2>;
GrainForce model_force(const mesh::Mesh<2>& m, const mesh::PointLocator<2>& locator, const fluid::Solver<2>& fluid,
                       const std::vector<double>& u_old, const Vec<2>& x, const Vec<2>& v) {
  return test::model_force<2>(m, locator, fluid, u_old, x, v, r, rho_f, mu);
}

// A porous rotor: a ring of 24 glass disks at radius 1.5 mm about the centre of a closed 5 x 5 mm box of
// liquid (mu = 1e-2, no gravity), mesh 16 x 16 (h = 0.31 mm >= d: unresolved), one fixed set turning
// freely about its centre of mass (its centre's velocity imposed: 0).
constexpr double L = 0.005, R0 = 0.0015;
constexpr int n_ring = 24;

struct Rotor {
  mesh::Mesh<2> m = mesh::structured_box<2>(Vec<2>::Zero(), Vec<2>(L, L), {16, 16});
  fluid::Solver<2> fluid;
  grains::GrainSystem<2> grains;
  // pairs: the ring's neighbouring disks 2k, 2k + 1 glued into 12 two-disk clusters (add_cluster: a body's
  // centre is then not its grains' centres), started at rest
  explicit Rotor(double torque, double omega0 = 0.0, bool stokes = false, bool pairs = false)
      : fluid(m, water(0.0, stokes)) {
    close_box(fluid);
    grains.gravity = Vec<2>::Zero();
    const auto at = [](int k) {
      const double a = 2 * std::numbers::pi * k / n_ring;
      return Vec<2>(0.5 * L + R0 * std::cos(a), 0.5 * L + R0 * std::sin(a));
    };
    for (int k = 0; k < n_ring; ++k) {
      if (pairs) {
        if (k % 2 == 0) grains.set_fixed_group(grains.add_cluster({at(k), at(k + 1)}, {r, r}, rho_s, 0), 0);
        continue;
      }
      const double a = 2 * std::numbers::pi * k / n_ring;
      const int b = grains.add_grain(at(k), r, rho_s, 0);
      grains.set_fixed_group(b, 0);
      grains.bodies.omega[std::size_t(b)][0] = omega0;
      grains.bodies.v[std::size_t(b)] = omega0 * R0 * Vec<2>(-std::sin(a), std::cos(a));
    }
    Motion motion;
    motion.free_rotation = true;
    motion.torque = torque;
    grains.set_fixed_motion(0, motion);
  }
  // the set's moment of inertia about its centre: sum m (|r|^2 + r_g^2 / 2) over its disks
  double inertia() const {
    const double mass = rho_s * std::numbers::pi * r * r;
    double sum = 0.0;
    for (int q = 0; q < n_ring; ++q)
      sum += mass * ((grains.particle_position(q) - Vec<2>(0.5 * L, 0.5 * L)).squaredNorm() + 0.5 * r * r);
    return sum;
  }
};

// Per step: the fluid's torque on the rotor about its centre and sum beta |r|^2 from the model's force
// at the step's start positions and velocities and the fluid's end-of-step fields (the staggered
// scheme's F^n).
struct Seen {
  double torque = 0.0, stiffness = 0.0;
};
Seen seen_torque(const Rotor& rotor, const mesh::PointLocator<2>& locator, const std::vector<double>& u_old,
                 const std::vector<Vec<2>>& x, const std::vector<Vec<2>>& v) {
  Seen out;
  const Vec<2> c(0.5 * L, 0.5 * L);
  for (std::size_t q = 0; q < x.size(); ++q) {
    const GrainForce f = model_force(rotor.m, locator, rotor.fluid, u_old, x[q], v[q]);
    out.torque += cross(x[q] - c, f.force);
    out.stiffness += f.beta * (x[q] - c).squaredNorm();
  }
  return out;
}

}  // namespace

// (i) Spin-up to the drag balance. The rotor under a constant torque T (slip speed ~1 mm/s at the ring,
// Re ~ 0.03), staggered, dt = 12.5 ms (b = dt sum beta r^2 / I = 72, measured), 900 steps (the rotor and
// the box's fluid together relax at 1.3 / s, the spin-down's decay in (ii): 11 s is 15 relaxation times,
// steady to e^-15 ~ 3e-7; at 300 steps the balance was 1e-2 from it). Per step,
// with the fluid's torque recomputed by the test from the fields the run produced (model_force at each
// grain's own velocity w n x r_i, its lever arm from the centre, Di Felice's beta at the grain's
// porosity): I (1 + b)(w^{n+1} - w^n) = dt (T + T_F) to 1e-9 of dt T (an algebraic identity of the scheme:
// the held torque, the implicit factor, the lever arms and the grains' velocities; round-off and the
// fluid's iteration tolerance 1e-8 set the bound), and the stepper's report (fixed_fluid_torque, about
// the centre) is T_F to 1e-9. The terminal state is periodic, not steady: the ring's grains pass through
// the mesh's elements, so their porosity and beta change (b 41-74) with the ring's angle, and w swings by
// 0.5% with a period of 100 steps (7 grain spacings). Over its last two periods (200 steps) the drag at
// the grains' end-of-step velocities w^{n+1} n x r_i (T_F - sum beta r^2 dw) balances the torque on
// average, |<T + T_drag>| < 1e-3 T (what the set's angular momentum gains over the window, I (w_900 -
// w_700), is ~1e-5 of T times the window), and w stays within 2% of its mean. The 2D fluid co-rotates (Stokes' paradox:
// a disk's own disturbance is O(1) of its slip), so no clear-fluid limit is asserted: the terminal w is printed against
// T / sum beta r^2.
TEST(RotatingSetInAFluid, RotorSpunByATorqueReachesItsDragBalance) {
  const double torque = 1e-6;
  Rotor rotor(torque);
  const mesh::PointLocator<2> locator(rotor.m);
  CoupledParameters cp;
  cp.drag = DragLaw::di_felice;
  CoupledStepper<2> stepper(rotor.grains, rotor.fluid, rotor.m, cp);
  const double inertia = rotor.inertia(), dt = 0.0125;
  EXPECT_NEAR(rotor.grains.fixed_set_inertia(0) / inertia, 1.0, 1e-12);
  double worst = 0.0, b_first = 0.0, mean_balance = 0.0, worst_report = 0.0;
  double b_low = 1e300, b_high = 0.0, w_low = 1e300, w_high = 0.0;
  std::vector<Vec<2>> x(n_ring), v(n_ring);
  for (int s = 0; s < 900; ++s) {
    for (int q = 0; q < n_ring; ++q) {
      x[std::size_t(q)] = rotor.grains.particle_position(q);
      v[std::size_t(q)] = rotor.grains.particle_velocity(q);
    }
    const double w_old = rotor.grains.fixed_set_angular_velocity(0);
    const std::vector<double> u_old = rotor.fluid.velocity();
    const auto report = stepper.step(dt);
    ASSERT_EQ(report.n_outside_mesh, 0);
    ASSERT_EQ(report.n_resolved, 0);
    const Seen seen = seen_torque(rotor, locator, u_old, x, v);
    const double b = dt * seen.stiffness / inertia;
    if (s == 0) b_first = b;
    const double dw = rotor.grains.fixed_set_angular_velocity(0) - w_old;
    worst = std::max(worst, std::abs(inertia * (1 + b) * dw - dt * (torque + seen.torque)) / (dt * torque));
    worst_report = std::max(worst_report, std::abs(stepper.fixed_fluid_torque()[0][0] - seen.torque) / torque);
    if (s >= 700) {  // the drag at the end-of-step velocities w^{n+1} n x r_i: T_F - sum beta r^2 dw
      mean_balance += (torque + seen.torque - seen.stiffness * dw) / torque / 200.0;
      b_low = std::min(b_low, b);
      b_high = std::max(b_high, b);
      w_low = std::min(w_low, w_old + dw);
      w_high = std::max(w_high, w_old + dw);
    }
  }
  const double w = rotor.grains.fixed_set_angular_velocity(0);
  double clear = 0.0;  // sum beta r^2 in clear fluid at the ring's slip w R0, for scale
  clear = n_ring * exchange_coefficient(DragLaw::di_felice, 2 * r, 1.0, w * R0, rho_f, mu) * 1.5 / (2 * r) * R0 * R0;
  std::printf(
      "[rotor] b = %.2f (%.1f-%.1f over the last 200 steps); worst |I (1 + b) dw - dt (T + T_F)| / (dt T) = "
      "%.1e, report %.1e; terminal w = %.4f rad/s (%.4f-%.4f; T / sum beta r^2 in clear fluid: %.4f), mean "
      "balance (T + T_drag) / T = %.1e\n",
      b_first, b_low, b_high, worst, worst_report, w, w_low, w_high, torque / clear, mean_balance);
  EXPECT_GT(b_first, 5.0);
  EXPECT_LT(worst, 1e-9);
  EXPECT_LT(worst_report, 1e-9);
  EXPECT_LT(std::abs(mean_balance), 1e-3);
  EXPECT_LT((w_high - w_low) / w, 0.02);
  EXPECT_GT(w, torque / clear);  // the co-rotating fluid: less slip for the same drag
}

// The P1 interpolants at x of a velocity field u and a porosity field eps, and the P1 gradient of p in x's
// element (the fields of model_force, from any state).
struct AtPoint {
  Vec<2> u = Vec<2>::Zero(), grad_p = Vec<2>::Zero();
  double eps = 0.0;
};
AtPoint at_point(const mesh::Mesh<2>& m, const mesh::PointLocator<2>& locator, const std::vector<double>& u,
                 const std::vector<double>& eps, const std::vector<double>& p, const Vec<2>& x) {
  const auto where = locator.locate(x);
  EXPECT_GE(where.element, 0);
  const auto& s = m.simplices()[std::size_t(where.element)];
  AtPoint out;
  for (int k = 0; k < 3; ++k) {
    const auto i = std::size_t(s[std::size_t(k)]);
    out.u += where.barycentric[std::size_t(k)] * Vec<2>(u[2 * i], u[2 * i + 1]);
    out.eps += where.barycentric[std::size_t(k)] * eps[i];
  }
  out.eps = std::min(out.eps, 1.0);
  Eigen::Matrix2d jacobian;
  const Vec<2> x0 = m.nodes()[std::size_t(s[0])];
  jacobian.col(0) = m.nodes()[std::size_t(s[1])] - x0;
  jacobian.col(1) = m.nodes()[std::size_t(s[2])] - x0;
  const Vec<2> dp(p[std::size_t(s[1])] - p[std::size_t(s[0])], p[std::size_t(s[2])] - p[std::size_t(s[0])]);
  out.grad_p = jacobian.transpose().inverse() * dp;
  return out;
}
double beta_2d(double eps, double slip) {
  return exchange_coefficient(DragLaw::di_felice, 2 * r, eps, slip, rho_f, mu) * 1.5 / (2 * r);
}

// (i b) The corrector's identity (session 17's open item): the rotor of (i) under T, predictor-corrector,
// dt = 12.5 ms, 60 steps. The test rebuilds the scheme's held torque from the fields (the fluid's u^n, p^n
// and the porosity at x^n before the step, stepper.update_porosity(); u^(n+1), p^(n+1) and the porosity at
// the predicted x* after it): (P) the predictor's T^n = sum r_q x F_q^n, F_q^n = -V grad p^n + beta^n (u^n -
// v^n) at x^n, beta^n at the slip |u^n - v^n|, b^n = dt sum beta^n |r|^2 / I, so w* = w^n + dt (T + T^n) /
// (I (1 + b^n)) and, over the predictor's N sub-steps (its report), x* = c + R(h sum_k w_k)(x^n - c), w_k =
// w^n + (k / N)(w* - w^n), v* = w* n x (x* - c); (C) the corrector's mean force F_q = (F_p^n(x^n) +
// F_p^(n+1)(x*)) / 2 + beta_q ((u^n(x^n) + u^(n+1)(x*)) / 2 - v^n), beta_q at the mid-step slip |u^n(x*) -
// (v^n + v*) / 2| and the porosity at x*, the torque's lever arms the mean of x^n - c and x* - c (session 20:
// x^n's alone made the corrector first order in the angle, test_wheel_gradient.cpp), b's from x^n. Per step I (1 + b / 2)(w^(n+1) - w^n) = dt (T +
// T_F) with theta = 1/2, to 1e-9 of dt T (round-off and the fluid's tolerance, as in (i)); b = 72. Measured
// 6.8e-15. Breaking it: theta = 1 for the corrector's rotation factor (hold_driven_sets): 0.61 (fails); the
// test's own corrector fields at x^n instead of x*: 5.6e-2 (the identity sees the predicted positions).
// (update_porosity before each step sets the porosity the predictor computes anyway, at x^n, for the test.)
TEST(RotatingSetInAFluid, RotorSatisfiesTheCorrectorsIdentity) {
  const double torque = 1e-6;
  Rotor rotor(torque);
  const mesh::PointLocator<2> locator(rotor.m);
  CoupledParameters cp;
  cp.drag = DragLaw::di_felice;
  cp.scheme = CouplingScheme::predictor_corrector;
  CoupledStepper<2> stepper(rotor.grains, rotor.fluid, rotor.m, cp);
  const double inertia = rotor.inertia(), dt = 0.0125;
  const Vec<2> c(0.5 * L, 0.5 * L);
  double worst = 0.0, b_first = 0.0;
  std::vector<Vec<2>> x(n_ring), v(n_ring);
  for (int s = 0; s < 60; ++s) {
    stepper.update_porosity();
    for (int q = 0; q < n_ring; ++q) {
      x[std::size_t(q)] = rotor.grains.particle_position(q);
      v[std::size_t(q)] = rotor.grains.particle_velocity(q);
    }
    const double w_old = rotor.grains.fixed_set_angular_velocity(0);
    const std::vector<double> u_old = rotor.fluid.velocity(), p_old = rotor.fluid.pressure(), eps_old = rotor.fluid.porosity();
    const auto report = stepper.step(dt);
    ASSERT_EQ(report.grains_predictor.n_halvings, 0);
    // (P) the predictor
    double t_pred = 0.0, s_pred = 0.0;
    std::vector<AtPoint> start(n_ring);
    for (std::size_t q = 0; q < std::size_t(n_ring); ++q) {
      start[q] = at_point(rotor.m, locator, u_old, eps_old, p_old, x[q]);
      const double beta = beta_2d(start[q].eps, (start[q].u - v[q]).norm());
      const Vec<2> f = beta * (start[q].u - v[q]) - std::numbers::pi * r * r * start[q].grad_p;
      t_pred += cross(x[q] - c, f);
      s_pred += beta * (x[q] - c).squaredNorm();
    }
    const double w_star = w_old + dt * (torque + t_pred) / (inertia * (1.0 + dt * s_pred / inertia));
    const int n = report.grains_predictor.n_substeps;
    double turned = 0.0;
    for (int k = 1; k <= n; ++k) turned += dt / n * (w_old + double(k) / n * (w_star - w_old));
    const Eigen::Matrix2d rotation = Eigen::Rotation2Dd(turned).toRotationMatrix();
    // (C) the corrector
    double t_mean = 0.0, s_mean = 0.0;
    for (std::size_t q = 0; q < std::size_t(n_ring); ++q) {
      const Vec<2> x_star = c + rotation * (x[q] - c);
      const Vec<2> v_star = w_star * Vec<2>(-(x_star - c).y(), (x_star - c).x());
      const AtPoint before = at_point(rotor.m, locator, u_old, rotor.fluid.porosity(), p_old, x_star);
      const AtPoint after = at_point(rotor.m, locator, rotor.fluid.velocity(), rotor.fluid.porosity(),
                                     rotor.fluid.pressure(), x_star);
      const double beta = beta_2d(after.eps, (before.u - 0.5 * (v[q] + v_star)).norm());
      const Vec<2> f = -0.5 * std::numbers::pi * r * r * (start[q].grad_p + after.grad_p) +
                       beta * (0.5 * (start[q].u + after.u) - v[q]);
      t_mean += cross(0.5 * ((x[q] - c) + (x_star - c)), f);  // the mean of the start's and the predicted arms
      s_mean += beta * (x[q] - c).squaredNorm();
    }
    const double b = dt * s_mean / inertia;
    if (s == 0) b_first = b;
    const double dw = rotor.grains.fixed_set_angular_velocity(0) - w_old;
    worst = std::max(worst, std::abs(inertia * (1 + 0.5 * b) * dw - dt * (torque + t_mean)) / (dt * torque));
  }
  std::printf("[rotor, corrector] b = %.2f; worst |I (1 + b/2) dw - dt (T + T_F)| / (dt T) = %.1e, w = %.4f rad/s\n",
              b_first, worst, rotor.grains.fixed_set_angular_velocity(0));
  EXPECT_GT(b_first, 5.0);
  EXPECT_LT(worst, 1e-9);
}

// (ii) Spin-down in a still fluid: the rotor started at w0 = 1 rad/s (its grains' angular velocity and
// rigid velocities) in liquid at rest, no torque, dt = 12.5 ms (b = 72), 300 steps: w decays monotonically
// to below 2% of w0 (the rotor drags the fluid along, and both decay at about 1.3 / s, the walls' viscous
// hold on the co-rotating fluid: 300 steps are 5 decay times) and never changes sign (the implicit
// rotational drag: an explicit one multiplies w by 1 - b = -71 per step), and the per-step identity of (i)
// holds to 1e-9 of I w0.
TEST(RotatingSetInAFluid, RotorSpinsDownInAStillFluidWithoutOscillating) {
  const double w0 = 1.0;
  Rotor rotor(0.0, w0);
  const mesh::PointLocator<2> locator(rotor.m);
  CoupledParameters cp;
  cp.drag = DragLaw::di_felice;
  CoupledStepper<2> stepper(rotor.grains, rotor.fluid, rotor.m, cp);
  const double inertia = rotor.inertia(), dt = 0.0125;
  double worst = 0.0, w_prev = w0;
  bool monotone = true;
  std::vector<Vec<2>> x(n_ring), v(n_ring);
  std::printf("[rotor spin-down] w / w0:");
  for (int s = 0; s < 300; ++s) {
    for (int q = 0; q < n_ring; ++q) {
      x[std::size_t(q)] = rotor.grains.particle_position(q);
      v[std::size_t(q)] = rotor.grains.particle_velocity(q);
    }
    const std::vector<double> u_old = rotor.fluid.velocity();
    stepper.step(dt);
    const Seen seen = seen_torque(rotor, locator, u_old, x, v);
    const double w = rotor.grains.fixed_set_angular_velocity(0);
    worst = std::max(worst, std::abs(inertia * (1 + dt * seen.stiffness / inertia) * (w - w_prev) - dt * seen.torque) /
                                (inertia * w0));
    monotone = monotone && w < w_prev && w > 0.0;
    w_prev = w;
    if (s % 30 == 0) std::printf(" %.4f", w / w0);
  }
  std::printf("; end %.2e, worst identity %.1e\n", w_prev / w0, worst);
  EXPECT_TRUE(monotone);
  EXPECT_LT(w_prev / w0, 0.02);
  EXPECT_LT(worst, 1e-9);
}

// (ii b) The lever arms are the grains' own, not their bodies': the rotor of (i) with its disks glued in
// pairs (12 two-disk clusters, add_cluster, each body's centre midway between its disks, 0.05 mm
// inside the ring), spun up by T from rest, staggered, dt = 12.5 ms, 100 steps: the per-step identity
// of (i), I (1 + b) dw = dt (T + T_F), with T_F and b = dt sum beta |r|^2 / I recomputed by the test from
// each disk's position and velocity (its lever arm from the set's centre), to 1e-9 of dt T (round-off
// and the fluid's tolerance, as in (i)); the set's inertia, its clusters' own inertia plus their masses
// at their centres, is the disks' sum m (|r|^2 + r_g^2 / 2) to 1e-12. With the lever arms from the
// bodies' centres in the coupling (torque and b) the identity is off by ~1e-3 (a pair's two disks at
// the body's lever arm r_b: sum beta (r_q . r_b) against sum beta |r_q|^2; measured: fails).
TEST(RotatingSetInAFluid, RotorOfClustersTurnsWithItsGrainsLeverArms) {
  const double torque = 1e-6;
  Rotor rotor(torque, 0.0, false, true);
  ASSERT_EQ(rotor.grains.n_bodies(), std::size_t(n_ring / 2));
  ASSERT_EQ(rotor.grains.n_particles(), std::size_t(n_ring));
  const mesh::PointLocator<2> locator(rotor.m);
  CoupledParameters cp;
  cp.drag = DragLaw::di_felice;
  CoupledStepper<2> stepper(rotor.grains, rotor.fluid, rotor.m, cp);
  const double inertia = rotor.inertia(), dt = 0.0125;
  EXPECT_NEAR(rotor.grains.fixed_set_inertia(0) / inertia, 1.0, 1e-12);
  double worst = 0.0, b_first = 0.0;
  std::vector<Vec<2>> x(n_ring), v(n_ring);
  for (int s = 0; s < 100; ++s) {
    for (int q = 0; q < n_ring; ++q) {
      x[std::size_t(q)] = rotor.grains.particle_position(q);
      v[std::size_t(q)] = rotor.grains.particle_velocity(q);
    }
    const double w_old = rotor.grains.fixed_set_angular_velocity(0);
    const std::vector<double> u_old = rotor.fluid.velocity();
    stepper.step(dt);
    const Seen seen = seen_torque(rotor, locator, u_old, x, v);
    const double b = dt * seen.stiffness / inertia;
    if (s == 0) b_first = b;
    const double dw = rotor.grains.fixed_set_angular_velocity(0) - w_old;
    worst = std::max(worst, std::abs(inertia * (1 + b) * dw - dt * (torque + seen.torque)) / (dt * torque));
  }
  std::printf("[rotor of clusters] b = %.2f; worst |I (1 + b) dw - dt (T + T_F)| / (dt T) = %.1e, w = %.4f rad/s\n",
              b_first, worst, rotor.grains.fixed_set_angular_velocity(0));
  EXPECT_GT(b_first, 5.0);
  EXPECT_LT(worst, 1e-9);
}

namespace {

// A porous plate (16 disks in a row at y = 2 cm across a closed 1 x 3 cm box of liquid, mesh 8 x 24, as
// test_free_sets.cpp's plate but with walls at the sides), under gravity, from the hydrostatic pressure,
// either free along y (the translating set, verified there) or turning about a pivot 1 m to its left at
// its height: there every grain moves along y at w (x_i - x_p), i.e. at the plate's centre velocity to
// within (W/2) / 1 m = 0.5%, a difference odd about the centre.
constexpr double W = 0.01, H = 0.03, y_plate = 0.02;
constexpr double arm = 100.0;

std::vector<double> plate_velocity(bool rotating, CouplingScheme scheme, double dt, int steps, bool added_mass) {
  const auto m = mesh::structured_box<2>(Vec<2>::Zero(), Vec<2>(W, H), {8, 24});
  fluid::Solver<2> fluid(m, water(g));
  close_box(fluid);
  hydrostatic(fluid, m, H);
  grains::GrainSystem<2> grains;
  grains.gravity = Vec<2>(0.0, -g);
  grains.parameters.min_substeps = 64;  // both sets sub-stepped alike (the rule's counts differ: 28-29, 32-40)
  for (int i = 0; i < 16; ++i)
    grains.set_fixed_group(grains.add_grain(Vec<2>((i + 0.5) * W / 16, y_plate), r, rho_s, 0), 0);
  Motion motion;
  if (rotating) {
    motion.free_rotation = true;
    motion.has_pivot = true;
    motion.pivot = Vec<2>(0.5 * W - arm, y_plate);
  } else {
    motion.free[1] = true;
  }
  grains.set_fixed_motion(0, motion);
  CoupledParameters cp;
  cp.drag = DragLaw::di_felice;
  cp.scheme = scheme;
  cp.implicit_pressure = added_mass;
  CoupledStepper<2> stepper(grains, fluid, m, cp);
  std::vector<double> out;
  for (int s = 0; s < steps; ++s) {
    stepper.step(dt);
    out.push_back(rotating ? grains.fixed_set_angular_velocity(0) * arm : grains.fixed_set_velocity(0).y());
  }
  return out;
}

}  // namespace

// (iii) A plate hinged far away moves as the translating set. The plate of plate_velocity sinking from
// rest, dt = 5 ms (b = a = dt sum beta / M ~ 4.6: the implicit factor shapes the transient), 40 steps,
// staggered and predictor-corrector, both sub-stepped alike (min_substeps 64: the sub-step rule gives the
// two sets different counts, 28-29 and 32-40, and with them positions that differ by O(dt dV / n) within
// the step), with the pressure coupling off and on (implicit_pressure: each set's kappa): its centre's velocity
// w x 100 m agrees with the translating set's velocity at every step to 1e-5 of the largest |V|. Sources
// of difference: the lever arms and velocities vary by +-(W/2) / 100 m across the plate, odd about its
// centre, so the sums differ at second order, (W / 2)^2 / (3 arm^2) = 8e-10 (I = M arm^2 (1 + that), the
// weight's and buoyancy's moments at the same lever); and the plate tilts by its travel / arm (1.6e-5
// rad), which is first order where its grains cross an element layer (PCM's weights kink there): at
// arm = 1 m that gave one step of 3.4e-4 (the other steps within 1.2e-5, the second-order estimate 8e-6
// times 1.5), so 3.4e-6 at 100 m, within the bound. The translating set's motion is itself verified
// against the drag balance (FreeSetInAFluid.*); this checks that the rotating set's hold (the torque, the
// lever arms from the pivot, the implicit rotational factor, the weight's and the pressure force's
// moments about the pivot, both schemes) is its rotational form, and with the pressure coupling on that
// the rotating set's kappa (driven_set_pressure_coupling: V_g theta dt sum V_q |r_q,perp|^2 / (I (1 +
// theta b))) is the translating set's V_g V_set theta dt / (M (1 + theta a)) far from the pivot. Measured
// 2.9e-9 (staggered), 2.3e-9 (corrector) both ways; without the rotating set's kappa (before the
// session 17 review: none) 7.2e-4 and 6.7e-4 with the pressure coupling on (fails).
TEST(RotatingSetInAFluid, PlateHingedFarAwayMovesAsTheTranslatingSet) {
  for (const auto scheme : {CouplingScheme::staggered, CouplingScheme::predictor_corrector}) {
    for (const bool added_mass : {false, true}) {
      const auto translating = plate_velocity(false, scheme, 5e-3, 40, added_mass);
      const auto rotating = plate_velocity(true, scheme, 5e-3, 40, added_mass);
      double largest = 0.0, worst = 0.0;
      for (double v : translating) largest = std::max(largest, std::abs(v));
      for (std::size_t k = 0; k < translating.size(); ++k)
        worst = std::max(worst, std::abs(rotating[k] - translating[k]) / largest);
      std::printf(
          "[far hinge, %s, implicit_pressure %d] V at the end %.6e m/s (translating %.6e), worst difference "
          "/ max |V| = %.1e\n",
          std::string(coupling_scheme_name(scheme)).c_str(), int(added_mass), rotating.back(), translating.back(),
          worst);
      EXPECT_LT(translating.back(), 0.0);
      EXPECT_LT(worst, 1e-5) << coupling_scheme_name(scheme) << " implicit_pressure " << added_mass;
    }
  }
}

// (iv) A hinged porous flap settles where the torque balances its buoyant weight's moment. A row of 8
// disks (spacing 0.4 mm, from 0.4 to 3.2 mm from a pivot at (3, 5) mm in a closed 1 x 1 cm box of liquid,
// mesh 16 x 16, from the hydrostatic pressure), horizontal at the start, under a torque T = (1/2) W' l
// (W' = (rho_s - rho_f) V g its buoyant weight, l = 1.8 mm the lever of its centre of mass): at rest
// the fluid's moment about the pivot is the buoyancy's, rho_f V g l cos(phi) (the hydrostatic pressure
// force, exact for the P1 pressure), so it settles at cos(phi) = T / (W' l), phi = -60 deg (with the full
// weight's moment, without the fluid's torque in its motion, at cos(phi) = 0.3, -72.5 deg). dt = 10 ms, 250 steps
// (it overshoots to -66 deg at 0.5 s and is within 0.01 deg from 1.75 s on): the angle within 1e-3 rad of
// -pi/3, its angular velocity
// below 1e-3 rad/s, and the reported fluid torque about the pivot the buoyancy's moment at the flap's
// angle to 1e-3 (its drag then vanishing).
TEST(RotatingSetInAFluid, HingedFlapSettlesWhereTheTorqueBalancesItsBuoyantWeight) {
  const double B = 0.01;
  const auto m = mesh::structured_box<2>(Vec<2>::Zero(), Vec<2>(B, B), {16, 16});
  fluid::Solver<2> fluid(m, water(g));
  close_box(fluid);
  hydrostatic(fluid, m, B);
  grains::GrainSystem<2> grains;
  grains.gravity = Vec<2>(0.0, -g);
  const Vec<2> pivot(0.003, 0.005);
  for (int i = 0; i < 8; ++i)
    grains.set_fixed_group(grains.add_grain(pivot + Vec<2>(4e-4 * (i + 1), 0.0), r, rho_s, 0), 0);
  const double volume = 8 * std::numbers::pi * r * r, lever = 1.8e-3;
  const double buoyant = (rho_s - rho_f) * volume * g, torque = 0.5 * buoyant * lever;
  Motion motion;
  motion.free_rotation = true;
  motion.has_pivot = true;
  motion.pivot = pivot;
  motion.torque = torque;
  grains.set_fixed_motion(0, motion);
  CoupledParameters cp;
  cp.drag = DragLaw::di_felice;
  CoupledStepper<2> stepper(grains, fluid, m, cp);
  std::printf("[hinged flap] angle / deg:");
  for (int s = 0; s < 250; ++s) {
    stepper.step(0.01);
    if (s % 25 == 0) std::printf(" %.2f", grains.fixed_set_angle(0) * 180 / std::numbers::pi);
  }
  const double phi = grains.fixed_set_angle(0), w = grains.fixed_set_angular_velocity(0);
  const double moment = rho_f * volume * g * lever * std::cos(phi);
  const double reported = stepper.fixed_fluid_torque()[0][0];
  std::printf("; end %.4f deg (expected -60), w = %.1e rad/s, fluid torque / buoyancy's moment %.6f\n",
              phi * 180 / std::numbers::pi, w, reported / moment);
  EXPECT_NEAR(phi, -std::numbers::pi / 3, 1e-3);
  EXPECT_LT(std::abs(w), 1e-3);
  EXPECT_NEAR(reported / moment, 1.0, 1e-3);
}

// (iv b) Held by a contact: the flap of (iv), torque 0, resting at its tip on a free disk that stands on
// a wall (a fixed body makes no contact with a wall), in liquid at rest from its hydrostatic pressure,
// dt = 20 ms (b = dt sum beta |r|^2 / I = 40, measured: the drag much stiffer than one step), 60 steps: the wall
// carries the free disk's buoyant weight plus the contact's share of the flap's, W'_flap l / r_tip (the
// moment of its buoyant weight about the pivot over the tip's lever, 3.2 mm), to 1e-6. The contacts
// see the set's implicit rotational drag, 1 / (I (1 + b)) (GrainSystem::driven_inverse_inertia): with
// the plain 1 / I the contact would carry about 1 / (1 + b) of the moment, the drag at rest the rest
// (the translation's FreeSetInAFluid.LoadHoldsThePlateAtRestAndAFloorCarriesItsBuoyantWeight); measured with it
// 1.000000000 (printed to 9 digits), with the plain 1 / I 0.2016 (= (1 + 4.5 / (1 + b)) / 5.5: fails).
TEST(RotatingSetInAFluid, HingedFlapRestingOnAGrainPutsItsBuoyantWeightsMomentOnTheContact) {
  const double B = 0.01;
  const auto m = mesh::structured_box<2>(Vec<2>::Zero(), Vec<2>(B, B), {16, 16});
  fluid::Solver<2> fluid(m, water(g));
  close_box(fluid);
  hydrostatic(fluid, m, B);
  grains::GrainSystem<2> grains;
  grains.gravity = Vec<2>(0.0, -g);
  const Vec<2> pivot(0.003, 0.005);
  for (int i = 0; i < 8; ++i)
    grains.set_fixed_group(grains.add_grain(pivot + Vec<2>(4e-4 * (i + 1), 0.0), r, rho_s, 0), 0);
  const double tip = 8 * 4e-4;
  grains.add_grain(pivot + Vec<2>(tip, -2 * r), r, rho_s, 0);
  const int floor = grains.boundaries.add_tag("floor");
  grains.boundaries.add_mesh({Vec<2>(0.001, pivot.y() - 3 * r), Vec<2>(0.009, pivot.y() - 3 * r)}, {{0, 1}}, {floor});
  Motion motion;
  motion.free_rotation = true;
  motion.has_pivot = true;
  motion.pivot = pivot;
  grains.set_fixed_motion(0, motion);
  CoupledParameters cp;
  cp.drag = DragLaw::di_felice;
  CoupledStepper<2> stepper(grains, fluid, m, cp);
  double b = 0.0;
  for (int s = 0; s < 60; ++s) b = stepper.step(0.02).max_implicit_factor;
  const double disk = (rho_s - rho_f) * std::numbers::pi * r * r * g, lever = 1.8e-3;
  const double expected = disk + 8 * disk * lever / tip;
  const double wall = -grains.boundaries.tag_force[std::size_t(floor)].y();
  std::printf("[hinged flap on a grain] b = %.1f, wall force / expected = %.9f, angle %.1e rad, w %.1e rad/s\n", b,
              wall / expected, grains.fixed_set_angle(0), grains.fixed_set_angular_velocity(0));
  EXPECT_GT(b, 5.0);
  EXPECT_NEAR(wall / expected, 1.0, 1e-6);
}

namespace {

// The light hinged flap of (iv c) and (iv d): examples/hinged-flap-2d's 14 beads (d = 1 mm, spacing 1.01 mm, the
// first at (3, 45) mm) of rho_s = 50 kg/m^3, under gravity, free to turn about the hinge at (2, 45) mm (fixed set 0,
// torque 0), in a closed box of water (mu = 1e-3) 2 cm wide and `height` tall, `rows` x 5 cells, at rest at its
// hydrostatic pressure.
struct LightFlap {
  mesh::Mesh<2> m;
  fluid::Solver<2> fluid;
  grains::GrainSystem<2> grains;
  LightFlap(double height, int rows, double rho_s = 50.0)
      : m(mesh::structured_box<2>(Vec<2>::Zero(), Vec<2>(0.02, height), {5, rows})), fluid(m, flap_water()) {
    close_box(fluid);
    hydrostatic(fluid, m, height);
    grains.gravity = Vec<2>(0.0, -g);
    for (int i = 0; i < 14; ++i)
      grains.set_fixed_group(grains.add_grain(Vec<2>(0.003 + 1.01e-3 * i, 0.045), 5e-4, rho_s, 0), 0);
    Motion motion;
    motion.free_rotation = true;
    motion.has_pivot = true;
    motion.pivot = Vec<2>(0.002, 0.045);
    grains.set_fixed_motion(0, motion);
  }
  static fluid::Parameters<2> flap_water() {
    fluid::Parameters<2> fp = water(g);
    fp.viscosity = 1e-3;
    return fp;
  }
};

}  // namespace

// (iv c) A light hinged flap rises without a step-to-step zig-zag: examples/hinged-flap-2d's flap (14 beads,
// d = 1 mm, spacing 1.01 mm, hinged 1 mm left of the first at (2, 45) mm in a closed 2 x 6 cm box of
// water, mu = 1e-3, a structured mesh of h = 4 mm) made of beads of rho_s = 50 kg/m^3 (rho_s / rho_f =
// 0.05), torque 0, from rest at the hydrostatic pressure, dt = 2 ms, 60 steps: it turns up under its
// buoyancy's moment (w > 0), and after its first 10 steps its angular velocity changes smoothly,
// |w_(n+1) - 2 w_n + w_(n-1)| < 5% of max |w| at every step (the first step, the same with and without
// kappa, turns it at the buoyancy's moment without the fluid's inertia, 19.7 rad/s; the later ones
// settle near 8 rad/s). The pressure force's moment reaches the rotation one step late, an explicit
// added inertia of order rho_f V |r|^2 against the set's rho_s V |r|^2, 20 times smaller here: without
// the rotating set's kappa (driven_set_pressure_coupling; implicit_pressure off, so none for any grain) w
// alternates from step to step for the whole run (19.7, 1.3, 18.2, 2.4, 16.0, ... rad/s), as a light
// translating set's velocity did before its kappa. Measured: 1.6e-2 with kappa, 0.74 without (checked
// here too: the bound fails).
TEST(RotatingSetInAFluid, LightHingedFlapRisesWithoutZigZag) {
  for (const bool kappa : {true, false}) {
    LightFlap flap(0.06, 15);
    CoupledParameters cp;
    cp.drag = DragLaw::di_felice;
    cp.implicit_pressure = kappa;
    // the pressure coupling's kappa alone: with the default auto drag linearisation the drag's tangent damps this
    // light flap's zig-zag without kappa too (worst 8.9e-3), so the drag is held at Picard's lag here
    cp.drag_linearisation = DragLinearisation::picard;
    CoupledStepper<2> stepper(flap.grains, flap.fluid, flap.m, cp);
    std::vector<double> w;
    for (int s = 0; s < 60; ++s) {
      stepper.step(0.002);
      w.push_back(flap.grains.fixed_set_angular_velocity(0));
    }
    double largest = 0.0, worst = 0.0;
    for (double x : w) largest = std::max(largest, std::abs(x));
    for (std::size_t k = 10; k + 1 < w.size(); ++k)
      worst = std::max(worst, std::abs(w[k + 1] - 2 * w[k] + w[k - 1]) / largest);
    std::printf("[light hinged flap, kappa %d] w:", int(kappa));
    for (std::size_t k = 0; k < 8; ++k) std::printf(" %.3f", w[k]);
    std::printf(" ... %.3f rad/s; worst |second difference| / max |w| after step 10: %.1e\n", w.back(), worst);
    EXPECT_GT(w.back(), 0.0) << kappa;
    if (kappa) {
      EXPECT_LT(worst, 0.05);
    } else {
      EXPECT_GT(worst, 0.05);  // the zig-zag the rotating set's kappa removes
    }
  }
}

// (iv d) What kicks a light flap's remaining wobble (session 20; docs/coupling.md, "The ±5 % wobble of very light
// sets, measured"): the flap of (iv c) at rho_s = 50 kg/m^3 (rho_s / rho_f = 0.05), 150 steps of 2 ms, from rest.
// With PCM a grain whose centre crosses an element face sees a kink in its porosity, solid flux and P1 fluid
// velocity, which kicks w (here 0.5 crossings per step), and the drag's Picard lag then rings it; OCM's overlap
// shares vary smoothly across faces. Metric: the largest alternation |w_(n+1) - 2 w_n + w_(n-1)| / (4 |w_n|) after
// the first 10 steps (a pure +-A alternation gives A). Asserted: below 0.5 % with OCM and above 1 % with PCM (the
// kicks, which this test tells apart).
// The box is 8 cm tall (20 cells, h = 4 mm as in (iv c), the same mesh about the flap), not 6 cm: in 0.3 s the flap
// turns to 88 degrees, and in the 6 cm box its tip came to 0.4 mm below the top (shifted 1 mm up it left the
// fluid's mesh and OCM's metric jumped to 13.6 %; the top also raised PCM's to 1.94 %). The metric no longer
// depends on the top once the flap stays 2 elements clear of it (measured: a gap of 4.4 mm gives PCM 1.17 %; 8.4,
// 12.4, 20.4 and 40.4 mm give 1.44-1.47 % and OCM 0.133-0.137 %), so that is asserted as the premise (here 20.4
// mm). Measured 1.44 % (PCM), 0.14 % (OCM); under dt 1.8-2.2 ms, rho_s 40-60 kg/m^3 and the flap shifted -2 to +2
// mm, PCM 1.23-1.66 % and OCM 0.09-0.23 % (session 20, L3). At rho_s = 20 kg/m^3 2.26 % and 1.32 %.
TEST(RotatingSetInAFluid, LightHingedFlapsWobbleIsPcmsKinkAtElementFaces) {
  double wobble[2] = {0.0, 0.0};
  for (const bool ocm : {false, true}) {
    const double height = 0.08, h = 0.004;  // the box's top, the mesh size
    LightFlap flap(height, 20);
    CoupledParameters cp;
    cp.drag = DragLaw::di_felice;
    cp.porosity = ocm ? PorosityMethod::overlap : PorosityMethod::centroid;
    cp.drag_linearisation = DragLinearisation::picard;  // the figures above are Picard's (the default until session 23)
    CoupledStepper<2> stepper(flap.grains, flap.fluid, flap.m, cp);
    std::vector<double> w;
    double highest = 0.0;  // the flap's highest point over the run
    for (int s = 0; s < 150; ++s) {
      stepper.step(0.002);
      w.push_back(flap.grains.fixed_set_angular_velocity(0));
      for (int q = 0; q < 14; ++q) highest = std::max(highest, flap.grains.particle_position(q).y() + 5e-4);
    }
    EXPECT_GT(height - highest, 2 * h) << ocm;  // the premise: the top does not count (test comment)
    double largest = 0.0;
    for (double x : w) largest = std::max(largest, std::abs(x));
    for (std::size_t k = 10; k + 1 < w.size(); ++k)
      if (std::abs(w[k]) > 0.05 * largest)
        wobble[ocm] = std::max(wobble[ocm], std::abs(w[k + 1] - 2 * w[k] + w[k - 1]) / (4 * std::abs(w[k])));
    std::printf(
        "[light hinged flap, %s] largest alternation after step 10: %.2f %% of w; w at 0.3 s %.3f rad/s, angle %.3f "
        "rad; the flap's top %.1f mm below the box's\n",
        ocm ? "OCM" : "PCM", 100 * wobble[ocm], w.back(), flap.grains.fixed_set_angle(0), 1e3 * (height - highest));
    EXPECT_GT(w.back(), 0.0) << ocm;
  }
  EXPECT_LT(wobble[1], 5e-3);
  EXPECT_GT(wobble[0], 1e-2);
}

// (iv e) The ring of (iv d) is the drag's Picard lag, and the Newton linearisation removes it
// (CoupledParameters::drag_linearisation; coupled_stepper.hpp, "Drag linearisation"; docs/coupling.md, "The drag's
// slip dependence: Picard or Newton"). The flap of (iv d) in the same 8 cm box, with OCM (its shares vary
// smoothly across element faces: no kicks, the ring alone is left, session 20's table) at rho_s = 20 kg/m^3
// (rho_s / rho_f = 0.02; the set's b = dt sum beta r^2 / I is 3-15, session 20), 150 steps from rest. Picard maps the
// slip to the balance of beta(s^n), a fixed-point map of gain -k b / (1 + b) (k = d ln beta / d ln s ~ 0.5 for Di
// Felice at these Re ~ 30-100), and w rings after the first steps (session 20: 1.3 %, the factor -0.65 per
// step); Newton takes beta (1 + k) implicit, whose map has the gain 1 / (1 + (1 + k) b) > 0. Metric: (iv d)'s
// largest alternation |w_(n+1) - 2 w_n + w_(n-1)| / (4 |w_n|) after step 10, and the number of sign changes of
// the second difference over steps 10-60 where it exceeds 1e-3 |w| (a ring changes it every step). Asserted
// (bounds from the measured values): Picard's alternation above 0.8 % (the ring this test must see), Newton's
// below 0.3 %, the same premise as (iv d) (the flap clear of the top) and the angles at 0.3 s within 2 %. Measured:
// Picard 1.32 % (ring factor -0.73, 6 sign changes), Newton 0.13 % (+0.86: no ring, 0), angles 1.5380 and 1.5400 rad;
// also printed (docs/coupling.md): at 4 ms 2.86 % against 0.20 %, at 1 ms 0.05 % and 0.04 %; PCM (its kicks stay) at
// rho_s 20 2.26 % against 1.28 %, at 50 1.44 % against 0.94 %.
namespace {

struct FlapRing {
  double alternation = 0.0, factor = 0.0, w_end = 0.0, angle_end = 0.0, highest = 0.0;
  int sign_changes = 0;
  int newton_steps = 0;  // steps with a grain on Newton's tangent (CoupledReport::n_newton_drag > 0)
  std::vector<double> w;
};

FlapRing light_flap_ring(bool newton, bool ocm, double rho_s, double dt = 0.002, int steps = 150,
                         bool automatic = false) {
  LightFlap flap(0.08, 20, rho_s);
  CoupledParameters cp;
  cp.drag = DragLaw::di_felice;
  cp.porosity = ocm ? PorosityMethod::overlap : PorosityMethod::centroid;
  cp.drag_linearisation = automatic ? DragLinearisation::automatic
                          : newton  ? DragLinearisation::newton
                                    : DragLinearisation::picard;
  CoupledStepper<2> stepper(flap.grains, flap.fluid, flap.m, cp);
  FlapRing r;
  for (int s = 0; s < steps; ++s) {
    r.newton_steps += stepper.step(dt).n_newton_drag > 0 ? 1 : 0;
    r.w.push_back(flap.grains.fixed_set_angular_velocity(0));
    for (int q = 0; q < 14; ++q) r.highest = std::max(r.highest, flap.grains.particle_position(q).y() + 5e-4);
  }
  const auto& w = r.w;
  double largest = 0.0;
  for (double x : w) largest = std::max(largest, std::abs(x));
  const auto first = std::max<std::size_t>(10, static_cast<std::size_t>(0.02 / dt + 0.5));  // as (iv d) at 2 ms
  std::vector<double> second;
  for (std::size_t k = first; k + 1 < w.size(); ++k) {
    second.push_back(w[k + 1] - 2 * w[k] + w[k - 1]);
    if (std::abs(w[k]) > 0.05 * largest)
      r.alternation = std::max(r.alternation, std::abs(second.back()) / (4 * std::abs(w[k])));
  }
  double big = 0.0;
  for (double x : second) big = std::max(big, std::abs(x));
  double sum = 0.0;
  int n = 0;
  for (std::size_t k = 0; k + 1 < second.size(); ++k) {
    if (std::abs(second[k]) > 0.3 * big) {
      sum += second[k + 1] / second[k];
      ++n;
    }
    if (k < 50 && std::abs(second[k]) > 1e-3 * std::abs(w[k + first]) &&
        std::abs(second[k + 1]) > 1e-3 * std::abs(w[k + first + 1]) && second[k] * second[k + 1] < 0.0)
      ++r.sign_changes;
  }
  r.factor = n > 0 ? sum / n : 0.0;
  r.w_end = w.back();
  r.angle_end = flap.grains.fixed_set_angle(0);
  return r;
}

}  // namespace

TEST(RotatingSetInAFluid, NewtonDragRemovesTheLightFlapsRing) {
  const FlapRing picard = light_flap_ring(false, true, 20.0), newton = light_flap_ring(true, true, 20.0);
  for (const auto* r : {&picard, &newton}) {
    std::printf(
        "[light flap ring, OCM, rho_s 20, %s] alternation %.2f %%, ring factor %.2f, sign changes %d of 50, w "
        "at 0.3 s %.4f rad/s, top %.1f mm below the box's\n  w:",
        r == &picard ? "picard" : "newton", 100 * r->alternation, r->factor, r->sign_changes, r->w_end,
        1e3 * (0.08 - r->highest));
    for (std::size_t k = 0; k < 24; ++k) std::printf(" %.3f", r->w[k]);
    std::printf("\n");
    EXPECT_GT(0.08 - r->highest, 2 * 0.004);  // the premise of (iv d)
  }
  EXPECT_GT(picard.alternation, 8e-3);
  EXPECT_LT(newton.alternation, 3e-3);
  EXPECT_NEAR(newton.angle_end / picard.angle_end, 1.0, 0.02);
  std::printf("[light flap ring] angle at 0.3 s: picard %.5f, newton %.5f rad\n", picard.angle_end, newton.angle_end);
  for (const double rho_s : {20.0, 50.0}) {
    const FlapRing p = light_flap_ring(false, false, rho_s), n = light_flap_ring(true, false, rho_s);
    std::printf(
        "[light flap ring, PCM, rho_s %.0f] alternation picard %.2f %% (factor %.2f, %d sign changes), newton "
        "%.2f %% (factor %.2f, %d)\n",
        rho_s, 100 * p.alternation, p.factor, p.sign_changes, 100 * n.alternation, n.factor, n.sign_changes);
  }
  for (const double dt : {0.001, 0.004}) {
    const FlapRing p = light_flap_ring(false, true, 20.0, dt, int(0.3 / dt + 0.5)),
                   n = light_flap_ring(true, true, 20.0, dt, int(0.3 / dt + 0.5));
    std::printf(
        "[light flap ring, OCM, rho_s 20, dt %g] alternation picard %.2f %% (factor %.2f, %d), newton %.2f %% "
        "(factor %.2f, %d)\n",
        dt, 100 * p.alternation, p.factor, p.sign_changes, 100 * n.alternation, n.factor, n.sign_changes);
  }
}

// (iv f) drag_linearisation = automatic (coupled_stepper.hpp, "Drag linearisation"): the rotating set's mode (t_q =
// n x r_q about the pivot, I its moment of inertia) gives the tangent's weight theta for all its grains. The light
// flap of (iv e) (OCM, 2 ms, rho_s / rho_f = 0.02), whose Picard step rings, takes the tangent (theta > 0) at 140
// steps of 150 or more and loses the ring as newton does (alternation below 0.3 %, Picard's 1.32 %; measured 0.13 %,
// as Newton's, 143 steps; a hard switch to Newton where Picard rings, tried first, left 0.45 % from the switches'
// kicks); a heavy flap (rho_s = 2500 kg/m^3, b 125 times smaller) stays picard bit for bit, 40 steps. Fails with the
// weight 0 (the light flap's alternation) or 1 for every set (the heavy flap's path differs).
TEST(RotatingSetInAFluid, AutomaticDragTakesNewtonForTheLightFlapOnly) {
  const FlapRing newton = light_flap_ring(true, true, 20.0),
                 automatic = light_flap_ring(false, true, 20.0, 0.002, 150, true);
  std::printf(
      "[light flap, auto] alternation %.2f %% (newton's %.2f %%), ring factor %.2f, %d sign changes, Newton in %d of "
      "150 steps, bit for bit newton's: %s\n",
      100 * automatic.alternation, 100 * newton.alternation, automatic.factor, automatic.sign_changes,
      automatic.newton_steps, automatic.w == newton.w ? "yes" : "no");
  EXPECT_LT(automatic.alternation, 3e-3);
  EXPECT_GE(automatic.newton_steps, 140);
  const FlapRing heavy_picard = light_flap_ring(false, true, 2500.0, 0.002, 40),
                 heavy = light_flap_ring(false, true, 2500.0, 0.002, 40, true);
  std::printf("[heavy flap, auto] Newton in %d of 40 steps, w at the end %.5f rad/s (picard %.5f)\n",
              heavy.newton_steps, heavy.w_end, heavy_picard.w_end);
  EXPECT_EQ(heavy.newton_steps, 0);
  EXPECT_EQ(heavy.w, heavy_picard.w);
}

// (v) The angular momentum exchange (CoupledParameters::exact_momentum, staggered). The set received
// I dw = dt (T + T_F) - b I dw (the held torque and its implicit part; (i) checks I (1 + b) dw = dt (T +
// T_F)); the fluid received -dt T_F through the drag and pressure forces it assembled (the reaction of the
// same per-grain forces, exact per step: Momentum.*, and their moment about c is the grains' for PCM's P1
// shares, which reproduce x), and must receive the rest, b I dw, from the set's rotational backward Euler
// (give_backward_euler_impulse: dt beta_q dw n x r_q at grain q's node shares). That kick is measured as
// the difference between the same step taken with and without exact_momentum from one state (the kick
// comes after the solve): its moment about the centre, sum_i (x_i - c) x m_i du_i with the fluid's node
// masses, equals b I dw per step to 1e-9 of it, over 10 steps of the rotor spun up by its torque (dt =
// 12.5 ms, b = 72), so fluid plus set exchange angular momentum exactly: what the set gains the fluid
// loses. Without the rotating set's kick the moment is 0 (fails).
TEST(RotatingSetInAFluid, FluidReceivesExactlyTheReactionOfTheSetsTorque) {
  for (const bool pairs : {false, true}) {  // single disks, and the disks glued in pairs ((ii b): lever arms)
    const double torque = 1e-6, dt = 0.0125;
    Rotor rotor(torque, 0.0, true, pairs);  // Stokes: one linear solve per step, the same in both steps
    CoupledParameters exact, plain;
    exact.drag = plain.drag = DragLaw::di_felice;
    exact.exact_momentum = true;
    CoupledStepper<2> with(rotor.grains, rotor.fluid, rotor.m, exact);
    CoupledStepper<2> without(rotor.grains, rotor.fluid, rotor.m, plain);
    const Vec<2> c(0.5 * L, 0.5 * L);
    double worst = 0.0;
    for (int s = 0; s < 10; ++s) {
      const std::string grains_start = rotor.grains.snapshot();
      const std::vector<double> u0 = rotor.fluid.velocity(), p0 = rotor.fluid.pressure();
      const double w0 = rotor.grains.fixed_set_angular_velocity(0);
      const auto report = without.step(dt);
      const std::vector<double> u_plain = rotor.fluid.velocity();
      rotor.grains.restore(grains_start);
      rotor.fluid.set_state(u0, p0);
      with.step(dt);
      const double dw = rotor.grains.fixed_set_angular_velocity(0) - w0;
      const auto mass = test::node_masses(rotor.m, rotor.fluid.porosity(), rho_f);
      const auto& u = rotor.fluid.velocity();
      double moment = 0.0;
      for (int i = 0; i < rotor.m.n_nodes(); ++i) {
        const auto k = std::size_t(i);
        moment += mass[k] *
                  cross(rotor.m.nodes()[k] - c, Vec<2>(u[2 * k] - u_plain[2 * k], u[2 * k + 1] - u_plain[2 * k + 1]));
      }
      const double expected = report.max_implicit_factor * rotor.grains.fixed_set_inertia(0) * dw;
      worst = std::max(worst, std::abs(moment - expected) / std::abs(expected));
      if (s == 0)
        std::printf("[rotor%s, angular momentum] b = %.2f, ", pairs ? " of clusters" : "", report.max_implicit_factor);
    }
    std::printf("worst |kick's moment - b I dw| / |b I dw| = %.1e\n", worst);
    EXPECT_LT(worst, 1e-9) << (pairs ? "clusters" : "disks");
  }
}

// (vi) Refused: a set both free to translate and to rotate (a wheel, test_wheels.cpp) and a rotating set
// without free axes, each with grains wider than its elements (d = 3 h, OCM), at the first step, naming
// the set.
TEST(RotatingSetInAFluid, FreeAxesWithRotationAndResolvedGrainsAreRefused) {
  for (int which = 0; which < 2; ++which) {
    const auto m = mesh::structured_box<2>(Vec<2>::Zero(), Vec<2>(W, W), {16, 16});
    fluid::Solver<2> fluid(m, water(g));
    close_box(fluid);
    grains::GrainSystem<2> grains;
    const double radius = 1.5 * W / 16;
    for (int k = 0; k < 3; ++k)
      grains.set_fixed_group(grains.add_grain(Vec<2>((0.3 + 0.2 * k) * W, 0.5 * W), radius, rho_s, 0), 0);
    Motion motion;
    motion.free_rotation = true;
    motion.free[1] = which == 0;
    grains.set_fixed_motion(0, motion);
    CoupledParameters cp;
    cp.porosity = PorosityMethod::overlap;
    CoupledStepper<2> stepper(grains, fluid, m, cp);
    std::string what;
    try {
      stepper.step(1e-3);
    } catch (const Error& e) {
      what = e.what();
    }
    ASSERT_FALSE(what.empty()) << "case " << which << " was accepted";
    EXPECT_NE(what.find("fixed group 0"), std::string::npos) << what;
    EXPECT_NE(what.find("unresolved"), std::string::npos) << what;
  }
}

namespace {

// 3D: a porous plate of 4 x 4 glass spheres (d = 1 mm, spacing 2.5 mm) at y = 2 cm across a closed
// 1 x 3 x 1 cm box of liquid (mu = 1e-2, mesh 4 x 12 x 4, h = 2.5 mm >= d: unresolved), under gravity
// along -y from the hydrostatic pressure, either free along y (axis < 0: the translating set) or turning
// freely about a pivot lever_arm away: about the z axis through (W/2 - lever_arm, y, W/2), or about the x
// axis through (W/2, y, W/2 + lever_arm); in both every sphere then moves along +y at w lever_arm to within
// its offset / lever_arm. Returns the plate's velocity along y per step (w lever_arm for a rotating set).
constexpr double W3 = 0.01, H3 = 0.03, r3 = 5e-4;

std::vector<double> plate_velocity_3d(int axis, CouplingScheme scheme, double dt, int steps, double lever_arm = 100.0) {
  const auto m = mesh::structured_box<3>(Vec<3>::Zero(), Vec<3>(W3, H3, W3), {4, 12, 4});
  fluid::Parameters<3> fp;
  fp.density = rho_f;
  fp.viscosity = mu;
  fp.gravity = Vec<3>(0.0, -g, 0.0);
  fluid::Solver<3> fluid(m, fp);
  for (const char* side : {"bottom", "top", "left", "right", "back", "front"}) fluid.set_wall(side);
  std::vector<double> p(static_cast<std::size_t>(m.n_nodes()));
  for (int i = 0; i < m.n_nodes(); ++i) p[std::size_t(i)] = rho_f * g * (H3 - m.nodes()[std::size_t(i)].y());
  fluid.set_state(std::vector<double>(3 * p.size(), 0.0), p);
  grains::GrainSystem<3> grains;
  grains.gravity = Vec<3>(0.0, -g, 0.0);
  grains.parameters.min_substeps = 64;  // all three sets sub-stepped alike
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 4; ++k)
      grains.set_fixed_group(grains.add_grain(Vec<3>((i + 0.5) * W3 / 4, y_plate, (k + 0.5) * W3 / 4), r3, rho_s, 0),
                             0);
  grains::GrainSystem<3>::FixedMotion motion;
  if (axis < 0) {
    motion.free[1] = true;
  } else {
    motion.free_rotation = true;
    motion.has_pivot = true;
    motion.rotation_axis = axis;
    motion.pivot =
        axis == 2 ? Vec<3>(0.5 * W3 - lever_arm, y_plate, 0.5 * W3) : Vec<3>(0.5 * W3, y_plate, 0.5 * W3 + lever_arm);
  }
  grains.set_fixed_motion(0, motion);
  CoupledParameters cp;
  cp.drag = DragLaw::di_felice;
  cp.scheme = scheme;
  CoupledStepper<3> stepper(grains, fluid, m, cp);  // implicit_pressure: both sets' kappa
  std::vector<double> out;
  for (int s = 0; s < steps; ++s) {
    stepper.step(dt);
    out.push_back(axis >= 0 ? grains.fixed_set_angular_velocity(0) * lever_arm : grains.fixed_set_velocity(0).y());
  }
  return out;
}

}  // namespace

// (vii) 3D: the plate of plate_velocity_3d hinged far away, about the z axis and about the x axis, moves
// as the translating set (the 3D form of (iii): the fluid's torque about the set's axis, n . sum r x F,
// its implicit factor sum beta |r_perp|^2 with the lever arm's component across the axis, the weight's
// and buoyancy's moments about the pivot, the set's inertia about its axis), sinking from rest, dt =
// 10 ms, 30 steps (to 4.8 cm/s, 1.1 cm down: four element layers), staggered and predictor-corrector,
// 64 sub-steps for all (the rule's count is 64 for each here), the pressure coupling on. Here the
// plate crosses element layers at speed, so the tilt (its travel / arm, 1.1e-4 rad at 100 m), first
// order where PCM's weights kink, dominates the second-order lever-arm spread ((W/2)^2 / arm^2 ~ 1e-9):
// measured, the worst difference over the steps / max |V| is 6-12e-6 at arm = 100 m and 6-12e-7 at
// 1000 m (9e-5 at 10 m). Asserted: at 1000 m within 2e-6 (the measured 1.2e-6 with margin: a tilt
// of 1.1e-5 rad there), and the ratio of the 100 m and 1000 m differences within [7, 13] (first order in 1 / arm:
// 10; a defect of the rotating hold, not vanishing with the arm, would give a ratio near 1). A wrong
// axis (the coupling's torque and factor about another axis than the grain side's: the set falls
// freely) is O(1) off.
TEST(RotatingSetInAFluid, PlateHingedFarAwayMovesAsTheTranslatingSetIn3D) {
  for (const auto scheme : {CouplingScheme::staggered, CouplingScheme::predictor_corrector}) {
    const auto translating = plate_velocity_3d(-1, scheme, 0.01, 30);
    double largest = 0.0;
    for (double v : translating) largest = std::max(largest, std::abs(v));
    for (const int axis : {2, 0}) {
      double worst[2] = {0.0, 0.0};
      for (const int far : {0, 1}) {
        const auto rotating = plate_velocity_3d(axis, scheme, 0.01, 30, far ? 1000.0 : 100.0);
        for (std::size_t k = 0; k < translating.size(); ++k)
          worst[far] = std::max(worst[far], std::abs(rotating[k] - translating[k]) / largest);
        if (far) {
          std::printf(
              "[far hinge 3D, %s, axis %c] V at the end %.6e m/s (translating %.6e), worst difference / "
              "max |V| = %.1e at 100 m, %.1e at 1000 m\n",
              std::string(coupling_scheme_name(scheme)).c_str(), "xyz"[axis], rotating.back(), translating.back(),
              worst[0], worst[1]);
        }
      }
      EXPECT_LT(translating.back(), 0.0);
      EXPECT_LT(worst[1], 2e-6) << coupling_scheme_name(scheme) << " axis " << axis;
      EXPECT_GT(worst[0] / worst[1], 7.0) << coupling_scheme_name(scheme) << " axis " << axis;
      EXPECT_LT(worst[0] / worst[1], 13.0) << coupling_scheme_name(scheme) << " axis " << axis;
    }
  }
}

namespace {

// model_force in 3D: Di Felice's beta of the sphere (no per-depth factor) at the P1 interpolants of the
// porosity and of the fluid's velocity at the step's start (slip) and end (drag), and -V grad p of the P1
// pressure in the grain's tetrahedron.
using GrainForce3 = test::ModelForce<3>;
GrainForce3 model_force_3d(const mesh::Mesh<3>& m, const mesh::PointLocator<3>& locator, const fluid::Solver<3>& fluid,
                           const std::vector<double>& u_old, const Vec<3>& x, const Vec<3>& v, double radius) {
  return test::model_force<3>(m, locator, fluid, u_old, x, v, radius, rho_f, mu);
}

}  // namespace

// (viii) 3D: a porous rotor of 12 glass spheres (d = 0.3 mm) on a ring of radius 1.5 mm about the centre
// of a closed 5 mm cube of liquid (mu = 1e-2, no gravity, mesh 8^3, h = 0.625 mm >= d: unresolved), its
// spheres alternately 0.6 mm above and below the ring's plane along the axis, turning freely about its
// centre of mass under T = 1e-9 N m about the z axis, and the same rotor built about the x axis:
// staggered, dt = 12.5 ms, 40 steps (to 2.0 rad/s, b = 10), per step I (1 + b) dw = dt (T + T_F), T_F = n . sum r_q x
// F_q and b = dt sum beta_q |r_q,perp|^2 / I recomputed by the test (model_force_3d at each sphere's own velocity, the
// lever arm's part across the axis in b: |r|^2 would add 0.6^2 / 1.5^2 = 16% to it), to 1e-9 of dt T (round-off and the
// fluid's tolerance, as in (i)); I = sum m (|r_perp|^2 + (2/5) r_g^2) to 1e-12. With the axis of the coupling not the
// set's, or |r|^2 for |r_perp|^2, it fails.
TEST(RotatingSetInAFluid, RotorIn3DTurnsAboutItsAxisWithItsDragImplicit) {
  constexpr double B = 0.005, R = 0.0015, lift = 6e-4, torque = 1e-9, dt = 0.0125;
  for (const int axis : {2, 0}) {
    const auto m = mesh::structured_box<3>(Vec<3>::Zero(), Vec<3>::Constant(B), {8, 8, 8});
    fluid::Parameters<3> fp;
    fp.density = rho_f;
    fp.viscosity = mu;
    fp.gravity = Vec<3>::Zero();
    fluid::Solver<3> fluid(m, fp);
    for (const char* side : {"bottom", "top", "left", "right", "back", "front"}) fluid.set_wall(side);
    const mesh::PointLocator<3> locator(m);
    grains::GrainSystem<3> grains;
    grains.gravity = Vec<3>::Zero();
    const Vec<3> c = Vec<3>::Constant(0.5 * B);
    Vec<3> n = Vec<3>::Zero(), e1 = Vec<3>::Zero(), e2 = Vec<3>::Zero();
    n[axis] = 1.0;
    e1[(axis + 1) % 3] = 1.0;
    e2[(axis + 2) % 3] = 1.0;
    const int n_spheres = 12;
    for (int k = 0; k < n_spheres; ++k) {
      const double a = 2 * std::numbers::pi * k / n_spheres;
      const Vec<3> x = c + R * (std::cos(a) * e1 + std::sin(a) * e2) + (k % 2 ? lift : -lift) * n;
      grains.set_fixed_group(grains.add_grain(x, r, rho_s, 0), 0);
    }
    grains::GrainSystem<3>::FixedMotion motion;
    motion.free_rotation = true;
    motion.rotation_axis = axis;
    motion.torque = torque;
    grains.set_fixed_motion(0, motion);
    CoupledParameters cp;
    cp.drag = DragLaw::di_felice;
    CoupledStepper<3> stepper(grains, fluid, m, cp);
    const double mass = rho_s * 4.0 / 3.0 * std::numbers::pi * r * r * r;
    const double inertia = n_spheres * mass * (R * R + 0.4 * r * r);
    EXPECT_NEAR(grains.fixed_set_inertia(0) / inertia, 1.0, 1e-12);
    double worst = 0.0, b_first = 0.0;
    std::vector<Vec<3>> x(n_spheres), v(n_spheres);
    for (int s = 0; s < 40; ++s) {
      for (int q = 0; q < n_spheres; ++q) {
        x[std::size_t(q)] = grains.particle_position(q);
        v[std::size_t(q)] = grains.particle_velocity(q);
      }
      const double w_old = grains.fixed_set_angular_velocity(0);
      const std::vector<double> u_old = fluid.velocity();
      const auto report = stepper.step(dt);
      ASSERT_EQ(report.n_outside_mesh, 0);
      double torque_fluid = 0.0, stiffness = 0.0;
      for (int q = 0; q < n_spheres; ++q) {
        const GrainForce3 f = model_force_3d(m, locator, fluid, u_old, x[std::size_t(q)], v[std::size_t(q)], r);
        const Vec<3> arm_q = x[std::size_t(q)] - c;
        torque_fluid += n.dot(arm_q.cross(f.force));
        stiffness += f.beta * n.cross(arm_q).squaredNorm();
      }
      const double b = dt * stiffness / inertia;
      if (s == 0) b_first = b;
      const double dw = grains.fixed_set_angular_velocity(0) - w_old;
      worst = std::max(worst, std::abs(inertia * (1 + b) * dw - dt * (torque + torque_fluid)) / (dt * torque));
    }
    std::printf("[rotor 3D, axis %c] b = %.2f; worst |I (1 + b) dw - dt (T + T_F)| / (dt T) = %.1e, w = %.4f rad/s\n",
                "xyz"[axis], b_first, worst, grains.fixed_set_angular_velocity(0));
    EXPECT_GT(b_first, 5.0) << axis;
    EXPECT_LT(worst, 1e-9) << axis;
  }
}
