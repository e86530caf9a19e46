// exact_momentum's kick for a free cluster next to a no-slip wall (CoupledParameters::exact_momentum; docs/coupling.md
// "How momentum is exchanged", *A free cluster's rotation* and *At a wall*; session 27, helper H7; rebooked session
// 28). Since session 28 a free cluster's step is the exact backward Euler of its generalised mass (hold_forces,
// GrainSystem::implicit_cluster; test_cluster_rotation.cpp) and the kick returns what it took from the drag, I_q = dt
// beta_q (dv_b + dw_b x r_q), r_q = x_q - x_b^n (session 27's was a turn about the grains' beta-weighted centre
// returning Q = dt (a T_h - s x dv_b)); the stepper's held torque bodies.torque is the fluid's T_F itself. Since
// session 25 a node with a velocity condition keeps it and its share of the kick goes to its boundary's force
// (test_wall_kick.cpp). Here the cluster's grains lie in the first layer of elements above a no-slip floor, so that
// their node shares reach the floor's nodes, and the turn's impulses meet that rule. What must hold, per step:
//   (a) the floor's nodes keep their velocity (0; the turn must not move them either), to 1e-12 m/s (a slip floor:
//       u . n = 0, the kick's normal part passed on, its tangential part kept; the third test);
//   (b) what the floor took, stepper.boundary_impulse(), is exactly the floor nodes' shares of the impulses I_q
//       rebuilt by the test (P1 weights at x_q, brute force), the turn's included, to 1e-12 of the kick's largest
//       node impulse (round-off of a few sums);
//   (c) the cluster's angular row about x_b^n: the fluid step gave it dt T_F = dt sum_q r_q x (F_p,q + beta_q (u*(x_q)
//       - v_q^n)) (u* the solve's field, stepper.fluid_velocity_at_grains), the stepper's held torque (asserted), and
//       in 2D the cluster took I dw = dt T_F - sum_q r_q x I_q (its row of A over the sub-steps; in 3D the explicit
//       gyroscopic term and the world inertia's turn over the four sub-steps move it: test_cluster_rotation.cpp
//       checks it with one sub-step), and the kick's moment splits as sum_q r_q x I_q = sum_{free a} r_a x K_a +
//       sum_{floor i} r_i x G_i, K_a the free nodes' kick, G_i = boundary_impulse (sum_a s_qa r_a = r_q: P1 reproduces
//       the arms), so the floor takes sum_i r_i x G_i of the moment the kick cannot give its held nodes; asserted to
//       1e-10 of I |w_0| (algebraic identities: a few sums at round-off ~1e-15 and the solve's 1e-12 residual; the
//       same tolerance as test_angular_balance_ocm_pc.cpp's identities);
//   (d) the linear balance with the walls' force: dP_fluid + m dv_b + dt (F_bottom + F_top) = 0 (test_wall_kick.cpp's
//       channel balance), to 1e-10 of m |v_0|.
// The fluid's own angular rows at the floor (its reactions' moment) are not checked: fluid::Solver gives the
// boundary's force only (force(name)), no per-node reaction or moment.
// The set-up: a channel 4 m wide, 8 cells (h = 0.5 m; Stokes, backward Euler, no gravity), periodic in x (and z), a
// no-slip floor and a wall lid, the fluid at rest; one free cluster of four grains (d about h/5, rho_p = 2 rho_f: a =
// beta dt / m about 40, stiff), mid-channel in x (and z) so that no share reaches a periodic node, 0.1 to 0.4 m above
// the floor, thrown at (0.5, -0.3(, 0.2)) m/s and spun at 5 rad/s (2D: an L; 3D: four spheres not in a line), six steps
// of 50 ms.
// Measured (2026-12-16, session 28, 2D / 3D): a = 63 / 61; the kick's turn's moment 55 / 74 of I |w_0|, the floor's
// moment 24 / 58, its turn part 8.9 / 34 (asserted > 1e-2: the turn reaches the floor; the turn's moment asserted >
// 1e-1); floor |u| 0 m/s; boundary impulse against the shares 1.4e-16 / 1.6e-16; the cluster row (2D) 7.4e-15; split
// 1.6e-15 / 1.4e-14; dt T_F against the held torque 3.2e-15 / 9.6e-15; linear 7.9e-14 / 9.8e-14 of m |v_0|. A slip
// floor: |u . n| 1.5e-24 / 7.2e-26 m/s, boundary impulse against the normal parts of the shares 5.0e-17 / 1.1e-16, the
// floor's moment 3.3 / 30 (the turn's part 5.3 / 20), cluster row 2.7e-14, split 6.0e-15 / 4.8e-15, linear 4.0e-12 /
// 1.4e-13. In the test, the impulses without the turn (the fourth test): boundary impulse 0.99 / 0.83, cluster row 55
// (2D). (Session 27's figures, with its turn about x_beta: docs/coupling.md's history.)
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <vector>

