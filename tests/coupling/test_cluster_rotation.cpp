// The implicit rotation of a free rigid cluster in a fluid (hold_forces, GrainSystem::implicit_cluster;
// docs/coupling.md, "A free cluster's rotation"; session 28, issue 4). A free body of several grains at arms r_q from
// its centre of mass takes the drag beta_q (u_q - v - w x r_q) on each grain; its backward Euler is the generalised
// mass A = M + theta dt K, K = sum_q beta_q J_q^T J_q, J_q = [1, -[r_q]x] (2D: J_q dV = dv + dw e_z x r_q), whose cross
// block -[s]x, s = sum_q beta_q r_q, is nonzero for grains of different radii (their betas differ: the beta-weighted
// centre is not the mass centre). The step is A dV = dt (G + F(V^n), T(V^n) - w x I w) + sum J_c^T P_c, F and T the
// fluid's force and torque on the cluster at the step's start velocities (stepper.fluid_force, the grains' arms), G its
// weight, P_c the contacts' impulses. What must hold:
//   (a) a cluster of three grains of different radii (C != 0) thrown and spun in a quiescent liquid with stiff drag
//       (a = dt sum beta / m about 10 to 30), three steps, one sub-step each: (v, w)^{n+1} - (v, w)^n equals the
//       solve of the test's own (dim + n_spin)-square A built from the stepper's betas, the grains' arms and the
//       body's mass and world inertia at the step's start, to 1e-12 of |dV| (round-off of a 3x3 or 6x6 solve: the
//       stepper's is another factorisation of the same system). On main (the torque divided by 1 + a, the
//       translation's factor) it fails by O(1) (measured below);
//   (b) the same clusters with exact_momentum, OCM and PCM: the kick returns dt beta_q (dv + dw x r_q) at grain q, the
//       linear balance dP_fluid + m dv = 0 to 1e-10 of m |v_0| (test_momentum.cpp's) and the angular identity about
//       x_b^n, R = dL_fluid + (what the cluster received: dt T_F - sum_q r_q x I_q) = C + dt (V + Pi - D) + K
//       (test::angular_parts, test_angular_balance_ocm_pc.cpp's file comment), to 1e-9 of I |w_0| (its identities'
//       tolerance), and what the cluster received is its angular momentum change I^n dw - dt (gyroscopic term) to
//       1e-12 of I |w_0| (one sub-step: A's rotation row);
//   (c) contacts see the same generalised mass: the 2D and 3D clusters thrown against a fixed grain within the
//       alert distance (one contact, friction on), one sub-step: A dV = dt (G + F, T - w x I w) + J_c^T P with the
//       contact's impulse P (world frame, at its arm from the centre of mass), to 1e-12 of |dV| (the solver's
//       converged P, whatever it is, must move the cluster through A); and a cluster resting on a fixed grain
//       floor under gravity in the liquid stays at rest (|v| + |w| R below 1e-9 m/s over 20 steps).
// Measured (2026-12-16, this build): in the file's tests' printouts (the figures quoted in docs/coupling.md).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "angular_balance.hpp"
#include "fluid_momentum.hpp"
#include "grainflow/coupling/coupled_stepper.hpp"
#include "periodic_liquid.hpp"

using namespace grainflow;
using namespace grainflow::coupling;

