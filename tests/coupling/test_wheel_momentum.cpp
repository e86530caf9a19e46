// A free wheel (a fixed set with free axes and free_rotation) in a fluid with CoupledParameters::exact_momentum
// (docs/coupling.md, "Free sets in a fluid", *Translation and rotation together*, *Exact momentum*). The wheel's
// implicit step over its free dofs V = (v_c, w) is A dV = dt (P (M g + L + F), T + T_F) + sum J^T R with
// A = M_g + theta dt D, D = sum_q beta_q J_q^T J_q, J_q V = P v_c + w n x r_q (r_q = x_q - c at the step's start):
// the set received, per grain, the drag beta_q (u_q - v_q^n) less beta_q J_q dV, of which the fluid step gave the
// reaction of the first part only. With the option the fluid gets the rest, dt beta_q J_q dV = dt beta_q (P dv_c +
// dw n x r_q), through grain q's node shares (CoupledStepper::give_backward_euler_impulse), so the fluid and the
// wheel exchange momentum (along its free axes) and angular momentum (about c) exactly per step. These tests
// check that balance, a one-grain wheel against a free grain, the coupled step's identity with the option's
// adjoint pressure force, and a restart.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>

#include "grainflow/coupling/coupled_stepper.hpp"
#include "grainflow/mesh/mesh.hpp"
#include "grainflow/mesh/point_locator.hpp"
#include "model_force.hpp"
#include "node_masses.hpp"

using namespace grainflow;
using namespace grainflow::coupling;

namespace {

constexpr double rho_f = 1000.0, mu = 1e-2, rho_s = 2500.0, rho_heavy = 8000.0, g = 9.81, r = 1.5e-4;
constexpr double W = 0.01, H = 0.03;
using Motion = grains::GrainSystem<2>::FixedMotion;

double cross(const Vec<2>& a, const Vec<2>& b) { return a.x() * b.y() - a.y() * b.x(); }
Vec<2> perp(const Vec<2>& a) { return Vec<2>(-a.y(), a.x()); }  // n x a, n = z

// sum_i m_i (u_i - u_old_i) and its moment about c, sum_i (x_i - c) x m_i (u_i - u_old_i).
struct Momentum {
  Vec<2> linear = Vec<2>::Zero();
  double angular = 0.0;
};
Momentum momentum_change(const mesh::Mesh<2>& m, const std::vector<double>& mass, const std::vector<double>& u,
                         const std::vector<double>& u_old, const Vec<2>& c) {
  Momentum out;
  for (int i = 0; i < m.n_nodes(); ++i) {
    const auto k = std::size_t(i);
    const Vec<2> du = mass[k] * Vec<2>(u[2 * k] - u_old[2 * k], u[2 * k + 1] - u_old[2 * k + 1]);
    out.linear += du;
    out.angular += cross(m.nodes()[k] - c, du);
  }
  return out;
}

// A row of 8 disks 0.5 mm apart along x centred at (x0, y), its left half glass, its right half steel (its centre
// of mass 0.83 mm right of its disks' middle: the drag couples its translation and its rotation, C != 0), as a
// wheel (free x, y and free_rotation) with the load L and the torque T.
void add_heavy_ended_row(grains::GrainSystem<2>& grains, double x0, double y, const Vec<2>& load, double torque,
                         bool free_x = true) {
  for (int k = 0; k < 8; ++k)
    grains.set_fixed_group(grains.add_grain(Vec<2>(x0 + (k - 3.5) * 5e-4, y), r, k < 4 ? rho_s : rho_heavy, 0), 0);
  Motion motion;
  motion.free[0] = free_x;
  motion.free[1] = true;
  motion.free_rotation = true;
  motion.load = load;
  motion.torque = torque;
  grains.set_fixed_motion(0, motion);
}

fluid::Parameters<2> liquid(bool stokes, bool gravity) {
  fluid::Parameters<2> fp;
  fp.density = rho_f;
  fp.viscosity = mu;
  fp.stokes = stokes;
  if (gravity) fp.gravity = Vec<2>(0.0, -g);
  return fp;
}

// The closed 1 x 3 cm box of liquid (8 x 24 cells, h = 1.25 mm > 4 d: unresolved) at rest from its hydrostatic
// pressure, gravity -y (test_wheels.cpp's Box).
struct ClosedBox {
  mesh::Mesh<2> m = mesh::structured_box<2>(Vec<2>::Zero(), Vec<2>(W, H), {8, 24});
  fluid::Solver<2> fluid;
  grains::GrainSystem<2> grains;
  explicit ClosedBox(bool gravity = true) : fluid(m, liquid(false, gravity)) {
    for (const char* side : {"bottom", "top", "left", "right"}) fluid.set_wall(side);
    std::vector<double> p(std::size_t(m.n_nodes()));
    for (int i = 0; i < m.n_nodes(); ++i)
      p[std::size_t(i)] = gravity ? rho_f * g * (H - m.nodes()[std::size_t(i)].y()) : 0.0;
    fluid.set_state(std::vector<double>(2 * p.size(), 0.0), p);
    grains.gravity = gravity ? Vec<2>(0.0, -g) : Vec<2>::Zero();
  }
};

}  // namespace