#include "angular_balance.hpp"
#include "fluid_momentum.hpp"
#include "grainflow/coupling/coupled_stepper.hpp"
#include "grainflow/mesh/mesh.hpp"

using namespace grainflow;
using namespace grainflow::coupling;

namespace {

struct WallClusterRecord {
  double wall_velocity = 0.0;      // (a) largest |u| at the floor's nodes [m/s]
  double given_mismatch = 0.0;     // (b) largest |G_stepper - G_test| of the largest node impulse
  double cluster_row = 0.0;        // (c) 2D: worst |dt T_F - sum r_q x I_q - I dw| of I |w_0|
  double split = 0.0;              // (c) worst |sum r_q x I_q - (free nodes' + floor's moments)| of I |w_0|
  double torque_row = 0.0;         // worst |dt T_F (the test's) - dt bodies.torque| of I |w_0|
  double linear = 0.0;             // (d) worst |dP_fluid + m dv_b + dt F_walls| of m |v_0|
  double floor_moment = 0.0;       // largest |sum_i r_i x G_i| of I |w_0|
  double floor_turn_moment = 0.0;  // largest |the turn's part of it| of I |w_0|
  double q = 0.0;                  // largest |sum r_q x dt beta_q dw x r_q| of I |w_0| (the kick's turn)
  double stiffness = 0.0;          // largest a
};

template <int dim>
WallClusterRecord wall_cluster(bool slip = false, bool with_turn_in_test = true) {
  using Spin = typename Dim<dim>::Spin;
  const double side = 4.0, rho_f = 1.0, rho_p = 2.0, mu = 1.0, dt = 0.05, r0 = 0.05;
  std::array<int, dim> n;
  n.fill(8);
  const auto m = mesh::structured_box<dim>(Vec<dim>::Zero(), Vec<dim>::Constant(side), n);
  fluid::Parameters<dim> fp;
  fp.density = rho_f;
  fp.viscosity = mu;
  fp.stokes = true;
  fluid::Solver<dim> fluid(m, fp);
  fluid.set_periodic("left", "right", side * Vec<dim>::Unit(0));
  if constexpr (dim == 3) fluid.set_periodic("back", "front", side * Vec<dim>::Unit(2));
  if (slip)
    fluid.set_slip("bottom");
  else
    fluid.set_wall("bottom");
  fluid.set_wall("top");

  grains::GrainSystem<dim> grains;
  grains.parameters.min_substeps = 4;
  grains::PeriodicBox<dim> box;
  box.axis[0] = true;
  if constexpr (dim == 3) box.axis[2] = true;
  box.lo = Vec<dim>::Zero();
  box.hi = Vec<dim>::Constant(side);
  auto point = [](double x, double y, double z) {
    Vec<dim> p;
    p[0] = x;
    p[1] = y;
    if constexpr (dim == 3) p[2] = z;
    return p;
  };
  std::vector<Vec<dim>> centres{point(1.83, 0.17, 1.71), point(2.08, 0.13, 1.71), point(2.08, 0.33, 1.84),
                                point(1.63, 0.31, 1.62)};
  const std::vector<double> radii{r0, 0.8 * r0, 0.9 * r0, 0.7 * r0};
  const Vec<dim> v_0 = point(0.5, -0.3, 0.2);
  const int body = grains.add_cluster(centres, radii, rho_p, 0, v_0);
  const auto b = std::size_t(body);
  Spin w_0;
  if constexpr (dim == 2)
    w_0 = Spin::Constant(5.0);
  else
    w_0 = Spin(1.0, 2.0, 2.0) * 5.0 / 3.0;
  grains.bodies.omega[b] = w_0;
  grains.set_periodic(box);
  CoupledParameters cp;
  cp.drag = DragLaw::schiller_naumann;
  cp.exact_momentum = true;
  cp.drag_linearisation = DragLinearisation::picard;
  CoupledStepper<dim> stepper(grains, fluid, m, cp);

  const double mass = 1.0 / grains.bodies.inverse_mass[b];
  double l0 = 0.0;
  if constexpr (dim == 2) {
    l0 = std::abs(w_0[0]) / grains.bodies.inverse_inertia[b][0];
  } else {
    const Eigen::Matrix3d rot = grains.bodies.q[b].toRotationMatrix();
    l0 = (rot * (rot.transpose() * w_0).cwiseQuotient(grains.bodies.inverse_inertia[b])).norm();
  }
  const std::vector<int> bottom = m.nodes_of("bottom");
  // per node its velocity condition's prescribed directions (fluid::Solver::velocity_constraint, after the first step)
  std::vector<int> held(std::size_t(m.n_nodes()), 0);
  std::vector<Eigen::Matrix<double, dim, dim>> frames(std::size_t(m.n_nodes()));
  const std::vector<int> source = fluid.periodic_sources();
  const auto at = [](const std::vector<double>& f, std::size_t i) {
    return Vec<dim>(Eigen::Map<const Vec<dim>>(&f[dim * i]));
  };
  WallClusterRecord rec;
  const std::size_t nq = grains.n_particles();
  for (int s = 0; s < 6; ++s) {
    const Vec<dim> xb = grains.bodies.x[b], v_start = grains.bodies.v[b];
    const Spin w_start = grains.bodies.omega[b];
    const std::vector<double> u0 = fluid.velocity();
    std::vector<Vec<dim>> v0;
    for (std::size_t q = 0; q < nq; ++q) v0.push_back(grains.particle_velocity(static_cast<int>(q)));
    const CoupledReport report = stepper.step(dt);
    EXPECT_EQ(report.n_outside_mesh, 0);
    EXPECT_EQ(report.n_porosity_clamps, 0);
    for (int i = 0; i < m.n_nodes(); ++i) held[std::size_t(i)] = fluid.velocity_constraint(i, frames[std::size_t(i)]);
    rec.stiffness = std::max(rec.stiffness, report.max_implicit_factor);
    const Vec<dim> dv = grains.bodies.v[b] - v_start;
    const Spin dw = grains.bodies.omega[b] - w_start;
    Eigen::Vector3d held_torque = Eigen::Vector3d::Zero();  // dt T_F, the stepper's held torque (bodies.torque)
    if constexpr (dim == 2)
      held_torque.z() = dt * grains.bodies.torque[b][0];
    else
      held_torque = dt * grains.bodies.torque[b];
    const auto& beta = stepper.exchange_coefficients();
    const auto& xq = stepper.fluid_step_centres();
    const auto& fpq = stepper.pressure_force();
    const auto& ug = stepper.fluid_velocity_at_grains();
    // the kick's impulses I_q = dt beta_q (dv_b + dw_b x r_q), r_q = x_q - x_b^n (test_cluster_rotation.cpp), the turn
    // dt beta_q dw_b x r_q left out with with_turn_in_test = false
    std::vector<Vec<dim>> impulse(nq), turn_impulse(nq);
    Eigen::Vector3d turn_moment = Eigen::Vector3d::Zero();
    for (std::size_t q = 0; q < nq; ++q) {
      turn_impulse[q] = dt * beta[q] * Dim<dim>::spin_cross(dw, Vec<dim>(xq[q] - xb));
      impulse[q] = dt * beta[q] * dv + (with_turn_in_test ? turn_impulse[q] : Vec<dim>::Zero());
      turn_moment += test::moment(Vec<dim>(xq[q] - xb), turn_impulse[q]);
    }
    rec.q = std::max(rec.q, turn_moment.norm() / l0);
    // the impulses over the P1 shares at x_q (the grains are mid-channel: no periodic node among them)
    const auto nodes_n = std::size_t(m.n_nodes());
    std::vector<double> spread(dim * nodes_n, 0.0), spread_turn(dim * nodes_n, 0.0);
    for (std::size_t q = 0; q < nq; ++q) {
      int found = 0;
      for (int e = 0; e < m.n_simplices() && !found; ++e) {
        const auto& sx = m.simplices()[std::size_t(e)];
        Eigen::Matrix<double, dim, dim> J;
        for (int k = 0; k < dim; ++k)
          J.col(k) = m.nodes()[std::size_t(sx[std::size_t(k + 1)])] - m.nodes()[std::size_t(sx[0])];
        const Vec<dim> l = J.inverse() * Vec<dim>(xq[q] - m.nodes()[std::size_t(sx[0])]);
        if (1.0 - l.sum() < -1e-12 || l.minCoeff() < -1e-12) continue;
        found = 1;
        for (int a = 0; a <= dim; ++a) {
          const double w = a == 0 ? 1.0 - l.sum() : l[a - 1];
          const auto i = std::size_t(sx[std::size_t(a)]);
          for (int k = 0; k < dim; ++k) {
            spread[dim * i + std::size_t(k)] += w * impulse[q][k];
            spread_turn[dim * i + std::size_t(k)] += w * turn_impulse[q][k];
          }
        }
      }
      EXPECT_EQ(found, 1) << "grain " << q;
    }
    const auto& given = stepper.boundary_impulse();
    EXPECT_EQ(given.size(), dim * nodes_n);
    if (given.size() != dim * nodes_n) return rec;
    const auto& u = fluid.velocity();
    double largest_node = 0.0;
    for (std::size_t i = 0; i < nodes_n; ++i) largest_node = std::max(largest_node, at(spread, i).norm());
    Eigen::Vector3d kicked = Eigen::Vector3d::Zero(), free_moment = Eigen::Vector3d::Zero(),
                    floor_moment = Eigen::Vector3d::Zero(), floor_turn = Eigen::Vector3d::Zero();
    // a node with a velocity condition passes on the part of its share along its prescribed directions (a wall node
    // all of it, a slip node its normal part) and keeps the rest
    const auto passed = [&](std::size_t i, const Vec<dim>& v) {
      if (held[i] == dim) return v;
      Vec<dim> along = Vec<dim>::Zero();
      for (int k = 0; k < held[i]; ++k) along += frames[i].col(k).dot(v) * frames[i].col(k);
      return along;
    };
    for (std::size_t i = 0; i < nodes_n; ++i) {
      const Vec<dim> arm = m.nodes()[i] - xb, to_floor = passed(i, at(spread, i));
      rec.given_mismatch = std::max(rec.given_mismatch, (at(given, i) - to_floor).norm() / largest_node);
      floor_moment += test::moment(arm, at(given, i));
      floor_turn += test::moment(arm, passed(i, at(spread_turn, i)));
      free_moment += test::moment(arm, Vec<dim>(at(spread, i) - to_floor));
    }
    for (int i : bottom) {
      if (source[std::size_t(i)] >= 0) continue;  // a periodic image: its source's velocity
      const auto k = std::size_t(i);
      EXPECT_GE(held[k], 1);
      for (int c = 0; c < held[k]; ++c)
        rec.wall_velocity = std::max(rec.wall_velocity, std::abs(frames[k].col(c).dot(at(u, k))));
    }
    Eigen::Vector3d gave = Eigen::Vector3d::Zero();  // dt T_F about x_b
    for (std::size_t q = 0; q < nq; ++q) {
      gave += dt * test::moment(Vec<dim>(xq[q] - xb), Vec<dim>(fpq[q] + beta[q] * (ug[q] - v0[q])));
      kicked += test::moment(Vec<dim>(xq[q] - xb), impulse[q]);
    }
    // the stepper's held torque is T_F itself (no factor: the cluster's step solves with its generalised mass), the
    // test's dt T_F to round-off; 2D: what the cluster received, dt T_F - sum_q r_q x I_q, is I dw (its row of A summed
    // over the sub-steps; 3D's explicit gyroscopic term and the world inertia's turn over the four sub-steps move it)
    rec.torque_row = std::max(rec.torque_row, (gave - held_torque).norm() / l0);
    if constexpr (dim == 2)
      rec.cluster_row =
          std::max(rec.cluster_row, std::abs(gave.z() - kicked.z() - dw[0] / grains.bodies.inverse_inertia[b][0]) / l0);
    rec.split = std::max(rec.split, (kicked - free_moment - floor_moment).norm() / l0);
    rec.floor_moment = std::max(rec.floor_moment, floor_moment.norm() / l0);
    rec.floor_turn_moment = std::max(rec.floor_turn_moment, floor_turn.norm() / l0);
    const Vec<dim> dp = test::fluid_momentum_change<dim>(m, rho_f, fluid.porosity(), u, u0);
    const Vec<dim> walls = dt * (fluid.force("bottom") + fluid.force("top"));
    rec.linear = std::max(rec.linear, (dp + mass * dv + walls).norm() / (mass * v_0.norm()));
  }
  return rec;
}

void check(const WallClusterRecord& r, const char* name) {
  EXPECT_GT(r.stiffness, 10.0);
  EXPECT_GT(r.q, 1e-1);                  // the cluster's rotational part is there
  EXPECT_GT(r.floor_turn_moment, 1e-2);  // and its turn reaches the floor's nodes
  EXPECT_LT(r.wall_velocity, 1e-12);     // (a)
  EXPECT_LT(r.given_mismatch, 1e-12);    // (b)
  EXPECT_LT(r.cluster_row, 1e-10);       // (c)
  EXPECT_LT(r.split, 1e-10);             // (c)
  EXPECT_LT(r.torque_row, 1e-10);        // (c)
  EXPECT_LT(r.linear, 1e-10);            // (d)
  std::printf(
      "[cluster at a wall, %s] a %.1f, the turn's moment %.3g, the floor's moment %.3g (its turn part %.3g) of I "
      "|w_0|; floor |u| "
      "%.1e m/s, boundary impulse vs the shares %.1e, cluster row %.1e, split %.1e, dt T_F vs the held %.1e (of I "
      "|w_0|), "
      "linear %.1e of m |v_0|\n",
      name, r.stiffness, r.q, r.floor_moment, r.floor_turn_moment, r.wall_velocity, r.given_mismatch, r.cluster_row,
      r.split, r.torque_row, r.linear);
}

}  // namespace