namespace {

constexpr double rho_f = 1000.0;

template <int dim>
struct ClusterCase {
  std::vector<Vec<dim>> centres;
  std::vector<double> radii;
  double density, mu;
  Vec<dim> v;
  typename Dim<dim>::Spin w;
  double side;
  int cells;
};

// Three disks of radii 0.3, 0.15 and 0.2 mm in an L in a 2 cm box of 16^2 cells (mu 0.1 Pa s: a about 30 at 5 ms);
// three spheres of 0.5, 0.3 and 0.4 mm bent in a 1.6 cm cube of 8^3 cells (mu 0.1: a about 10).
ClusterCase<2> case2() {
  const Vec<2> at(0.43 * 0.02, 0.52 * 0.02);
  return {{at, at + Vec<2>(6e-4, 0.0), at + Vec<2>(6e-4, 5e-4)},
          {3e-4, 1.5e-4, 2e-4},
          1500.0,
          0.1,
          Vec<2>(0.02, -0.01),
          Dim<2>::Spin::Constant(30.0),
          0.02,
          16};
}
ClusterCase<3> case3() {
  const Vec<3> at(0.44 * 0.016, 0.52 * 0.016, 0.5 * 0.016 + 3.7e-4);
  return {{at, at + Vec<3>(1.0e-3, 0.0, 0.0), at + Vec<3>(1.0e-3, 8e-4, 3e-4)},
          {5e-4, 3e-4, 4e-4},
          1500.0,
          0.1,
          Vec<3>(0.01, -0.005, 0.004),
          Eigen::Vector3d(1.0, 2.0, 2.0) * 20.0 / 3.0,
          0.016,
          8};
}

// The body's inertia in the world frame (2D: 1x1).
template <int dim>
Eigen::Matrix<double, Dim<dim>::n_spin, Dim<dim>::n_spin> world_inertia(const grains::GrainSystem<dim>& g,
                                                                        std::size_t b) {
  if constexpr (dim == 2) {
    return Eigen::Matrix<double, 1, 1>::Constant(1.0 / g.bodies.inverse_inertia[b][0]);
  } else {
    const Eigen::Matrix3d r = g.bodies.q[b].toRotationMatrix();
    return r * g.bodies.inverse_inertia[b].cwiseInverse().asDiagonal() * r.transpose();
  }
}

// The state of body b at a step's start that the test's solve needs.
template <int dim>
struct Start {
  using Spin = typename Dim<dim>::Spin;
  Vec<dim> x, v;
  Spin w;
  double mass;
  Eigen::Matrix<double, Dim<dim>::n_spin, Dim<dim>::n_spin> inertia;
};

template <int dim>
Start<dim> start_of(const grains::GrainSystem<dim>& g, std::size_t b) {
  return {g.bodies.x[b], g.bodies.v[b], g.bodies.omega[b], 1.0 / g.bodies.inverse_mass[b], world_inertia<dim>(g, b)};
}

// J_q: the velocity at arm r of the rigid motion (v, w), as a dim x (dim + n_spin) matrix.
template <int dim>
Eigen::Matrix<double, dim, dim + Dim<dim>::n_spin> rigid_jacobian(const Vec<dim>& r) {
  constexpr int ns = Dim<dim>::n_spin;
  Eigen::Matrix<double, dim, dim + ns> j = Eigen::Matrix<double, dim, dim + ns>::Zero();
  j.template leftCols<dim>().setIdentity();
  for (int k = 0; k < ns; ++k)
    j.col(dim + k) = Dim<dim>::spin_cross(typename Dim<dim>::Spin(Dim<dim>::Spin::Unit(k)), r);
  return j;
}

// The test's own backward Euler: A = M + dt sum_q beta_q J_q^T J_q over body b's grains, rhs = dt (m g + sum F_q, sum
// r_q x F_q + tau_q - w x I w) + `contact` (a generalised impulse), dV = A^-1 rhs; the stepper's betas, forces and
// the grains' centres of its fluid step.
template <int dim>
Eigen::Matrix<double, dim + Dim<dim>::n_spin, 1> expected_change(
    const grains::GrainSystem<dim>& g, const CoupledStepper<dim>& stepper, std::size_t b, const Start<dim>& s,
    double dt, const Eigen::Matrix<double, dim + Dim<dim>::n_spin, 1>& contact, double* cross_norm = nullptr) {
  constexpr int ns = Dim<dim>::n_spin, n = dim + ns;
  using Spin = typename Dim<dim>::Spin;
  Eigen::Matrix<double, n, n> a = Eigen::Matrix<double, n, n>::Zero();
  a.template topLeftCorner<dim, dim>() = s.mass * Eigen::Matrix<double, dim, dim>::Identity();
  a.template bottomRightCorner<ns, ns>() = s.inertia;
  Eigen::Matrix<double, n, 1> rhs = Eigen::Matrix<double, n, 1>::Zero();
  rhs.template head<dim>() = dt * s.mass * g.gravity;
  const auto& beta = stepper.exchange_coefficients();
  const auto& xq = stepper.fluid_step_centres();
  const auto& force = stepper.fluid_force();
  const auto& torque = stepper.fluid_torque();
  Eigen::Matrix<double, n, n> k = Eigen::Matrix<double, n, n>::Zero();
  for (std::size_t q = 0; q < g.n_particles(); ++q) {
    if (std::size_t(g.particles.body[q]) != b) continue;
    const Vec<dim> r = xq[q] - s.x;
    const auto j = rigid_jacobian<dim>(r);
    k += beta[q] * j.transpose() * j;
    rhs.template head<dim>() += dt * force[q];
    rhs.template tail<ns>() += dt * (Dim<dim>::cross_to_spin(r, force[q]) + torque[q]);
  }
  if constexpr (dim == 3) rhs.template tail<3>() -= dt * s.w.cross(Spin(s.inertia * s.w));
  a += dt * k;
  if (cross_norm) *cross_norm = k.template topRightCorner<dim, ns>().norm();
  return a.partialPivLu().solve(rhs + contact);
}

template <int dim>
Eigen::Matrix<double, dim + Dim<dim>::n_spin, 1> change_of(const grains::GrainSystem<dim>& g, std::size_t b,
                                                           const Start<dim>& s) {
  Eigen::Matrix<double, dim + Dim<dim>::n_spin, 1> d;
  d.template head<dim>() = g.bodies.v[b] - s.v;
  d.template tail<Dim<dim>::n_spin>() = g.bodies.omega[b] - s.w;
  return d;
}

CoupledParameters parameters(PorosityMethod porosity, bool exact) {
  CoupledParameters cp;
  cp.drag = DragLaw::di_felice;
  cp.drag_linearisation = DragLinearisation::picard;
  cp.porosity = porosity;
  cp.exact_momentum = exact;
  return cp;
}

struct Record {
  double solve = 0.0;      // (a) worst |dV - A^-1 rhs| / |dV|
  double stiffness = 0.0;  // largest a
  double cross = 0.0;      // smallest |K's cross block| / (sum beta |r|) (C != 0)
  double identity = 0.0;   // (b) worst angular identity of I |w_0|
  double row = 0.0;        // (b) worst |received - (I dw - dt gyro)| of I |w_0|
  double linear = 0.0;     // (b) worst linear balance of m |v_0|
  double largest_r = 0.0;  // (b) largest |R| of I |w_0|
  double turn = 0.0;       // (b) largest |sum r_q x dt beta_q (dw x r_q)| of I |w_0|: the kick's rotational part
};

template <int dim>
Record run(const ClusterCase<dim>& cl, PorosityMethod porosity, bool exact, int steps, double dt) {
  constexpr int ns = Dim<dim>::n_spin;
  test::PeriodicBoxLiquid<dim> box(cl.side, cl.cells, rho_f, cl.mu);
  const auto b = std::size_t(box.grains.add_cluster(cl.centres, cl.radii, cl.density, 0, cl.v));
  box.grains.bodies.omega[b] = cl.w;
  box.grains.parameters.substep_factor = 1e-6;  // one sub-step per step: the test's solve is the step's
  box.close();
  CoupledStepper<dim> stepper(box.grains, box.fluid, box.m, parameters(porosity, exact));
  const std::size_t nq = box.grains.n_particles();
  const Start<dim> s0 = start_of<dim>(box.grains, b);
  const double l0 = (s0.inertia * s0.w).norm(), p0 = s0.mass * cl.v.norm();
  Record rec;
  rec.cross = 1e300;
  for (int step = 0; step < steps; ++step) {
    const Start<dim> s = start_of<dim>(box.grains, b);
    const std::vector<double> u0 = box.fluid.velocity();
    std::vector<Vec<dim>> v0;
    for (std::size_t q = 0; q < nq; ++q) v0.push_back(box.grains.particle_velocity(int(q)));
    const CoupledReport report = stepper.step(dt);
    EXPECT_EQ(report.n_outside_mesh, 0);
    EXPECT_EQ(report.grains.n_substeps, 1);
    rec.stiffness = std::max(rec.stiffness, report.max_implicit_factor);
    double cross = 0.0;
    const auto expected =
        expected_change<dim>(box.grains, stepper, b, s, dt, Eigen::Matrix<double, dim + ns, 1>::Zero(), &cross);
    const auto got = change_of<dim>(box.grains, b, s);
    rec.solve = std::max(rec.solve, (got - expected).norm() / got.norm());
    double arm_scale = 0.0;
    const auto& beta = stepper.exchange_coefficients();
    const auto& xq = stepper.fluid_step_centres();
    for (std::size_t q = 0; q < nq; ++q) arm_scale += beta[q] * (xq[q] - s.x).norm();
    rec.cross = std::min(rec.cross, cross / arm_scale);
    if (!exact) continue;
    // (b) the kick's impulses I_q = dt beta_q (dv + dw x r_q), the identity about x_b^n
    const Vec<dim> dv = got.template head<dim>();
    const typename Dim<dim>::Spin dw = got.template tail<ns>();
    std::vector<Vec<dim>> impulse(nq);
    Eigen::Vector3d kicked = Eigen::Vector3d::Zero(), turn = Eigen::Vector3d::Zero(), gave = Eigen::Vector3d::Zero();
    for (std::size_t q = 0; q < nq; ++q) {
      const Vec<dim> r = xq[q] - s.x;
      impulse[q] = dt * beta[q] * Vec<dim>(dv + Dim<dim>::spin_cross(dw, r));
      kicked += test::moment(r, impulse[q]);
      turn += test::moment(r, Vec<dim>(dt * beta[q] * Dim<dim>::spin_cross(dw, r)));
      gave += test::moment(r, Vec<dim>(dt * stepper.fluid_force()[q]));
    }
    const Eigen::Vector3d received = gave - kicked;
    // the cluster's row: I^n dw - dt (-w x I w) (3D) is what it received
    Eigen::Vector3d took = Eigen::Vector3d::Zero();
    if constexpr (dim == 2)
      took.z() = (s.inertia * dw)(0, 0);
    else
      took = s.inertia * dw + dt * s.w.cross(Eigen::Vector3d(s.inertia * s.w));
    rec.row = std::max(rec.row, (received - took).norm() / l0);
    const test::Shares ocm = porosity == PorosityMethod::overlap ? test::ocm_shares<dim>(box, xq) : test::Shares{};
    const test::AngularParts pc =
        test::angular_parts<dim>(box, stepper, rho_f, s.x, u0, v0, impulse, dt, Vec<dim>::Zero(),
                                 porosity == PorosityMethod::overlap ? &ocm : nullptr);
    const Eigen::Vector3d r = test::fluid_angular_change<dim>(box, rho_f, s.x, u0) + received;
    rec.identity = std::max({rec.identity, (r - pc.predicted()).norm() / l0, pc.fluid_identity.norm() / l0,
                             (pc.received - received).norm() / l0});
    rec.largest_r = std::max(rec.largest_r, r.norm() / l0);
    rec.turn = std::max(rec.turn, turn.norm() / l0);
    const Vec<dim> dp = test::fluid_momentum_change<dim>(box.m, rho_f, box.fluid.porosity(), box.fluid.velocity(), u0);
    rec.linear = std::max(rec.linear, (dp + s.mass * dv).norm() / p0);
  }
  return rec;
}

}  // namespace