// (i) The balance per step. The heavy-ended row as a wheel in a liquid periodic along x and y (1 x 1 cm, 8 x 8
// cells; Stokes, backward Euler, no gravity: nothing else acts on the fluid, its viscous rows sum to zero and
// its pressure rows to int p_h grad eps_h, which the option's adjoint pressure force returns), driven by a load
// L = (0.5, -1) 2.9e-3 N/m (a tenth of its weight) and a torque T = 1e-6 N m/m, exact_momentum, dt = 10 ms
// (max(a, b) = 7.9 at the first step, report.max_implicit_factor), 15 steps; the row stays away from the periodic
// faces (with ten times the load it crossed them and the balance failed there by 7e-3 until session 23, from the
// adjoint pressure gradient at the periodic nodes' copies, not from the kick: 8.9e-14 with the review RH2's fix;
// the moment check below takes the nodes' arms without the images, test_free_sets_periodic.cpp's with). Per step:
//  - linear: the fluid's discrete momentum change plus the wheel's, M dv_c, is dt L, to 1e-10 of dt |L|
//    (an algebraic identity: round-off and the fluid's own iteration, one Stokes solve);
//  - angular: the kick alone, measured as the difference between the same step taken with and without the option
//    from one state (it comes after the solve), has the moment about c, sum_i (x_i - c) x m_i du_i, of what the
//    implicit drag took from the wheel's rotational row, dt (T + T_F) - I dw (T_F the stepper's report, the
//    reaction of what the fluid step received), to 1e-9 of it (PCM's P1 shares reproduce x, so the moment of a
//    grain's kick is its lever arm's), and the linear momentum of what it took from the translation,
//    dt (L + F) - M dv_c, to 1e-9.
// Measured: 2.7e-12, 7.1e-12 and 1.7e-11 (free y: 5.8e-13, 8.5e-12, 1.6e-11). Breaking it: the rotating set's kick
// alone (without P dv_c) fails all three (0.86, 1.1, 1.6), the translating set's alone (without dw n x r_q) too
// (2.9e-2, 5.5e-2, 0.30: its moment), and the grain side without the cross term C (so that D dV is not what it took)
// the balance by 9.0e-2: measured.
TEST(WheelExactMomentum, FluidReceivesExactlyTheReactionOfTheWheelsDrag) {
  for (const bool free_x : {true, false}) {
    const auto m = mesh::structured_box<2>(Vec<2>::Zero(), Vec<2>(W, W), {8, 8});
    fluid::Solver<2> fluid(m, liquid(true, false));
    fluid.set_periodic("left", "right", Vec<2>(W, 0.0));
    fluid.set_periodic("bottom", "top", Vec<2>(0.0, W));
    grains::GrainSystem<2> grains;
    const Vec<2> load = Vec<2>(0.5, -1.0) * 2.9e-3;
    const double torque = 1e-6, dt = 0.01;
    add_heavy_ended_row(grains, 0.5 * W, 0.5 * W, load, torque, free_x);
    const Vec<2> free_mask(free_x ? 1.0 : 0.0, 1.0);  // P
    double mass = 0.0;
    for (std::size_t b = 0; b < grains.n_bodies(); ++b) mass += 1.0 / grains.bodies.inverse_mass[b];
    CoupledParameters exact, plain;
    exact.drag = plain.drag = DragLaw::di_felice;
    exact.exact_momentum = true;
    CoupledStepper<2> with(grains, fluid, m, exact);
    CoupledStepper<2> without(grains, fluid, m, plain);
    double worst = 0.0, worst_kick = 0.0, worst_moment = 0.0, a = 0.0, w_end = 0.0;
    for (int s = 0; s < 15; ++s) {
      const std::string grains_start = grains.snapshot();
      const std::vector<double> u0 = fluid.velocity(), p0 = fluid.pressure();
      const Vec<2> c = grains.fixed_set_position(0), vc = grains.fixed_set_velocity(0);
      const double w0 = grains.fixed_set_angular_velocity(0);
      without.step(dt);
      const std::vector<double> u_plain = fluid.velocity();
      grains.restore(grains_start);
      fluid.set_state(u0, p0);
      const auto report = with.step(dt);
      ASSERT_EQ(report.n_outside_mesh, 0);
      if (s == 0) a = report.max_implicit_factor;
      const Vec<2> dv = grains.fixed_set_velocity(0) - vc;
      const double dw = grains.fixed_set_angular_velocity(0) - w0;
      const auto masses = test::node_masses(m, fluid.porosity(), rho_f);
      const Momentum fluid_change = momentum_change(m, masses, fluid.velocity(), u0, c);
      worst = std::max(
          worst, (fluid_change.linear + mass * dv - dt * load).cwiseProduct(free_mask).norm() / (dt * load.norm()));
      const Momentum kick = momentum_change(m, masses, fluid.velocity(), u_plain, c);
      const Vec<2> taken = (dt * (load + with.fixed_fluid_force()[0]) - mass * dv).cwiseProduct(free_mask);
      const double taken_moment = dt * (torque + with.fixed_fluid_torque()[0][0]) - grains.fixed_set_inertia(0) * dw;
      worst_kick = std::max(worst_kick, (kick.linear.cwiseProduct(free_mask) - taken).norm() / taken.norm());
      worst_moment = std::max(worst_moment, std::abs(kick.angular - taken_moment) / std::abs(taken_moment));
      w_end = grains.fixed_set_angular_velocity(0);
    }
    std::printf(
        "[wheel, exact momentum] %s: step 1: max(a, b) = %.2f; worst |dP_fluid + M dv_c - dt L| / (dt |L|) = %.1e; "
        "the kick's momentum against what the implicit drag took %.1e, its moment about c %.1e; v_c = (%.3e, "
        "%.3e) m/s, w = %.3f rad/s\n",
        free_x ? "free x, y" : "free y", a, worst, worst_kick, worst_moment, grains.fixed_set_velocity(0).x(),
        grains.fixed_set_velocity(0).y(), w_end);
    EXPECT_GT(a, 1.0);  // the implicit part matters
    EXPECT_LT(worst, 1e-10) << free_x;
    EXPECT_LT(worst_kick, 1e-9) << free_x;
    EXPECT_LT(worst_moment, 1e-9) << free_x;
    EXPECT_GT(std::abs(w_end), 0.1) << free_x;  // it turns
  }
}

