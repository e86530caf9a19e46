// The coupled angular balance at walls (docs/coupling.md "Free sets in a fluid", *At a wall*; issue 4's open item):
// the walls' moment fluid::Solver::torque(name, c) closes the fluid rows' angular identity where the periodic box's
// (angular_balance.hpp) had no walls. Per step, about a point c, with the walls' reactions R_i (the residuals of their
// momentum rows at the solve's field u*, the exact_momentum kick's share G_i passed on to them, the solid share's
// pressure S_i = int p phi N_i n: torque() sums (x_i - c) x (-R_i + G_i / dt + S_i)):
//   dL_fluid + dL_grains + dt T_walls(c) = C + dt (V + Pi - D)   (+ the free rows' solve residual)
// with angular_balance.hpp's parts summed over every node (the wall nodes' rows too): C the lumped masses' moment
// against the consistent ones', V the viscous rows' moment, Pi = the pressure rows' moment + sum_q r_q x F_p,q + sum_i
// r_i x S_i (the walls' solid share: its linear sum closes the pressure's), D the lumped drag's moment about the point
// grains. The kick's moment is gone: the free nodes' part and the walls' G_i sum to sum_q r_q x I_q (P1 reproduces the
// arms). Its linear sum is test_wall_kick.cpp's channel balance dP_fluid + dP_grains + dt F_walls = 0.
// The set-up: a closed box 4 m wide, 8 cells (h = 0.5 m), every side one no-slip wall "walls" (so that a corner counts
// once; Stokes, backward Euler, no gravity), the fluid at rest; four single free grains (PCM, exact_momentum,
// Schiller-Naumann, Picard) in the first layer of elements above the floor (d about h/5, rho_p = 2 rho_f), mid-box,
// thrown at four velocities, six steps of 50 ms (test_wall_cluster_kick.cpp's grains, not a cluster). The grains'
// backward-Euler impulses I_q = dt beta_q (v_q^{n+1} - v_q^n) (exact_momentum.cpp) and their P1 shares are rebuilt
// by the test (brute-force location); the kick at a free node is its shares of I_q over its lumped mass, u* = u^{n+1}
// - kick there, u^{n+1} at the walls. About two points: c = (2.1, 1.3(, 1.7)) and c' = (-3, 5(, 2)).
// Asserted (2D, 3D): the identity to 1e-10 of L = sum_q m_q |x_q - c| |v_q^0| (round-off of sums of ~1e2 terms and the
// direct solve's residual); without dt T_walls it misses by more than 1e-1 L (the walls' moment is needed); the kick's
// moment at the walls sum_i r_i x G_i > 1e-3 L (the shares reach the floor); the grains' row: what the fluid step gave
// them, dt sum_q r_q x (F_p,q + beta_q (u*(x_q) - v_q^n)) - sum_q r_q x I_q, is sum_q r_q x m_q dv_q to 1e-12 L; the
// rebuilt u*(x_q) is the stepper's to 1e-12 m/s; the linear balance to 1e-10 of sum_q m_q |v_q^0|.
// The same with every side a slip wall (its nodes keep the kick's tangential part: u* = u^{n+1} less it there; they
// pass the normal part on; the corners hold two normals, 3D edges two, corners three).
// Measured (2026-12-16, 2D / 3D; slip 2D / 3D): identity 6.0e-15 / 4.6e-13; 6.5e-13 / 4.6e-14 of L; without the walls'
// moment 2.9 / 4.9; 3.1 / 9.5; its kick part 1.8 / 11; 1.2 / 3.6; C + dt (V + Pi - D) up to 0.84 / 0.41; 1.2 / 0.58;
// grains' row 1.3e-14 / 4.6e-15; 4.3e-15 / 2.1e-15; u*(x_q) 8.9e-17 / 1.1e-18; 6.2e-17 / 9.8e-18 m/s; linear 8.7e-15 /
// 6.7e-13; 1.1e-12 / 2.8e-14. Breaking torque() fails the identity (2D / 3D, no-slip): its arm x_a + c 17 / 28 of L,
// its solid share left out 1.5e-2 / 3.5e-3, its node force's sign 5.7 / 9.9.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "angular_balance.hpp"
#include "fluid_momentum.hpp"
#include "grainflow/coupling/coupled_stepper.hpp"
#include "grainflow/mesh/mesh.hpp"
#include "node_masses.hpp"

using namespace grainflow;
using namespace grainflow::coupling;