TEST(WallClusterKick, TheFloorTakesTheTurnsShareAndTheClusterRowCloses2D) { check(wall_cluster<2>(), "2D"); }

TEST(WallClusterKick, TheFloorTakesTheTurnsShareAndTheClusterRowCloses3D) { check(wall_cluster<3>(), "3D"); }

// A slip floor: its nodes keep u . n = 0 and pass on the normal part of their shares of the kick, the turn's included;
// the tangential part stays in the fluid.
TEST(WallClusterKick, ASlipFloorTakesTheTurnsNormalShare2DAnd3D) {
  check(wall_cluster<2>(true), "2D slip");
  check(wall_cluster<3>(true), "3D slip");
}

// The test's own rebuild without the turn sees a floor impulse other than the stepper's (the turn's share of the floor
// is in boundary_impulse) and an open cluster row (by Q).
TEST(WallClusterKick, WithoutTheTurnTheFloorsImpulseAndTheClusterRowDoNotClose) {
  const WallClusterRecord r2 = wall_cluster<2>(false, false), r3 = wall_cluster<3>(false, false);
  EXPECT_GT(r2.given_mismatch, 1e-3);
  EXPECT_GT(r3.given_mismatch, 1e-3);
  EXPECT_GT(r2.cluster_row, 1e-2);  // (2D only: 3D has no cluster row, the wall's impulse sees it)
  std::printf(
      "[cluster at a wall, the test's kick without the turn] boundary impulse vs the shares %.2e / %.2e, "
      "cluster row %.2e (2D)\n",
      r2.given_mismatch, r3.given_mismatch, r2.cluster_row);
}