// (ii) A one-grain wheel is a free grain, with the option too. One glass disk (d = 0.3 mm) at (0.37 W, 2 cm) in
// the closed box, moving at 2 mm/s along x and spinning at 3 rad/s, as a wheel and as a free grain, the same 64
// grain sub-steps in both, 60 steps of 2 ms, staggered (the option's scheme), coupling.implicit_pressure off and on,
// exact_momentum: with one grain r = 0, so the wheel's kick dt beta (P dv_c + dw n x r) is the free grain's
// dt beta dv (test_momentum.cpp's), and its velocity, spin and the fluid's velocity field equal the free grain's
// run to round-off: asserted 1e-12 of the largest |v| (of the largest nodal |u| for the fluid) at every step
// (test_wheels.cpp's one-grain wheel without the option: 2e-14). Measured: v 1.7e-14 and 2.1e-14, w r 2.7e-13 (the
// lever arm's ~1e-19 m round-off, as there), u 1.5e-13 and 1.3e-13. Breaking it: without P dv_c in the wheel's
// kick the fluid fields differ by 0.12 of max |u| and v by 4.3e-2 (measured).
TEST(WheelExactMomentum, OneGrainWheelMovesAsAFreeGrain) {
  for (const bool implicit_pressure : {false, true}) {
    std::vector<double> v[2], w[2], u[2];
    for (int wheel = 0; wheel < 2; ++wheel) {
      ClosedBox box;
      box.grains.parameters.min_substeps = 64;
      const int b = box.grains.add_grain(Vec<2>(0.37 * W, 0.02), r, rho_s, 0);
      if (wheel) {
        box.grains.set_fixed_group(b, 0);
        Motion motion;
        motion.free[0] = motion.free[1] = true;
        motion.free_rotation = true;
        box.grains.set_fixed_motion(0, motion);
      }
      box.grains.bodies.v[0] = Vec<2>(2e-3, 0.0);
      box.grains.bodies.omega[0][0] = 3.0;
      CoupledParameters cp;
      cp.drag = DragLaw::di_felice;
      cp.implicit_pressure = implicit_pressure;
      cp.exact_momentum = true;
      CoupledStepper<2> stepper(box.grains, box.fluid, box.m, cp);
      for (int s = 0; s < 60; ++s) {
        const auto report = stepper.step(2e-3);
        EXPECT_EQ(report.grains.n_substeps, 64);
        v[wheel].push_back(box.grains.bodies.v[0].x());
        v[wheel].push_back(box.grains.bodies.v[0].y());
        w[wheel].push_back(box.grains.bodies.omega[0][0]);
        const auto& uf = box.fluid.velocity();
        u[wheel].insert(u[wheel].end(), uf.begin(), uf.end());
      }
    }
    double worst = 0.0, largest = 0.0, worst_w = 0.0, worst_u = 0.0, largest_u = 0.0;
    for (std::size_t k = 0; k < v[0].size(); ++k) {
      worst = std::max(worst, std::abs(v[1][k] - v[0][k]));
      largest = std::max(largest, std::abs(v[0][k]));
    }
    for (std::size_t k = 0; k < w[0].size(); ++k) worst_w = std::max(worst_w, std::abs(w[1][k] - w[0][k]) * r);
    for (std::size_t k = 0; k < u[0].size(); ++k) {
      worst_u = std::max(worst_u, std::abs(u[1][k] - u[0][k]));
      largest_u = std::max(largest_u, std::abs(u[0][k]));
    }
    std::printf(
        "[wheel, one grain, exact momentum] implicit_pressure %d: worst |v_wheel - v_free| / max |v| = %.1e "
        "(max |v| %.3e m/s), |w - w_free| r / max |v| = %.1e, fluid |u_wheel - u_free| / max |u| = %.1e\n",
        int(implicit_pressure), worst / largest, largest, worst_w / largest, worst_u / largest_u);
    EXPECT_GT(largest, 1e-3);
    EXPECT_LT(worst, 1e-12 * largest);
    EXPECT_LT(worst_w, 1e-12 * largest);
    EXPECT_LT(worst_u, 1e-12 * largest_u);
  }
}

namespace {

// The option's pressure force on a law grain at x (CoupledStepper::exchange_forces with exact_momentum): the
// adjoint of the fluid's pressure rows, -V sum_i s_i G_i, s_i the grain's P1 (PCM) shares, G_i = int N_i grad p_h /
// int N_i the lumped projection of the P1 gradient. Recomputed here from the mesh and the pressure.
// And, for comparison, the default's -V grad p of the grain's element (model_force.hpp's).
struct PressureForces {
  Vec<2> adjoint = Vec<2>::Zero(), element = Vec<2>::Zero();
};
PressureForces pressure_forces(const mesh::Mesh<2>& m, const mesh::PointLocator<2>& locator,
                               const fluid::Solver<2>& fluid, const Vec<2>& x) {
  const auto& p = fluid.pressure();
  std::vector<Vec<2>> G(std::size_t(m.n_nodes()), Vec<2>::Zero());
  std::vector<double> volume(std::size_t(m.n_nodes()), 0.0);
  const auto where = locator.locate(x);
  const double V = std::numbers::pi * r * r;
  PressureForces out;
  for (int e = 0; e < m.n_simplices(); ++e) {
    const auto& s = m.simplices()[std::size_t(e)];
    Eigen::Matrix2d jacobian;
    Vec<2> dp;
    const Vec<2> x0 = m.nodes()[std::size_t(s[0])];
    for (int k = 0; k < 2; ++k) {
      jacobian.col(k) = m.nodes()[std::size_t(s[std::size_t(k + 1)])] - x0;
      dp[k] = p[std::size_t(s[std::size_t(k + 1)])] - p[std::size_t(s[0])];
    }
    const Vec<2> grad = jacobian.transpose().inverse() * dp;
    if (e == where.element) out.element = -V * grad;
    for (int i : s) {
      G[std::size_t(i)] += m.measure(e) / 3.0 * grad;
      volume[std::size_t(i)] += m.measure(e) / 3.0;
    }
  }
  const auto& s = m.simplices()[std::size_t(where.element)];
  Vec<2> grad = Vec<2>::Zero();
  for (int k = 0; k <= 2; ++k) {
    const auto i = std::size_t(s[std::size_t(k)]);
    grad += where.barycentric[std::size_t(k)] * G[i] / volume[i];
  }
  out.adjoint = -V * grad;
  return out;
}

}  // namespace