// (a) The exact backward Euler of the cluster's free motion, 2D and 3D, PCM (the law alone: no contacts, no gravity).
TEST(ClusterRotation, FreeClusterStepIsTheBackwardEulerOfItsGeneralisedMass) {
  const Record r2 = run<2>(case2(), PorosityMethod::centroid, false, 3, 0.005);
  const Record r3 = run<3>(case3(), PorosityMethod::centroid, false, 3, 0.005);
  std::printf("[cluster rotation] 2D: a %.3g, |C| / sum beta |r| %.3g, dV against the solve %.2e\n", r2.stiffness,
              r2.cross, r2.solve);
  std::printf("[cluster rotation] 3D: a %.3g, |C| / sum beta |r| %.3g, dV against the solve %.2e\n", r3.stiffness,
              r3.cross, r3.solve);
  for (const Record* r : {&r2, &r3}) {
    const char* what = r == &r2 ? "2D" : "3D";
    EXPECT_GT(r->stiffness, 5.0) << what;  // premise: stiff drag (a >> 1)
    EXPECT_GT(r->cross, 0.05) << what;     // premise: the cross block is not small
    EXPECT_LT(r->solve, 1e-12) << what;
  }
}

// (b) exact_momentum: the fluid gets what the cluster's implicit step took, OCM and PCM.
TEST(ClusterRotation, ExactMomentumClosesTheLinearAndAngularBalances) {
  for (const PorosityMethod porosity : {PorosityMethod::overlap, PorosityMethod::centroid}) {
    const std::string name = porosity == PorosityMethod::overlap ? "OCM" : "PCM";
    const Record r2 = run<2>(case2(), porosity, true, 5, 0.005);
    const Record r3 = run<3>(case3(), porosity, true, 5, 0.005);
    for (const Record* r : {&r2, &r3}) {
      const std::string what = name + (r == &r2 ? " 2D" : " 3D");
      std::printf(
          "[cluster rotation] %s exact_momentum: solve %.2e, identity %.2e of I |w_0| (R up to %.3g, the kick's "
          "turn %.3g), the cluster's row %.2e, linear %.2e of m |v_0|\n",
          what.c_str(), r->solve, r->identity, r->largest_r, r->turn, r->row, r->linear);
      EXPECT_LT(r->solve, 1e-12) << what;
      EXPECT_LT(r->identity, 1e-9) << what;
      EXPECT_LT(r->row, 1e-12) << what;
      EXPECT_LT(r->linear, 1e-10) << what;
      EXPECT_GT(r->largest_r, 1e-2) << what;  // the balance is not empty
      EXPECT_GT(r->turn, 1e-2) << what;       // and the kick's rotational part is not small
    }
  }
}