namespace {

Eigen::Vector3d spin3(const Eigen::Matrix<double, 1, 1>& t) { return Eigen::Vector3d(0, 0, t[0]); }
Eigen::Vector3d spin3(const Eigen::Vector3d& t) { return t; }

struct Record {
  double identity = 0.0;       // worst |dL_f + dL_g + dt T_walls - predicted| of L, over the steps and centres
  double without_walls = 0.0;  // worst |dL_f + dL_g - predicted| of L
  double wall_moment = 0.0;    // largest dt |T_walls| of L
  double kick_at_walls = 0.0;  // largest |sum_i r_i x G_i| of L
  double grain_row = 0.0;      // worst |received - sum_q r_q x m_q dv_q| of L
  double share_check = 0.0;    // largest |u*(x_q) rebuilt - the stepper's| [m/s]
  double linear = 0.0;         // worst |dP_f + dP_g + dt F_walls| of sum_q m_q |v_q^0|
  double parts = 0.0;          // largest |C + dt (V + Pi - D)| of L (the discretisation's own moment)
};

template <int dim>
Vec<dim> point(double x, double y, double z) {
  Vec<dim> p;
  p[0] = x;
  p[1] = y;
  if constexpr (dim == 3) p[2] = z;
  return p;
}

template <int dim>
Record wall_balance(bool slip = false) {
  const double side = 4.0, rho_f = 1.0, rho_p = 2.0, mu = 1.0, dt = 0.05, r0 = 0.05;
  std::array<int, dim> n;
  n.fill(8);
  const auto box = mesh::structured_box<dim>(Vec<dim>::Zero(), Vec<dim>::Constant(side), n);
  const mesh::Mesh<dim> m(box.nodes(), box.simplices(), box.facets(), std::vector<int>(box.facets().size(), 1),
                          {{1, "walls"}});
  fluid::Parameters<dim> fp;
  fp.density = rho_f;
  fp.viscosity = mu;
  fp.stokes = true;
  fluid::Solver<dim> fluid(m, fp);
  if (slip)
    fluid.set_slip("walls");
  else
    fluid.set_wall("walls");

  grains::GrainSystem<dim> grains;
  grains.parameters.min_substeps = 4;
  grains.gravity = Vec<dim>::Zero();
  const std::vector<Vec<dim>> centres{point<dim>(1.83, 0.17, 1.71), point<dim>(2.08, 0.13, 1.71),
                                      point<dim>(2.08, 0.33, 1.84), point<dim>(1.63, 0.31, 1.62)};
  const std::vector<double> radii{r0, 0.8 * r0, 0.9 * r0, 0.7 * r0};
  const std::vector<Vec<dim>> velocities{point<dim>(0.5, -0.3, 0.2), point<dim>(-0.4, 0.2, 0.1),
                                         point<dim>(0.3, 0.4, -0.2), point<dim>(-0.2, -0.5, 0.3)};
  for (std::size_t q = 0; q < centres.size(); ++q) grains.add_grain(centres[q], radii[q], rho_p, 0, velocities[q]);
  CoupledParameters cp;
  cp.drag = DragLaw::schiller_naumann;
  cp.exact_momentum = true;
  cp.drag_linearisation = DragLinearisation::picard;
  CoupledStepper<dim> stepper(grains, fluid, m, cp);

  const std::size_t nq = grains.n_particles(), n_nodes = std::size_t(m.n_nodes());
  const std::vector<Vec<dim>> about{point<dim>(2.1, 1.3, 1.7), point<dim>(-3.0, 5.0, 2.0)};
  std::vector<double> scale(about.size(), 0.0);
  double momentum = 0.0;
  for (std::size_t q = 0; q < nq; ++q) {
    const double mq = grains.mass(static_cast<int>(q));
    momentum += mq * velocities[q].norm();
    for (std::size_t k = 0; k < about.size(); ++k)
      scale[k] += mq * (centres[q] - about[k]).norm() * velocities[q].norm();
  }
  const auto at = [](const std::vector<double>& f, std::size_t i) {
    return Vec<dim>(Eigen::Map<const Vec<dim>>(&f[dim * i]));
  };
  // the walls' facets: the solid share's pressure int p phi N_i n per node (exact P1 triple products on a (dim -
  // 1)-simplex, k = dim - 1: int N_a N_b N_c = |f| k! (1 + d_ab)(1 + d_bc + d_ac) / (k + 3)!)
  const std::vector<int> wall_facets = m.facets_of("walls");
  const double triple = dim == 2 ? 1.0 / 24.0 : 2.0 / 120.0;
  Record rec;
  for (int s = 0; s < 6; ++s) {
    const std::vector<double> u0 = fluid.velocity();
    std::vector<Vec<dim>> v0;
    for (std::size_t q = 0; q < nq; ++q) v0.push_back(grains.particle_velocity(static_cast<int>(q)));
    const CoupledReport report = stepper.step(dt);
    EXPECT_EQ(report.n_outside_mesh, 0);
    EXPECT_EQ(report.n_porosity_clamps, 0);
    const auto& beta = stepper.exchange_coefficients();
    const auto& xq = stepper.fluid_step_centres();
    const auto& fpq = stepper.pressure_force();
    const auto& ug = stepper.fluid_velocity_at_grains();
    const auto& given = stepper.boundary_impulse();
    EXPECT_EQ(given.size(), dim * n_nodes);
    if (given.size() != dim * n_nodes) return rec;
    const std::vector<double>& u1 = fluid.velocity();
    const std::vector<double>& p = fluid.pressure();
    const std::vector<double>& eps = fluid.porosity();
    const auto masses = test::node_masses(m, eps, rho_f);
    // the impulses, their P1 shares, the kick at the free nodes and u*
    std::vector<Vec<dim>> impulse(nq), dv(nq);
    std::vector<std::vector<std::pair<std::size_t, double>>> shares(nq);
    std::vector<double> spread(dim * n_nodes, 0.0);
    for (std::size_t q = 0; q < nq; ++q) {
      dv[q] = grains.particle_velocity(static_cast<int>(q)) - v0[q];
      impulse[q] = dt * beta[q] * dv[q];
      for (int e = 0; e < m.n_simplices() && shares[q].empty(); ++e) {
        const auto& sx = m.simplices()[std::size_t(e)];
        Eigen::Matrix<double, dim, dim> J;
        for (int k = 0; k < dim; ++k)
          J.col(k) = m.nodes()[std::size_t(sx[std::size_t(k + 1)])] - m.nodes()[std::size_t(sx[0])];
        const Vec<dim> l = J.inverse() * Vec<dim>(xq[q] - m.nodes()[std::size_t(sx[0])]);
        if (1.0 - l.sum() < -1e-12 || l.minCoeff() < -1e-12) continue;
        for (int a = 0; a <= dim; ++a)
          shares[q].emplace_back(std::size_t(sx[std::size_t(a)]), a == 0 ? 1.0 - l.sum() : l[a - 1]);
      }
      EXPECT_FALSE(shares[q].empty()) << "grain " << q;
      for (const auto& [i, w] : shares[q])
        for (int k = 0; k < dim; ++k) spread[dim * i + std::size_t(k)] += w * impulse[q][k];
    }
    // a node with a velocity condition passes on its share along its prescribed directions (a wall node all of it, a
    // slip node its normal part: test_wall_cluster_kick.cpp) and keeps the rest as a velocity change
    std::vector<double> us = u1;
    for (std::size_t i = 0; i < n_nodes; ++i) {
      Eigen::Matrix<double, dim, dim> frame;
      const int held = fluid.velocity_constraint(static_cast<int>(i), frame);
      Vec<dim> kept = at(spread, i);
      for (int k = 0; k < held; ++k) kept -= frame.col(k).dot(at(spread, i)) * frame.col(k);
      for (int k = 0; k < dim; ++k) us[dim * i + std::size_t(k)] -= kept[k] / masses[i];
    }
    for (std::size_t q = 0; q < nq; ++q) {
      Vec<dim> uq = Vec<dim>::Zero();
      for (const auto& [i, w] : shares[q]) uq += w * at(us, i);
      rec.share_check = std::max(rec.share_check, (uq - ug[q]).norm());
    }
    // the solid share's pressure per wall node
    std::vector<Vec<dim>> solid(n_nodes, Vec<dim>::Zero());
    for (int f : wall_facets) {
      double area = 0.0;
      const Vec<dim> normal = m.facet_normal(f, &area);
      const auto& fc = m.facets()[std::size_t(f)];
      for (int a = 0; a < dim; ++a)
        for (int b = 0; b < dim; ++b)
          for (int c = 0; c < dim; ++c) {
            const double w = area * triple * (1.0 + (a == b)) * (1.0 + (b == c) + (a == c));
            solid[std::size_t(fc[std::size_t(a)])] +=
                w * p[std::size_t(fc[std::size_t(b)])] * (1.0 - eps[std::size_t(fc[std::size_t(c)])]) * normal;
          }
    }
    for (std::size_t k = 0; k < about.size(); ++k) {
      const Vec<dim>& c = about[k];
      std::vector<Vec<dim>> arm(n_nodes);
      for (std::size_t a = 0; a < n_nodes; ++a) arm[a] = m.nodes()[a] - c;
      const test::RowMoments rows = test::row_moments<dim>(m, fluid, stepper, rho_f, arm, u0, us);
      Eigen::Vector3d dl_fluid = Eigen::Vector3d::Zero(), solid_moment = Eigen::Vector3d::Zero(),
                      kick_at_walls = Eigen::Vector3d::Zero();
      for (std::size_t a = 0; a < n_nodes; ++a) {
        dl_fluid += masses[a] * test::moment(arm[a], Vec<dim>(at(u1, a) - at(u0, a)));
        solid_moment += test::moment(arm[a], solid[a]);
        kick_at_walls += test::moment(arm[a], at(given, a));
      }
      Eigen::Vector3d gave = Eigen::Vector3d::Zero(), grain_pressure = Eigen::Vector3d::Zero(),
                      grain_drag = Eigen::Vector3d::Zero(), dl_grains = Eigen::Vector3d::Zero();
      for (std::size_t q = 0; q < nq; ++q) {
        const Vec<dim> rq = xq[q] - c;
        grain_pressure += test::moment(rq, fpq[q]);
        grain_drag += test::moment(rq, Vec<dim>(beta[q] * (ug[q] - v0[q])));
        gave -= test::moment(rq, impulse[q]);
        dl_grains += grains.mass(static_cast<int>(q)) * test::moment(rq, dv[q]);
      }
      gave += dt * (grain_pressure + grain_drag);
      const Eigen::Vector3d walls = dt * spin3(fluid.torque("walls", c));
      const Eigen::Vector3d predicted = (rows.lumped - rows.consistent) + dt * rows.viscous +
                                        dt * (rows.pressure + grain_pressure + solid_moment) +
                                        dt * (rows.drag + grain_drag);
      const double L = scale[k];
      rec.identity = std::max(rec.identity, (dl_fluid + gave + walls - predicted).norm() / L);
      rec.without_walls = std::max(rec.without_walls, (dl_fluid + gave - predicted).norm() / L);
      rec.wall_moment = std::max(rec.wall_moment, walls.norm() / L);
      rec.kick_at_walls = std::max(rec.kick_at_walls, kick_at_walls.norm() / L);
      rec.grain_row = std::max(rec.grain_row, (gave - dl_grains).norm() / L);
      rec.parts = std::max(rec.parts, predicted.norm() / L);
    }
    Vec<dim> dp_grains = Vec<dim>::Zero();
    for (std::size_t q = 0; q < nq; ++q) dp_grains += grains.mass(static_cast<int>(q)) * dv[q];
    const Vec<dim> dp = test::fluid_momentum_change<dim>(m, rho_f, eps, u1, u0);
    rec.linear = std::max(rec.linear, (dp + dp_grains + dt * fluid.force("walls")).norm() / momentum);
  }
  return rec;
}

void check(const Record& r, const char* name) {
  EXPECT_LT(r.identity, 1e-10);
  EXPECT_GT(r.without_walls, 1e-1);
  EXPECT_GT(r.kick_at_walls, 1e-3);
  EXPECT_LT(r.grain_row, 1e-12);
  EXPECT_LT(r.share_check, 1e-12);
  EXPECT_LT(r.linear, 1e-10);
  std::printf(
      "[grains at a wall, %s] identity with the walls' moment %.1e of L (without it %.2g; the walls' moment dt |T| up "
      "to %.2g, its kick part %.2g; C + dt (V + Pi - D) up to %.2g); grains' row %.1e; u*(x_q) %.1e m/s; linear %.1e\n",
      name, r.identity, r.without_walls, r.wall_moment, r.kick_at_walls, r.parts, r.grain_row, r.share_check, r.linear);
}

}  // namespace

TEST(WallAngularBalance, TheWallsMomentClosesTheAngularIdentity2D) { check(wall_balance<2>(), "2D"); }

TEST(WallAngularBalance, TheWallsMomentClosesTheAngularIdentity3D) { check(wall_balance<3>(), "3D"); }

// Slip walls: their nodes keep the kick's tangential part (u* there is u^{n+1} less it) and pass its normal part on;
// their rows' tangential part is solved, the normal part's residual is the reaction.
TEST(WallAngularBalance, TheSlipWallsMomentClosesTheAngularIdentity2DAnd3D) {
  check(wall_balance<2>(true), "2D slip");
  check(wall_balance<3>(true), "3D slip");
}