// (iii) The coupled step's identity with the option. The heavy-ended row as a wheel in the closed box from rest
// (test_wheels.cpp's HeavyEndedRowSatisfiesItsCoupledImplicitStep), exact_momentum, dt = 5 ms (a = 2.6, b = 4.0),
// 60 steps: per step A dV = dt (M g + F, T_F) with A (its cross term C), F and T_F recomputed by the test at the
// step's start (model_force.hpp's drag with beta at the slip u_old - v_q, u_old the fluid velocity after the last
// step's kick; the option's adjoint pressure force, pressure_forces above), to 1e-9 of dt M g (dt M g l for
// the torque); and the stepper's report (fixed_fluid_force, fixed_fluid_torque about c) is F, T_F to 1e-9. The
// kick changes the fluid the next step starts from, not the step's algebra: the grain side solves the same A.
// Measured: 2.7e-12 (the two steps from one state add the fluid's iterations' round-off: 8e-14 in test_wheels.cpp),
// the report 2.7e-12. Breaking it: the element gradient's pressure force (the default's, model_force's) in the
// test fails by 1.9e-2 (the option's force is the adjoint one); the cross term C left out of the grain side by 0.13
// (measured).
TEST(WheelExactMomentum, HeavyEndedRowSatisfiesItsCoupledImplicitStep) {
  ClosedBox box;
  add_heavy_ended_row(box.grains, 0.5 * W, 0.02, Vec<2>::Zero(), 0.0);
  const mesh::PointLocator<2> locator(box.m);
  CoupledParameters cp, plain;
  cp.drag = plain.drag = DragLaw::di_felice;
  cp.exact_momentum = true;
  CoupledStepper<2> stepper(box.grains, box.fluid, box.m, cp);
  CoupledStepper<2> without(box.grains, box.fluid, box.m, plain);
  const double dt = 5e-3;
  const std::size_t n = box.grains.n_particles();
  std::vector<Vec<2>> x(n), v(n);
  double worst = 0.0, worst_report = 0.0, worst_element = 0.0, coupling = 0.0;
  for (int s = 0; s < 40; ++s) {
    for (std::size_t q = 0; q < n; ++q) {
      x[q] = box.grains.particle_position(int(q));
      v[q] = box.grains.particle_velocity(int(q));
    }
    const Vec<2> c = box.grains.fixed_set_position(0), vc = box.grains.fixed_set_velocity(0);
    const double w0 = box.grains.fixed_set_angular_velocity(0);
    const std::vector<double> u_old = box.fluid.velocity(), p_old = box.fluid.pressure();
    // The step's solve u^{n+1} before the kick (which comes after it): the same step without the option from the
    // same state (its fluid solve is the same), then the step with it, from that state again.
    const std::string grains_start = box.grains.snapshot();
    without.step(dt);
    const std::vector<double> u_solve = box.fluid.velocity();
    box.grains.restore(grains_start);
    box.fluid.set_state(u_old, p_old);
    const auto report = stepper.step(dt);
    ASSERT_EQ(report.n_outside_mesh, 0) << s << " c " << c.transpose() << " " << x[0].transpose();
    // the forces from the solve's fluid (the kick leaves the pressure), then the kicked fluid back
    const std::vector<double> u_kicked = box.fluid.velocity(), p_new = box.fluid.pressure();
    box.fluid.set_state(u_solve, p_new);
    double mass = 0.0, inertia = 0.0, beta = 0.0, stiffness = 0.0, torque = 0.0, half = 0.0, torque_el = 0.0;
    Vec<2> force = Vec<2>::Zero(), force_el = Vec<2>::Zero(), cross_sum = Vec<2>::Zero();
    for (std::size_t q = 0; q < n; ++q) {
      const double mq = 1.0 / box.grains.bodies.inverse_mass[q];
      const Vec<2> arm = x[q] - c;
      mass += mq;
      inertia += mq * (arm.squaredNorm() + 0.5 * r * r);
      const test::ModelForce<2> f = test::model_force<2>(box.m, locator, box.fluid, u_old, x[q], v[q], r, rho_f, mu);
      const PressureForces fp = pressure_forces(box.m, locator, box.fluid, x[q]);
      const Vec<2> fq = f.force - fp.element + fp.adjoint;  // the drag, and the option's pressure force
      force += fq;
      torque += cross(arm, fq);
      force_el += f.force;
      torque_el += cross(arm, f.force);
      beta += f.beta;
      stiffness += f.beta * arm.squaredNorm();
      cross_sum += f.beta * perp(arm);
      half = std::max(half, arm.norm());
    }
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    A(0, 0) = A(1, 1) = mass + dt * beta;
    A(2, 2) = inertia + dt * stiffness;
    A(0, 2) = A(2, 0) = dt * cross_sum.x();
    A(1, 2) = A(2, 1) = dt * cross_sum.y();
    const Vec<2> dv = box.grains.fixed_set_velocity(0) - vc;
    const Eigen::Vector3d dV(dv.x(), dv.y(), box.grains.fixed_set_angular_velocity(0) - w0);
    const double scale = dt * mass * g;
    auto residual = [&](const Vec<2>& F, double T) {
      const Eigen::Vector3d rhs(dt * F.x(), dt * (F.y() - mass * g), dt * T);
      const Eigen::Vector3d res = A * dV - rhs;
      return std::max(Vec<2>(res[0], res[1]).norm() / scale, std::abs(res[2]) / (scale * half));
    };
    worst = std::max(worst, residual(force, torque));
    worst_element = std::max(worst_element, residual(force_el, torque_el));
    worst_report =
        std::max(worst_report, std::max((stepper.fixed_fluid_force()[0] - force).norm() / (mass * g),
                                        std::abs(stepper.fixed_fluid_torque()[0][0] - torque) / (mass * g * half)));
    if (s == 0) coupling = (dt * cross_sum).squaredNorm() / (A(0, 0) * A(2, 2));
    box.fluid.set_state(u_kicked, p_new);
  }
  std::printf(
      "[wheel, identity, exact momentum] |C|^2 / (M' I') = %.3f; worst identity residual %.1e (with the "
      "element gradient's pressure force %.1e), report %.1e; after 0.2 s angle %.4f rad\n",
      coupling, worst, worst_element, worst_report, box.grains.fixed_set_angle(0));
  EXPECT_GT(coupling, 0.05);
  EXPECT_LT(worst, 1e-9);
  EXPECT_LT(worst_report, 1e-9);
  EXPECT_LT(box.grains.fixed_set_angle(0), -0.1);  // the steel end goes down
}