namespace {

// (c) The clusters of case2 / case3 thrown at a fixed grain (radius 0.4 mm) just below the first grain, within the
// alert distance, one sub-step: the contact's impulse moves the cluster through A. Returns |dV - A^-1 (rhs + J^T P)|
// / |dV| and the contact's |P| over m |dv|.
template <int dim>
std::pair<double, double> kick_against_fixed_grain(const ClusterCase<dim>& cl) {
  constexpr int ns = Dim<dim>::n_spin;
  test::PeriodicBoxLiquid<dim> box(cl.side, cl.cells, rho_f, cl.mu);
  const double r_fixed = 4e-4;
  const Vec<dim> below = cl.centres[0] - (cl.radii[0] + r_fixed + 2e-6) * Vec<dim>::Unit(1);
  Vec<dim> v = Vec<dim>::Zero();
  v[1] = -0.05;  // towards the fixed grain: it closes the gap within the step
  const auto b = std::size_t(box.grains.add_cluster(cl.centres, cl.radii, cl.density, 0, v));
  box.grains.bodies.omega[b] = cl.w;
  const int fixed = box.grains.add_grain(below, r_fixed, 2500.0, 0);
  box.grains.set_fixed(fixed, true);
  box.grains.parameters.substep_factor = 1e-6;
  box.close();
  CoupledStepper<dim> stepper(box.grains, box.fluid, box.m, parameters(PorosityMethod::centroid, false));
  const Start<dim> s = start_of<dim>(box.grains, b);
  const CoupledReport report = stepper.step(0.005);
  EXPECT_EQ(report.grains.n_substeps, 1);
  const auto& cs = box.grains.contacts();
  Eigen::Matrix<double, dim + ns, 1> contact = Eigen::Matrix<double, dim + ns, 1>::Zero();
  double p = 0.0;
  for (std::size_t c = 0; c < cs.size(); ++c) {
    const Vec<dim> pw = cs.frame[c] * cs.impulse[c];
    if (std::size_t(cs.body_a[c]) == b) {
      contact.template head<dim>() += pw;
      contact.template tail<ns>() += Dim<dim>::cross_to_spin(cs.ra[c], pw);
    }
    if (cs.body_b[c] >= 0 && std::size_t(cs.body_b[c]) == b) {
      contact.template head<dim>() -= pw;
      contact.template tail<ns>() -= Dim<dim>::cross_to_spin(cs.rb[c], pw);
    }
    p = std::max(p, pw.norm());
  }
  const auto expected = expected_change<dim>(box.grains, stepper, b, s, 0.005, contact);
  const auto got = change_of<dim>(box.grains, b, s);
  return {(got - expected).norm() / got.norm(), p / (s.mass * got.template head<dim>().norm())};
}

// A cluster resting on a row of fixed grains under gravity in the liquid (2D): the largest |v| + |w| R_max over 20
// steps of 5 ms after 20 to settle.
double resting_cluster_speed() {
  test::PeriodicBoxLiquid<2> box(0.02, 16, rho_f, 0.1);
  const double y = 0.0105;
  std::vector<Vec<2>> centres{{0.0086, y + 3e-4}, {0.0092, y + 1.5e-4}, {0.0092, y + 6.5e-4}};
  // grains touch the floor: the first at its radius 0.3 mm above the floor grains' tops, the second at 0.15 mm
  const auto b = std::size_t(box.grains.add_cluster(centres, {3e-4, 1.5e-4, 2e-4}, 1500.0, 0));
  for (int k = 0; k < 12; ++k) {
    const int f = box.grains.add_grain(Vec<2>(0.0080 + 2e-4 * k, y - 2e-4), 2e-4, 2500.0, 0);
    box.grains.set_fixed(f, true);
  }
  box.grains.gravity = Vec<2>(0.0, -9.81);
  box.close();
  CoupledStepper<2> stepper(box.grains, box.fluid, box.m, parameters(PorosityMethod::centroid, false));
  for (int k = 0; k < 20; ++k) stepper.step(0.005);
  double worst = 0.0;
  for (int k = 0; k < 20; ++k) {
    stepper.step(0.005);
    worst = std::max(worst, box.grains.bodies.v[b].norm() + std::abs(box.grains.bodies.omega[b][0]) * 3e-4);
  }
  return worst;
}

}  // namespace

// (c) Contacts move the cluster through the same generalised mass, 2D and 3D; a cluster at rest on a floor stays.
TEST(ClusterRotation, ContactsSeeTheClustersGeneralisedMass) {
  const auto k2 = kick_against_fixed_grain<2>(case2());
  const auto k3 = kick_against_fixed_grain<3>(case3());
  std::printf(
      "[cluster rotation] kick against a fixed grain: dV against the solve with the contact %.2e (2D), %.2e "
      "(3D); |P| / m |dv| %.3g, %.3g\n",
      k2.first, k3.first, k2.second, k3.second);
  EXPECT_LT(k2.first, 1e-12);
  EXPECT_LT(k3.first, 1e-12);
  EXPECT_GT(k2.second, 0.1);  // premise: the contact's impulse is a large part of the change
  EXPECT_GT(k3.second, 0.1);
  const double rest = resting_cluster_speed();
  std::printf("[cluster rotation] resting cluster on a floor: largest |v| + |w| R %.2e m/s\n", rest);
  EXPECT_LT(rest, 1e-9);
}