// (iv) A restart with the option is bit for bit. The heavy-ended row as a wheel in the closed box with a sideways
// load L = (1e-2, 0) N/m and a torque 1e-6 N m/m, exact_momentum, dt = 5 ms: 20 steps in one go, saving the grains'
// and the fluid's checkpoints after 10 (GrainSystem::save, fluid::Solver::save), against a fresh box loading them
// (the fixed motions set again, as the driver does: they are not in the checkpoint) with a fresh stepper, 10 steps:
// the bodies' positions, velocities and spins and the fluid's velocity and pressure identical (==). The kick uses
// only the step's own state (the bodies' velocities at the step's start, the centre hold_driven_sets held).
// Breaking it: the kick from the previous step's dv_c (kept across steps outside the checkpoint, a static)
// differs after the restart (v_c 0.5% off after 0.1 s: fails, measured). (Without saving in the straight run too,
// the restart differs at 1e-14 with or without the option, at some cut points: the fluid's kept factorisation.)
TEST(WheelExactMomentum, RestartsBitForBit) {
  const Vec<2> load(1e-2, 0.0);
  const double torque = 1e-6, dt = 5e-3;
  CoupledParameters cp;
  cp.drag = DragLaw::di_felice;
  cp.exact_momentum = true;
  ClosedBox straight;
  add_heavy_ended_row(straight.grains, 0.5 * W, 0.02, load, torque);
  std::stringstream checkpoint;
  {
    CoupledStepper<2> stepper(straight.grains, straight.fluid, straight.m, cp);
    for (int s = 0; s < 10; ++s) stepper.step(dt);
    // (saving drops the fluid's kept factorisation, fluid::Solver::save: the run that saves refactorises at
    // its next solve as the one that loads, as the driver's runs do)
    straight.grains.save(checkpoint);
    straight.fluid.save(checkpoint);
    for (int s = 0; s < 10; ++s) stepper.step(dt);
  }
  ClosedBox restarted;  // its grains from the checkpoint alone, as the driver's restart
  restarted.grains.load(checkpoint);
  Motion motion;  // the fixed motion again (not in the checkpoint: sim/build.hpp set_fixed_motions)
  motion.free[0] = motion.free[1] = true;
  motion.free_rotation = true;
  motion.load = load;
  motion.torque = torque;
  restarted.grains.set_fixed_motion(0, motion);
  restarted.fluid.load(checkpoint);
  {
    CoupledStepper<2> stepper(restarted.grains, restarted.fluid, restarted.m, cp);
    for (int s = 0; s < 10; ++s) stepper.step(dt);
  }
  std::printf(
      "[wheel, restart, exact momentum] after 0.1 s: v_c = (%.6e, %.6e) m/s, w = %.6f rad/s (straight) and "
      "(%.6e, %.6e) m/s, w = %.6f rad/s (restarted)\n",
      straight.grains.fixed_set_velocity(0).x(), straight.grains.fixed_set_velocity(0).y(),
      straight.grains.fixed_set_angular_velocity(0), restarted.grains.fixed_set_velocity(0).x(),
      restarted.grains.fixed_set_velocity(0).y(), restarted.grains.fixed_set_angular_velocity(0));
  EXPECT_GT(std::abs(straight.grains.fixed_set_angular_velocity(0)), 0.1);
  for (std::size_t b = 0; b < straight.grains.n_bodies(); ++b) {
    EXPECT_EQ(straight.grains.bodies.x[b], restarted.grains.bodies.x[b]) << b;
    EXPECT_EQ(straight.grains.bodies.v[b], restarted.grains.bodies.v[b]) << b;
    EXPECT_EQ(straight.grains.bodies.omega[b], restarted.grains.bodies.omega[b]) << b;
  }
  EXPECT_EQ(straight.fluid.velocity(), restarted.fluid.velocity());
  EXPECT_EQ(straight.fluid.pressure(), restarted.fluid.pressure());
}

// (v) The sub-step rule's bound on a wheel's speed (GrainSystem::fixed_motion_speed; docs/coupling.md, "Free sets
// in a fluid", *Translation and rotation together*, *The sub-step rule*). Within a step a wheel in a fluid moves,
// per sub-step h, as the rigid body of mass M' and inertia J' about c + s_h, given f = h P (M g + L + F) at c and
// h T: the velocity at a point x changes by f / M' + dw n x (x - c - s_h), dw = (h T - t.f) / J', t = C / M'; so
// over the step the speed at its contact points is at most |v_c| + |w| lever + dt (|P (L + F)| / M' + (|T| +
// |t| |G|)(lever + |t|) / J') (+ dt |g|, which the rule adds), G = P (M g + L + F). Before session 19 the bound was
// dt (|L + F| / M + |T| lever / I): the rotation that f gives through the cross term C, about a point away from
// c, was missing, and where M is large against the drag's own inertia (a = dt sum beta / M small, b = dt sum beta
// |r_perp|^2 / I not) that rotation moves the far end faster than f / M. The case: the heavy-ended row (glass and
// steel halves, c 0.83 mm right of its disks' middle) with `mass` 30 times its grains' (a hub at c: M large, its
// inertia about c the grains'), no gravity, in the closed box of liquid at rest, pulled by L = (0, -1e-2) N/m at c,
// from rest, dt = 5 ms (a = 0.09, b = 4.0: the drag turns it about its disks' middle), 5 steps, the rule's factor
// 5000 (sub-step travel r_min / 5000: 143 sub-steps in the first step, so that n resolves the bound to 1%).
// The rule takes n = ceil(factor v_max dt / r_min), v_max = max(the bodies' speeds, the bound) here (no gravity, no
// walls, no other grains), so v_max > (n - 1) q, q = r_min / (factor dt): asserted at every step, the largest
// speed at the row's contact points after the step, max_b |v_b| + |w| r_b, at most (n - 1) q: within the bound.
// Measured: 0.829 n q at the first step, 0.824-0.829 over the 5. Breaking it: the old bound gives 1.261 n q at the
// first step (94 sub-steps: fails).
TEST(WheelSubStepRule, SpeedAtItsContactPointsStaysWithinTheBound) {
  ClosedBox box(false);  // no gravity
  add_heavy_ended_row(box.grains, 0.5 * W, 0.02, Vec<2>(0.0, -1e-2), 0.0);
  double grains_mass = 0.0;
  for (std::size_t b = 0; b < box.grains.n_bodies(); ++b) grains_mass += 1.0 / box.grains.bodies.inverse_mass[b];
  Motion motion = *box.grains.fixed_motion(0);
  motion.mass = 30.0 * grains_mass;
  box.grains.set_fixed_motion(0, motion);
  box.grains.parameters.substep_factor = 5000.0;
  CoupledParameters cp;
  cp.drag = DragLaw::di_felice;
  CoupledStepper<2> stepper(box.grains, box.fluid, box.m, cp);
  const double dt = 5e-3, q = r / (box.grains.parameters.substep_factor * dt);
  double worst = 0.0, first = 0.0, a = 0.0, b_factor = 0.0;
  bool within = true;
  for (int s = 0; s < 5; ++s) {
    const auto report = stepper.step(dt);
    ASSERT_EQ(report.n_outside_mesh, 0);
    if (s == 0) {
      for (double beta : stepper.exchange_coefficients()) a += dt * beta / motion.mass;
      b_factor = report.max_implicit_factor;  // max(a, b)
    }
    double speed = 0.0;
    for (std::size_t b = 0; b < box.grains.n_bodies(); ++b)
      speed = std::max(speed, box.grains.bodies.v[b].norm() + box.grains.bodies.omega[b].norm() * r);
    const int n = report.grains.n_substeps;
    within = within && speed <= (n - 1) * q;
    worst = std::max(worst, speed / (n * q));
    if (s == 0) first = speed / (n * q);
    std::printf(
        "[wheel, sub-step rule] step %d: %d sub-steps, largest speed at its contact points %.4e m/s = %.3f n q\n",
        s + 1, n, speed, speed / (n * q));
  }
  std::printf(
      "[wheel, sub-step rule] a = %.3f, max(a, b) = %.2f at the first step; speed / (n q) %.3f at the first "
      "step, at most %.3f\n",
      a, b_factor, first, worst);
  EXPECT_TRUE(within) << "a wheel's speed at its contact points exceeded the sub-step rule's bound";
  EXPECT_LT(box.grains.fixed_set_angular_velocity(0), 0.0);  // held back at its middle, left of c: clockwise
}

// (vi) A wheel in a linear pressure gradient with a uniform extra part (docs/coupling.md, "Free sets in a fluid",
// *Translation and rotation together*, *In a pressure gradient*). The closed box of liquid at rest under its own
// gravity g_f = (4, -9.81) m/s^2, from its hydrostatic pressure p = rho_f g_f . x + const (linear: exact for P1,
// and the fluid stays at rest while the grains do), the grains under (0, -9.81) only: a pressure gradient
// rho_f g_f whose x part is a uniform extra gradient the grains' weight does not have (a pressure-driven duct's).
// Two wheels from rest: a ring of 12 disks of the fluid's density (neutrally buoyant in y; c its centre of
// volume) and the heavy-ended row (c 0.83 mm off its centre of volume). In the first staggered step the fluid's
// force on the set is the pressure's alone, F = -V_set grad p (the drag at u = v = 0 vanishes), and its torque
// about c that force's moment at the centre of volume, T_F = -(sum_q V_q r_q) x grad p: 0 for the ring (a
// neutrally buoyant wheel feels no torque about its centre of volume), non-zero for the row. Asserted: the report
// (fixed_fluid_force, fixed_fluid_torque) to 1e-9 of V_set rho_f |g_f| (times the largest lever arm for the
// torque), the ring's T_F below 1e-12 of it, and the step's motion A dV = dt (M g + F, T_F) with these F and T_F
// (A from the step's beta, exchange_coefficients: M' a = -V grad p + M g along x and y, the rotation through C),
// to 1e-9 of dt M g. Measured: F 5.0e-14 and 7.9e-14, T_F 4.5e-15 and 1.9e-14, the identity 5.4e-14 and 1.8e-14.
// Breaking it: the held torque without the forces' moments (hold_driven_sets, r = 0) fails the row's identity
// (4.4e-2, measured).
TEST(WheelInAPressureGradient, FirstStepFeelsTheVolumesPressureForceAndItsMomentAtTheCentreOfVolume) {
  const Vec<2> gf(4.0, -g);
  for (const bool ring : {true, false}) {
    const auto m = mesh::structured_box<2>(Vec<2>::Zero(), Vec<2>(W, H), {8, 24});
    fluid::Parameters<2> fp = liquid(false, true);
    fp.gravity = gf;
    fluid::Solver<2> fluid(m, fp);
    for (const char* side : {"bottom", "top", "left", "right"}) fluid.set_wall(side);
    std::vector<double> p(std::size_t(m.n_nodes()));
    for (int i = 0; i < m.n_nodes(); ++i) p[std::size_t(i)] = rho_f * gf.dot(m.nodes()[std::size_t(i)] - Vec<2>(W, H));
    fluid.set_state(std::vector<double>(2 * p.size(), 0.0), p);
    grains::GrainSystem<2> grains;
    grains.gravity = Vec<2>(0.0, -g);
    if (ring) {
      for (int k = 0; k < 12; ++k) {
        const double phi = 2 * std::numbers::pi * (k + 0.5) / 12;
        grains.set_fixed_group(
            grains.add_grain(Vec<2>(0.5 * W + 1.5e-3 * std::cos(phi), 0.02 + 1.5e-3 * std::sin(phi)), r, rho_f, 0), 0);
      }
      Motion motion;
      motion.free[0] = motion.free[1] = true;
      motion.free_rotation = true;
      grains.set_fixed_motion(0, motion);
    } else {
      add_heavy_ended_row(grains, 0.5 * W, 0.02, Vec<2>::Zero(), 0.0);
    }
    const std::size_t n = grains.n_bodies();
    const double volume = std::numbers::pi * r * r, v_set = n * volume;
    const Vec<2> c = grains.fixed_set_position(0);
    Vec<2> moment_arm = Vec<2>::Zero();  // sum_q V_q r_q
    double mass = 0.0, half = 0.0;
    for (std::size_t q = 0; q < n; ++q) {
      moment_arm += volume * (grains.bodies.x[q] - c);
      mass += 1.0 / grains.bodies.inverse_mass[q];
      half = std::max(half, (grains.bodies.x[q] - c).norm());
    }
    const Vec<2> grad_p = rho_f * gf;
    const Vec<2> force = -v_set * grad_p;
    const double torque = -cross(moment_arm, grad_p);
    const std::vector<Vec<2>> start(grains.bodies.x.begin(), grains.bodies.x.end());
    const double inertia = grains.fixed_set_inertia(0);
    CoupledParameters cp;
    cp.drag = DragLaw::di_felice;
    CoupledStepper<2> stepper(grains, fluid, m, cp);
    const double dt = 5e-3;
    stepper.step(dt);
    const double scale = v_set * rho_f * gf.norm();
    const double force_error = (stepper.fixed_fluid_force()[0] - force).norm() / scale;
    const double torque_error = std::abs(stepper.fixed_fluid_torque()[0][0] - torque) / (scale * half);
    // the first step's coupled identity A dV = dt (M g + F, T_F) with the formula's F and T_F, A from the step's
    // beta (exchange_coefficients), the lever arms from c at the start and the set's I (fixed_set_inertia)
    double beta_sum = 0.0, stiffness = 0.0;
    Vec<2> cross_sum = Vec<2>::Zero();
    for (std::size_t q = 0; q < n; ++q) {
      const double beta = stepper.exchange_coefficients()[q];
      beta_sum += beta;
      stiffness += beta * (start[q] - c).squaredNorm();
      cross_sum += beta * perp(start[q] - c);
    }
    const double a = dt * beta_sum / mass;
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    A(0, 0) = A(1, 1) = mass + dt * beta_sum;
    A(2, 2) = inertia + dt * stiffness;
    A(0, 2) = A(2, 0) = dt * cross_sum.x();
    A(1, 2) = A(2, 1) = dt * cross_sum.y();
    const Vec<2> dv = grains.fixed_set_velocity(0);
    const Eigen::Vector3d res = A * Eigen::Vector3d(dv.x(), dv.y(), grains.fixed_set_angular_velocity(0)) -
                                dt * Eigen::Vector3d(force.x(), force.y() - mass * g, torque);
    const double dv_error =
        std::max(Vec<2>(res[0], res[1]).norm() / (dt * mass * g), std::abs(res[2]) / (dt * mass * g * half));
    std::printf(
        "[wheel, pressure gradient] %s: F = (%.6e, %.6e) N/m (-V grad p = (%.6e, %.6e)), error %.1e; T_F = %.4e "
        "N (-(sum V r) x grad p = %.4e), error %.1e; a = %.3f, identity A dV = dt (M g + F, T_F) %.1e, w %.2e rad/s\n",
        ring ? "neutrally buoyant ring" : "heavy-ended row", stepper.fixed_fluid_force()[0].x(),
        stepper.fixed_fluid_force()[0].y(), force.x(), force.y(), force_error, stepper.fixed_fluid_torque()[0][0],
        torque, torque_error, a, dv_error, grains.fixed_set_angular_velocity(0));
    EXPECT_LT(force_error, 1e-9) << ring;
    EXPECT_LT(torque_error, 1e-9) << ring;
    EXPECT_LT(dv_error, 1e-9) << ring;
    if (ring) {
      EXPECT_LT(std::abs(stepper.fixed_fluid_torque()[0][0]), 1e-12 * scale * half);
    } else {
      EXPECT_GT(std::abs(torque), 0.1 * scale * half);  // the row's centre of volume is off c: a moment
    }
  }
}

namespace {

// The set-up of (vii) and (viii): a 1 cm cube of liquid periodic along x, y and z (4 x 4 x 4 cells, Stokes), no
// gravity, four spheres (d = 1 mm, 1.2 mm apart along z about (0.44, 0.5, 0.5) B; two of 1050 and two of 2000
// kg/m^3) in fixed set 0. Built in place (the solver keeps a reference to the mesh).
struct FourSpheresInACube {
  static constexpr double B = 0.01, r3 = 5e-4;
  const mesh::Mesh<3> m = mesh::structured_box<3>(Vec<3>::Zero(), Vec<3>(B, B, B), {4, 4, 4});
  fluid::Solver<3> fluid{m, parameters()};
  grains::GrainSystem<3> grains;

  FourSpheresInACube() {
    fluid.set_periodic("left", "right", Vec<3>(B, 0.0, 0.0));
    fluid.set_periodic("bottom", "top", Vec<3>(0.0, B, 0.0));
    fluid.set_periodic("back", "front", Vec<3>(0.0, 0.0, B));
    grains.gravity = Vec<3>::Zero();
    for (int k = 0; k < 4; ++k)
      grains.set_fixed_group(
          grains.add_grain(Vec<3>(0.44 * B, 0.5 * B, 0.5 * B + (k - 1.5) * 1.2e-3), r3, k < 2 ? 1050.0 : 2000.0, 0),
          0);
  }
  FourSpheresInACube(const FourSpheresInACube&) = delete;
  FourSpheresInACube& operator=(const FourSpheresInACube&) = delete;

  static fluid::Parameters<3> parameters() {
    fluid::Parameters<3> fp;
    fp.density = rho_f;
    fp.viscosity = mu;
    fp.stokes = true;
    return fp;
  }
};

}  // namespace

// (vii) The balance of (i) in 3D. Four spheres (d = 1 mm, 1.2 mm apart along z; two of 1050 and two of 2000
// kg/m^3: c off their middle) in a liquid periodic along x, y and z (1 cm cube, 4 x 4 x 4 cells, Stokes, no
// gravity) as a wheel free along x, y, z and rotating about the x axis, under a load L = (1, -2, 0) 3e-6 N and a
// torque 2e-11 N m about x, exact_momentum, dt = 10 ms (max(a, b) = 1.35), 10 steps, each also taken without the
// option from the same state: per step dP_fluid + M dv_c = dt L (all three axes free) to 1e-10 of dt |L|, and the
// kick's moment about c along the axis, n . sum_i (x_i - c) x m_i du_i, = dt (T + T_F) - I dw to 1e-9 (the fluid's
// node masses int rho eps N_i: |e| (sum eps + eps_i) / 20 on a tetrahedron). The row stays within 2.5 mm of the
// periodic faces' image nodes' elements (with the row 1.5 mm apart and drifting in z, its end reached them after 9
// steps and the balance failed there by 5e-6, measured in session 19; session 23 found the cause of such misses in
// 2D, the adjoint pressure gradient at the periodic nodes' copies, and fixed it: docs/coupling.md, "Exact per
// step", *Periodic faces*; not re-measured in 3D). Measured: 7.0e-13 and 8.8e-14. Breaking it: the kick without P dv_c
// fails both (0.57, 9.3), the kick without dw n x r_q too (2.2e-2, 8.4).
TEST(WheelExactMomentum, FluidReceivesExactlyTheReactionOfTheWheelsDragIn3D) {
  constexpr double dt = 0.01;
  FourSpheresInACube setup;
  const auto& m = setup.m;
  auto& fluid = setup.fluid;
  auto& grains = setup.grains;
  const Vec<3> load = Vec<3>(1.0, -2.0, 0.0) * 3e-6;
  const double torque = 2e-11;
  grains::GrainSystem<3>::FixedMotion motion;
  motion.free[0] = motion.free[1] = motion.free[2] = true;
  motion.free_rotation = true;
  motion.rotation_axis = 0;
  motion.load = load;
  motion.torque = torque;
  grains.set_fixed_motion(0, motion);
  double mass = 0.0;
  for (std::size_t b = 0; b < grains.n_bodies(); ++b) mass += 1.0 / grains.bodies.inverse_mass[b];
  CoupledParameters exact, plain;
  exact.drag = plain.drag = DragLaw::di_felice;
  exact.exact_momentum = true;
  CoupledStepper<3> with(grains, fluid, m, exact);
  CoupledStepper<3> without(grains, fluid, m, plain);
  const Vec<3> n(1.0, 0.0, 0.0);
  double worst = 0.0, worst_moment = 0.0, a = 0.0;
  for (int s = 0; s < 10; ++s) {
    const std::string grains_start = grains.snapshot();
    const std::vector<double> u0 = fluid.velocity(), p0 = fluid.pressure();
    const Vec<3> c = grains.fixed_set_position(0), vc = grains.fixed_set_velocity(0);
    const double w0 = grains.fixed_set_angular_velocity(0);
    without.step(dt);
    const std::vector<double> u_plain = fluid.velocity();
    grains.restore(grains_start);
    fluid.set_state(u0, p0);
    const auto report = with.step(dt);
    ASSERT_EQ(report.n_outside_mesh, 0);
    if (s == 0) a = report.max_implicit_factor;
    const Vec<3> dv = grains.fixed_set_velocity(0) - vc;
    const double dw = grains.fixed_set_angular_velocity(0) - w0;
    std::vector<double> node_mass(std::size_t(m.n_nodes()), 0.0);
    const auto& eps = fluid.porosity();
    for (int e = 0; e < m.n_simplices(); ++e) {
      const auto& sx = m.simplices()[std::size_t(e)];
      double sum = 0.0;
      for (int i : sx) sum += eps[std::size_t(i)];
      for (int i : sx) node_mass[std::size_t(i)] += rho_f * m.measure(e) * (sum + eps[std::size_t(i)]) / 20.0;
    }
    const auto& u = fluid.velocity();
    Vec<3> fluid_change = Vec<3>::Zero();
    double kick_moment = 0.0;
    for (int i = 0; i < m.n_nodes(); ++i) {
      const auto k = std::size_t(i);
      const Vec<3> du(u[3 * k] - u0[3 * k], u[3 * k + 1] - u0[3 * k + 1], u[3 * k + 2] - u0[3 * k + 2]);
      const Vec<3> kick(u[3 * k] - u_plain[3 * k], u[3 * k + 1] - u_plain[3 * k + 1],
                        u[3 * k + 2] - u_plain[3 * k + 2]);
      fluid_change += node_mass[k] * du;
      kick_moment += n.dot((m.nodes()[k] - c).cross(node_mass[k] * kick));
    }
    worst = std::max(worst, (fluid_change + mass * dv - dt * load).norm() / (dt * load.norm()));
    const double taken = dt * (torque + with.fixed_fluid_torque()[0].dot(n)) - grains.fixed_set_inertia(0) * dw;
    worst_moment = std::max(worst_moment, std::abs(kick_moment - taken) / std::abs(taken));
  }
  std::printf(
      "[wheel 3D, exact momentum] max(a, b) = %.2f; worst |dP_fluid + M dv_c - dt L| / (dt |L|) = %.1e, the "
      "kick's moment about c against what the implicit drag took %.1e; w = %.3f rad/s\n",
      a, worst, worst_moment, grains.fixed_set_angular_velocity(0));
  EXPECT_GT(a, 1.0);
  EXPECT_LT(worst, 1e-10);
  EXPECT_LT(worst_moment, 1e-9);
}

// (viii) The sub-step rule's bound of (v) in 3D (review, session 19). The four spheres of (vii) (1050 and 2000
// kg/m^3: c 0.37 mm off their middle, towards the heavy pair) as a wheel free along x, y, z rotating about x,
// with `mass` 30 times its spheres' (a hub at c), in (vii)'s triply periodic cube of liquid at rest (Stokes, no
// gravity), pulled by L = (0, -3e-5, 0) N at c from rest, dt = 10 ms (a = 0.04, b = 1.35: the drag, centred on the
// spheres' middle, turns it about x), 5 steps, the rule's factor 5000: after every step the largest speed at its
// contact points, max_b |v_b| + |w| r, at most (n - 1) q, q = r_min / (factor dt), as in (v). (The derivation of
// the bound is the same in 3D: t = C / M' is normal to the axis n, a coordinate axis, so the point p = c + s_h,
// n x s_h = t, exists and |s_h| = |t|.) Measured: 0.934 n q at the first step, 0.919-0.934 over the 5 (392 to 1949
// sub-steps). Breaking it: with the bound before session 19 (fixed_sets.cpp at 4e0daad) 1.166 n q at the first step
// (314 sub-steps: fails); the bound's smaller refinements are not discriminated (lever for lever + |t|: 0.937; I'
// for J': 0.934).
TEST(WheelSubStepRule, SpeedAtItsContactPointsStaysWithinTheBoundIn3D) {
  constexpr double r3 = FourSpheresInACube::r3, dt = 0.01;
  FourSpheresInACube setup;
  const auto& m = setup.m;
  auto& fluid = setup.fluid;
  auto& grains = setup.grains;
  double grains_mass = 0.0;
  for (std::size_t b = 0; b < grains.n_bodies(); ++b) grains_mass += 1.0 / grains.bodies.inverse_mass[b];
  grains::GrainSystem<3>::FixedMotion motion;
  motion.free[0] = motion.free[1] = motion.free[2] = true;
  motion.free_rotation = true;
  motion.rotation_axis = 0;
  motion.load = Vec<3>(0.0, -3e-5, 0.0);
  motion.mass = 30.0 * grains_mass;
  grains.set_fixed_motion(0, motion);
  grains.parameters.substep_factor = 5000.0;
  CoupledParameters cp;
  cp.drag = DragLaw::di_felice;
  CoupledStepper<3> stepper(grains, fluid, m, cp);
  const double q = r3 / (grains.parameters.substep_factor * dt);
  double worst = 0.0, first = 0.0, a = 0.0, b_factor = 0.0;
  bool within = true;
  for (int s = 0; s < 5; ++s) {
    const auto report = stepper.step(dt);
    ASSERT_EQ(report.n_outside_mesh, 0);
    if (s == 0) {
      for (double beta : stepper.exchange_coefficients()) a += dt * beta / motion.mass;
      b_factor = report.max_implicit_factor;
    }
    double speed = 0.0;
    for (std::size_t b = 0; b < grains.n_bodies(); ++b)
      speed = std::max(speed, grains.bodies.v[b].norm() + grains.bodies.omega[b].norm() * r3);
    const int n = report.grains.n_substeps;
    within = within && speed <= (n - 1) * q;
    worst = std::max(worst, speed / (n * q));
    if (s == 0) first = speed / (n * q);
    std::printf(
        "[wheel 3D, sub-step rule] step %d: %d sub-steps, largest speed at its contact points %.4e m/s = %.3f n q\n",
        s + 1, n, speed, speed / (n * q));
  }
  std::printf("[wheel 3D, sub-step rule] a = %.3f, max(a, b) = %.2f at the first step; speed / (n q) %.3f at the "
              "first step, at most %.3f; w = %.3f rad/s\n",
              a, b_factor, first, worst, grains.fixed_set_angular_velocity(0));
  EXPECT_GT(b_factor, 1.0);  // the rotation's implicit part matters
  EXPECT_TRUE(within) << "a 3D wheel's speed at its contact points exceeded the sub-step rule's bound";
  EXPECT_GT(std::abs(grains.fixed_set_angular_velocity(0)), 0.1);  // it turns
}
