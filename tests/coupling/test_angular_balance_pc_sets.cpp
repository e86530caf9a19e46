// The angular-momentum balance over whole steps of a freely rotating fixed set in a fluid under the predictor-corrector
// (docs/coupling.md, "Free sets in a fluid", *In a periodic box*, the angular balance over whole steps, its *OCM and
// the predictor-corrector* paragraph): a rotor about a pivot off its centre of mass and a wheel (free_rotation with
// free axes, its centre moving), where test_angular_balance_ocm_pc.cpp has the rotors about their fixed centres of
// mass. Triply periodic box of Stokes liquid, PCM, every moment about the set's centre c^n at the step's start, the
// arms the nearest images of x - c^n (test::corrector_parts, angular_balance.hpp). The predictor-corrector refuses
// exact_momentum (CoupledStepper's constructor: the kick is written for the staggered scheme), so there is no kick;
// the brief's "with exact_momentum" cannot be run and the identity is that of the scheme as it is.
//
// The set's rows (hold_driven_sets with theta = 1/2, the grain side's generalised mass A = [[M (1 + a/2) P, C], [C^T,
// I (1 + b/2)]], C = (dt / 2) P sum_q beta_q n x r_q^n, fixed_sets.cpp): with the held force F_q (the trapezoid, at
// v^n) and the torque at the mean lever arms rbar_q = (r_q^n + r'_q) / 2, r_q^n = x_q^n - c^n, r'_q = x*_q - c* (c* the
// predicted centre: the pivot, or the mass-weighted mean of the predicted grains), and J_q dV = P dv_c + dw n x r_q^n,
//   I dw = dt T + n . received,   M dv_c = dt P L + P (dt sum_q F_q - (dt / 2) sum_q beta_q J_q dV),
//   received = dt sum_q rbar_q x F_q - (dt / 2) sum_q beta_q r_q^n x J_q dV.
// The corrector's fluid step saw x*, the drag towards vbar_q = (v_q^n + v*_q) / 2 (v*_q = v*_c + w* n x r'_q, the
// predicted rigid motion), and its rows about c^n give dL_fluid + G = C + dt (V + Pi - D), G = dt sum_q r*_q x
// (F_p,q^{n+1} + beta_q (u^{n+1}(x*_q) - vbar_q)), r*_q = x*_q - c^n (the fluid's arm: about the fixed point c^n).
// So with R = dL_fluid + n (I dw - dt T) + (1 - n n^T) received (the axle's reaction across n, 3D, as
// test_angular_balance.cpp),
//   R = C + dt (V + Pi - D) + E,   E = received - G = E_arm + E_p + E_u + E_v,                                  (**)
//   E_arm = dt sum_q (rbar_q - r*_q) x F*_q,  F*_q = F_p,q^{n+1} + beta_q (u^{n+1}(x*_q) - vbar_q),
//   E_p = dt sum_q rbar_q x (F_p,q^n - F_p,q^{n+1}) / 2,
//   E_u = dt sum_q rbar_q x beta_q (u^n(x_q^n) - u^{n+1}(x*_q)) / 2,
//   E_v = dt sum_q [rbar_q x beta_q (vbar_q - v_q^n) - (beta_q / 2) r_q^n x J_q dV],
// the rotors' E with the wheel's J_q dV (its translation's implicit half) and, in E_arm, rbar_q - r*_q = (x_q^n - x*_q
// + c^n - c*) / 2: besides the arms' time level (the turn), the wheel's centre moving by c* - c^n over the predictor
// (the set's torque is about its moving centre, the fluid's reaction about c^n; about a pivot c* = c^n). Each part is
// computed from the states: F_p^n, u^n(x^n) from p^n, u^n at x^n (P1 at the element holding x_q^n), F_p^{n+1},
// u^{n+1}(x*) from p^{n+1}, u^{n+1} at x*, vbar fitted to the fluid's drag rows V_a gamma_a v_d,a = sum_q beta_q
// s*_qa vbar_q (least squares over the free axes' v*_c and w*: dim + 1 unknowns for a wheel free on every axis; its
// residual, round-off, checks that the fluid's drag velocity is the mean of the start's and a predicted rigid motion),
// c* from the predicted grains; the held force is checked against the states' trapezoid, and received is booked
// from it, so that the sum of the parts is E only if the stepper holds the trapezoid at the mean arms. Also the set's
// two rows (along n; the translation's along its free axes) every step.
//
// Tolerances (test_angular_balance_ocm_pc.cpp's, their source the same), of the scale dt (|T| + |L| l), l the largest
// arm at the start: the identity (**), the fluid rows' residual and the set's rows every step 1e-9 (identities of the
// discrete equations, met to round-off and the fluid solve's relative residual 1e-12, fluid/linear_solver.hpp); the
// held force against the states' trapezoid and the fit 1e-12 (round-off); c* against the stepper's predicted centre
// 1e-12 of the element size; E and its parts are measured, E asserted above 1e-3 (the balance without it fails).
// Measured (2026-12-16; the pivoted 2D rotor, the 2D wheel free along x, along x and y, the 3D wheel; 10 ms steps, of
// the scale): the identity 1.7e-12, 2.8e-12, 1.1e-12, 3.1e-13; E up to 0.33, 0.11, 0.082, 0.017 (the arms' 3.4e-4,
// 6.8e-3, 7.7e-3, 1.3e-3, of which the moving centre's 0, 3.9e-3, 3.8e-3, 1.0e-3; the pressure's 7.5e-3, 1.3e-3,
// 1.4e-3, 1.5e-3; the fluid velocity's 0.21, 0.059, 0.041, 6.0e-3; the grains' velocity's 0.26, 0.091, 0.069, 0.017),
// D up to 0.28, 0.12, 0.081, 0.12; the held force against the states' trapezoid 9.7e-17 at most, the fit 7.6e-16,
// c* 2.8e-15 of h, the translation row 9.8e-15; over 0.2 s the wheel's summed E 3.9e-2, 2.2e-2, 1.1e-2 at 10, 5, 2.5
// ms (ratios 1.76, 1.95). Breaking it (each fails; the worst identity): in hold_driven_sets the corrector's torque at
// the start's arms 3.0e-4, 9.8e-4, 3.7e-4, 1.3e-3; the mean arm's predicted half about c^n instead of c* (the pivot
// passes, c* = c^n) 3.9e-3, 3.7e-3, 7.3e-4; the cross term C with theta = 1 3.8e-3, 11, 4.4e-2 (the translation row
// 1.7e-3, 2.1, 2.1e-2); in the test E dropped 0.33, 0.11, 0.082, 0.017 (asserted), the set's torque booked at the
// start's arms 3.7e-4 (asserted).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "angular_balance.hpp"
#include "grainflow/coupling/coupled_stepper.hpp"
#include "periodic_liquid.hpp"

using namespace grainflow;
using namespace grainflow::coupling;

namespace {

constexpr double rho_f = 1000.0, mu = 1e-2;

template <int dim>
using Motion = typename grains::GrainSystem<dim>::FixedMotion;

// How the test books the set's side: as the stepper should (right), or broken on purpose (the identity must then
// fail): the set's torque at the start's arms r^n instead of the mean rbar.
enum class Booking { right, start_arms };

struct Record {
  double identity = 0.0;              // worst |R - (**)|, the fluid rows' and the set's rows' residuals
  double largest_r = 0.0;             // largest |R|
  double lag = 0.0;                   // largest |E|
  double lag_part[4] = {0, 0, 0, 0};  // largest |E_arm|, |E_p|, |E_u|, |E_v|
  double centre_part = 0.0;           // largest |dt (c^n - c*) / 2 x sum_q F*_q|, E_arm's moving centre's part
  double lag_sum = 0.0;               // |E summed over the run|
  double without_lag = 0.0;           // worst |R - (C + dt (V + Pi - D))|: (**) with E dropped
  double drag = 0.0;                  // largest |D|
  double trapezoid = 0.0;             // worst |held F_q - the states' trapezoid| over the largest |F_q|
  double fit = 0.0;                   // worst drag rows' residual of the fitted vbar over the largest row
  double centre = 0.0;                // worst |c* (from the grains) - the stepper's predicted centre| of h
  double first_moment = 0.0;          // worst |sum_a s*_qa r_a - r*_q| of h
  double share_check = 0.0;           // worst |u^{n+1}(x*) - fluid_velocity_at_grains| of |u|
  double translation = 0.0;           // worst translation row's residual (wheel), of dt (|L| + |F|)
  double w_end = 0.0, travel = 0.0;   // the last w [rad/s], the centre's travel [m]
};

template <int dim>
Vec<dim> turn(const Eigen::Vector3d& n, double dw, const Vec<dim>& r) {
  if constexpr (dim == 2)
    return dw * Vec<2>(-r.y(), r.x());
  else
    return Vec<3>((dw * n).cross(r));
}

double largest_norm(const std::vector<double>& u) {
  double m = 0.0;
  for (double x : u) m = std::max(m, std::abs(x));
  return m;
}

template <int dim>
Record run_set(const test::GrainSet<dim>& set, const Vec<dim>& origin, const Motion<dim>& motion, double side,
               int cells, int steps, double dt, Booking booking = Booking::right) {
  test::PeriodicBoxLiquid<dim> run(side, cells, rho_f, mu);
  for (std::size_t k = 0; k < set.centres.size(); ++k)
    run.grains.set_fixed_group(run.grains.add_grain(run.wrap(set.centres[k] + origin), set.radius, set.densities[k], 0),
                               0);
  run.grains.set_fixed_motion(0, motion);
  run.close();
  CoupledParameters cp;
  cp.drag = DragLaw::di_felice;
  cp.drag_linearisation = DragLinearisation::picard;
  cp.porosity = PorosityMethod::centroid;
  cp.scheme = CouplingScheme::predictor_corrector;
  cp.exact_momentum = false;  // refused with the predictor-corrector
  CoupledStepper<dim> stepper(run.grains, run.fluid, run.m, cp);
  const std::size_t nq = run.grains.n_particles();
  const double h = side / cells;
  double arm = 0.0, mass = 0.0;
  std::vector<double> grain_mass(nq);
  for (std::size_t q = 0; q < nq; ++q) {
    arm = std::max(arm, run.nearest(Vec<dim>(run.grains.particle_position(static_cast<int>(q)) -
                                             run.grains.fixed_set_rotation_centre(0)))
                            .norm());
    grain_mass[q] = run.grains.mass(run.grains.particles.body[q]);  // one grain per body
    mass += grain_mass[q];
  }
  const double scale = dt * (std::abs(motion.torque) + motion.load.norm() * arm);
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  if constexpr (dim == 3) n = run.grains.fixed_set_axis(0);
  const Eigen::Matrix3d across = Eigen::Matrix3d::Identity() - n * n.transpose();
  const double inertia = run.grains.fixed_set_inertia(0);
  const Vec<dim> o = run.grains.fixed_set_rotation_centre(0);
  std::vector<int> free_axes;
  for (int k = 0; k < dim; ++k)
    if (motion.free[std::size_t(k)]) free_axes.push_back(k);
  const int unknowns = int(free_axes.size()) + 1;
  Record rec;
  const auto worst = [](double& w, const Eigen::Vector3d& v) { w = std::max(w, v.norm()); };
  Eigen::Vector3d lag_sum = Eigen::Vector3d::Zero();
  for (int s = 0; s < steps; ++s) {
    const Vec<dim> c = run.grains.fixed_set_rotation_centre(0), vc = run.grains.fixed_set_velocity(0);
    EXPECT_GT(test::cut_plane_clearance<dim>(c, side, cells), 1e-9);
    const std::vector<double> u0 = run.fluid.velocity(), p0 = run.fluid.pressure();
    const double w0 = run.grains.fixed_set_angular_velocity(0);
    std::vector<Vec<dim>> v0, x0;
    for (std::size_t q = 0; q < nq; ++q) {
      v0.push_back(run.grains.particle_velocity(static_cast<int>(q)));
      x0.push_back(run.grains.particle_position(static_cast<int>(q)));
    }
    const CoupledReport report = stepper.step(dt);
    EXPECT_EQ(report.n_outside_mesh, 0);
    const double dw = run.grains.fixed_set_angular_velocity(0) - w0;
    Vec<dim> dv = run.grains.fixed_set_velocity(0) - vc;
    for (int k = 0; k < dim; ++k)
      if (!motion.free[std::size_t(k)]) dv[k] = 0.0;
    const auto& beta = stepper.exchange_coefficients();
    const auto& xq = stepper.fluid_step_centres();
    // c*: the pivot, or the mass-weighted mean of the predicted grains (through the images from c^n)
    Vec<dim> c_star = c;
    if (!motion.has_pivot) {
      Vec<dim> sum = Vec<dim>::Zero();
      for (std::size_t q = 0; q < nq; ++q) sum += grain_mass[q] * run.nearest(xq[q] - c);
      c_star = c + sum / mass;
    }
    rec.centre = std::max(rec.centre, run.nearest(c_star - stepper.predicted_rotation_centres()[0]).norm() / h);
    // the arms: the start's r^n (about c^n), the set's predicted r' (about c*), their mean, the fluid's r* (about c^n)
    std::vector<Vec<dim>> rn(nq), rp(nq), rbar(nq), rs(nq), jdv(nq);
    for (std::size_t q = 0; q < nq; ++q) {
      rn[q] = run.nearest(x0[q] - c);
      rp[q] = run.nearest(xq[q] - c_star);
      rbar[q] = 0.5 * (rn[q] + rp[q]);
      rs[q] = run.nearest(xq[q] - c);
      jdv[q] = dv + turn<dim>(n, dw, rn[q]);
    }
    const auto& force = stepper.fluid_force();  // the held F_q (the trapezoid, at v^n)
    Eigen::Vector3d received = Eigen::Vector3d::Zero();
    Vec<dim> linear = Vec<dim>::Zero();
    double largest_force = 0.0;
    for (std::size_t q = 0; q < nq; ++q) {
      const Vec<dim>& lever = booking == Booking::start_arms ? rn[q] : rbar[q];
      received += dt * test::moment(lever, force[q]) - 0.5 * dt * beta[q] * test::moment(rn[q], jdv[q]);
      linear += dt * force[q] - 0.5 * dt * beta[q] * jdv[q];
      largest_force = std::max(largest_force, force[q].norm());
    }
    // vbar_q = (v_q^n + v*_c + w* n x r'_q) / 2, v*_c on the free axes: fitted to the drag rows, each summed over a
    // node's periodic copies (least squares, `unknowns` columns)
    const test::Shares sh = test::pcm_shares<dim>(run, xq);
    const auto source = run.fluid.periodic_sources();
    const auto rep = [&](std::size_t a) { return source[a] >= 0 ? std::size_t(source[a]) : a; };
    const std::size_t nodes = run.m.nodes().size();
    std::vector<Vec<dim>> target(nodes, Vec<dim>::Zero()), known(nodes, Vec<dim>::Zero());
    std::vector<std::vector<Vec<dim>>> column(std::size_t(unknowns), std::vector<Vec<dim>>(nodes, Vec<dim>::Zero()));
    const auto& gamma = stepper.drag_coefficient();
    const auto& vd = stepper.drag_velocity();
    const auto& volume = stepper.lumped_nodal_volume();
    for (std::size_t a = 0; a < nodes; ++a) target[rep(a)] += volume[a] * gamma[a] * test::node_vector<dim>(vd, a);
    for (std::size_t q = 0; q < nq; ++q)
      for (std::size_t j = 0; j < sh.node[q].size(); ++j) {
        const std::size_t a = rep(std::size_t(sh.node[q][j]));
        const double w = 0.5 * beta[q] * sh.weight[q][j];
        known[a] += w * v0[q];
        for (std::size_t k = 0; k < free_axes.size(); ++k) column[k][a] += w * Vec<dim>::Unit(free_axes[k]);
        column.back()[a] += w * turn<dim>(n, 1.0, rp[q]);
      }
    Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(unknowns, unknowns);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(unknowns);
    double row = 0.0;
    for (std::size_t a = 0; a < nodes; ++a) {
      for (int i = 0; i < unknowns; ++i) {
        rhs[i] += column[std::size_t(i)][a].dot(target[a] - known[a]);
        for (int j = 0; j < unknowns; ++j) normal(i, j) += column[std::size_t(i)][a].dot(column[std::size_t(j)][a]);
      }
      row = std::max(row, target[a].norm());
    }
    const Eigen::VectorXd star = normal.ldlt().solve(rhs);
    for (std::size_t a = 0; a < nodes; ++a) {
      Vec<dim> res = target[a] - known[a];
      for (int i = 0; i < unknowns; ++i) res -= star[i] * column[std::size_t(i)][a];
      rec.fit = std::max(rec.fit, res.norm() / row);
    }
    std::vector<Vec<dim>> vbar(nq);
    for (std::size_t q = 0; q < nq; ++q) {
      Vec<dim> v_star = turn<dim>(n, star[unknowns - 1], rp[q]);
      for (std::size_t k = 0; k < free_axes.size(); ++k) v_star[free_axes[k]] += star[Eigen::Index(k)];
      vbar[q] = 0.5 * (v0[q] + v_star);
    }
    // the fluid's side about c^n at the corrector's solve field (F_p^{n+1}, u^{n+1}(x*) from p^{n+1}, u^{n+1})
    std::vector<Vec<dim>> fp_new, u_new;
    const test::AngularParts pc =
        test::corrector_parts<dim>(run, stepper, rho_f, c, u0, vbar, dt, fp_new, u_new, Vec<dim>::Zero(), &sh);
    // the start's F_p^n, u^n(x^n) from p^n, u^n at x^n; the held force against their trapezoid
    std::vector<Vec<dim>> fp_start, u_start;
    test::grain_fields<dim>(run, test::pcm_shares<dim>(run, x0), p0, u0, fp_start, u_start);
    double trapezoid = 0.0;
    for (std::size_t q = 0; q < nq; ++q) {
      const Vec<dim> mean = 0.5 * (fp_start[q] + fp_new[q]) + beta[q] * (0.5 * (u_start[q] + u_new[q]) - v0[q]);
      trapezoid = std::max(trapezoid, (force[q] - mean).norm());
    }
    rec.trapezoid = std::max(rec.trapezoid, trapezoid / largest_force);
    // E from the states, part by part
    Eigen::Vector3d e[4] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                            Eigen::Vector3d::Zero()};
    Vec<dim> reaction_sum = Vec<dim>::Zero();
    for (std::size_t q = 0; q < nq; ++q) {
      const Vec<dim> reaction = fp_new[q] + beta[q] * (u_new[q] - vbar[q]);
      reaction_sum += reaction;
      e[0] += dt * test::moment(Vec<dim>(rbar[q] - rs[q]), reaction);
      e[1] += 0.5 * dt * test::moment(rbar[q], Vec<dim>(fp_start[q] - fp_new[q]));
      e[2] += 0.5 * dt * test::moment(rbar[q], Vec<dim>(beta[q] * (u_start[q] - u_new[q])));
      e[3] += dt * (test::moment(rbar[q], Vec<dim>(beta[q] * (vbar[q] - v0[q]))) -
                    0.5 * beta[q] * test::moment(rn[q], jdv[q]));
    }
    const Eigen::Vector3d lag = e[0] + e[1] + e[2] + e[3];
    const Eigen::Vector3d r = test::fluid_angular_change<dim>(run, rho_f, c, u0) +
                              n * (inertia * dw - dt * motion.torque) + across * received;
    worst(rec.identity, (r - pc.predicted() - lag) / scale);
    worst(rec.without_lag, (r - pc.predicted()) / scale);
    worst(rec.centre_part, dt * test::moment(Vec<dim>(0.5 * run.nearest(c - c_star)), reaction_sum) / scale);
    lag_sum += lag / scale;
    worst(rec.identity, pc.fluid_identity / scale);
    rec.identity = std::max(rec.identity, std::abs(n.dot(received) - (inertia * dw - dt * motion.torque)) / scale);
    if (!free_axes.empty()) {
      Vec<dim> res = mass * dv - dt * motion.load - linear;
      for (int k = 0; k < dim; ++k)
        if (!motion.free[std::size_t(k)]) res[k] = 0.0;
      rec.translation = std::max(rec.translation, res.norm() / (dt * (motion.load.norm() + largest_force)));
    }
    worst(rec.largest_r, r / scale);
    worst(rec.lag, lag / scale);
    for (int k = 0; k < 4; ++k) worst(rec.lag_part[k], e[k] / scale);
    worst(rec.drag, pc.drag / scale);
    rec.first_moment = std::max(rec.first_moment, pc.first_moment / h);
    rec.share_check = std::max(rec.share_check, pc.share_check / std::max(largest_norm(run.fluid.velocity()), 1e-300));
    if (std::getenv("GRAINFLOW_PRINT_LAG"))
      std::printf("  step %d: R - (**) %.2e, E %.3e (arm %.3e, p %.3e, u %.3e, v %.3e), D %.3e\n", s,
                  (r - pc.predicted() - lag).norm() / scale, lag.norm() / scale, e[0].norm() / scale,
                  e[1].norm() / scale, e[2].norm() / scale, e[3].norm() / scale, pc.drag.norm() / scale);
  }
  rec.lag_sum = lag_sum.norm();
  rec.w_end = run.grains.fixed_set_angular_velocity(0);
  rec.travel = run.nearest(run.grains.fixed_set_rotation_centre(0) - o).norm();
  return rec;
}

void print(const std::string& what, const Record& r) {
  std::printf(
      "[angular balance pc] %s: w %.4g rad/s at the end, the centre %.3g mm from its start; of dt (|T| + |L| l): worst "
      "identity %.1e (with E dropped %.3g), largest |R| %.3g, E %.3g (arms %.3g, of which the moving centre's %.3g, "
      "pressure %.3g, fluid velocity %.3g, grains' velocity %.3g), D %.3g; the held force against the states' "
      "trapezoid %.1e, the drag rows' fit %.1e, c* against the "
      "stepper's %.1e of h, |xbar - r*| %.1e of h, u(x*) against the stepper's %.1e; the translation row %.1e\n",
      what.c_str(), r.w_end, 1e3 * r.travel, r.identity, r.without_lag, r.largest_r, r.lag, r.lag_part[0],
      r.centre_part, r.lag_part[1], r.lag_part[2], r.lag_part[3], r.drag, r.trapezoid, r.fit, r.centre, r.first_moment,
      r.share_check, r.translation);
}

void expect_balanced(const Record& r, const std::string& what) {
  EXPECT_GT(std::abs(r.w_end), 1e-3) << what;  // it turns
  EXPECT_LT(r.identity, 1e-9) << what;
  EXPECT_LT(r.translation, 1e-9) << what;
  EXPECT_LT(r.trapezoid, 1e-12) << what;
  EXPECT_LT(r.fit, 1e-12) << what;
  EXPECT_LT(r.centre, 1e-12) << what;
  EXPECT_LT(r.first_moment, 1e-12) << what;
  EXPECT_LT(r.share_check, 1e-12) << what;
  EXPECT_GT(r.lag, 1e-3) << what;          // the lag is not small:
  EXPECT_GT(r.without_lag, 1e-3) << what;  // (**) with E dropped fails
}

// test_angular_balance.cpp's heavy-ended 2D row (8 disks of 0.3 mm, 0.5 mm apart, glass and steel: its centre of mass
// 0.83 mm right of their middle) in the 2 x 2 cm box of 16^2 cells, straddling x = 0.
constexpr double L2 = 0.02;
constexpr int cells2 = 16;
test::GrainSet<2> row2() {
  test::GrainSet<2> row{{}, {}, 1.5e-4};
  for (int k = 0; k < 8; ++k)
    row.centres.push_back(Vec<2>((k - 3.5) * 5e-4, 0.0)), row.densities.push_back(k < 4 ? 2500.0 : 8000.0);
  return row;
}
const Vec<2> origin2(3e-4, 0.5 * L2 + 3.7e-4);

}  // namespace

// A 2D rotor about a pivot 1.1 mm left of the row's middle (1.9 mm from its centre of mass, the arms 0.65 to 2.85 mm),
// torque 1e-6 N m/m, and 2D wheels (free along x under the load (1, 0) 1.45e-3 N/m; free along x and y under (0.5,
// -1) 2.9e-3 N/m), torque 1e-6 N m/m; the predictor-corrector, 30 steps of 10 ms.
TEST(AngularBalancePredictorCorrectorSets, PivotedRotorAndWheelsIn2D) {
  Motion<2> pivoted;
  pivoted.free_rotation = true;
  pivoted.torque = 1e-6;
  pivoted.has_pivot = true;
  pivoted.pivot = origin2 + Vec<2>(-1.1e-3, 0.0);
  const Record rp = run_set<2>(row2(), origin2, pivoted, L2, cells2, 30, 0.01);
  print("2D rotor about a pivot", rp);
  expect_balanced(rp, "2D rotor about a pivot");
  for (const bool both : {false, true}) {
    Motion<2> m;
    m.free_rotation = true;
    m.torque = 1e-6;
    m.free[0] = true;
    m.free[1] = both;
    m.load = both ? Vec<2>(Vec<2>(0.5, -1.0) * 2.9e-3) : Vec<2>(1.45e-3, 0.0);
    const std::string what = both ? "2D wheel free along x and y" : "2D wheel free along x";
    const Record r = run_set<2>(row2(), origin2, m, L2, cells2, 30, 0.01);
    print(what, r);
    expect_balanced(r, what);
    EXPECT_GT(r.travel, 1e-4) << what;  // its centre moves
  }
}

// The 3D wheel of test_angular_balance.cpp: four spheres of 1 mm along z (two light, two heavy) in the 1.6 cm cube of
// 8^3 cells across z = 0, about n = (1, 2, 2) / 3, torque 2e-11 N m, free along x, y, z under (1, -2, 0) 3e-6 N; the
// predictor-corrector, 10 steps of 10 ms.
TEST(AngularBalancePredictorCorrectorSets, WheelAboutATiltedAxisIn3D) {
  constexpr double L3 = 0.016;
  Motion<3> m;
  m.free_rotation = true;
  m.rotation_axis.direction = Eigen::Vector3d(1.0, 2.0, 2.0) / 3.0;
  m.torque = 2e-11;
  m.free[0] = m.free[1] = m.free[2] = true;
  m.load = Vec<3>(1.0, -2.0, 0.0) * 3e-6;
  const Record r =
      run_set<3>(test::four_spheres_along_z(5e-4), Vec<3>(0.44 * L3, 0.5 * L3 + 3.7e-4, 3e-4), m, L3, 8, 10, 0.01);
  print("3D wheel about (1, 2, 2)/3", r);
  expect_balanced(r, "3D wheel");
}

// Broken on purpose: the set's torque booked at the start's arms instead of the mean (the stepper holds it at the
// mean) misses the identity (the wheel free along x and y).
TEST(AngularBalancePredictorCorrectorSets, TheStartsArmsMissTheIdentity) {
  Motion<2> m;
  m.free_rotation = true;
  m.torque = 1e-6;
  m.free[0] = m.free[1] = true;
  m.load = Vec<2>(0.5, -1.0) * 2.9e-3;
  const Record r = run_set<2>(row2(), origin2, m, L2, cells2, 30, 0.01, Booking::start_arms);
  std::printf("[angular balance pc] 2D wheel booked at the start's arms: worst identity %.3g\n", r.identity);
  EXPECT_GT(r.identity, 1e-6);
}

// The trapezoid's lag against dt: the 2D wheel free along x and y over the same 0.2 s at dt = 10, 5, 2.5 ms; the summed
// E over the run falls as dt (each step's O(dt^2)), as the rotors' (test_angular_balance_ocm_pc.cpp).
TEST(AngularBalancePredictorCorrectorSets, WheelsLagFallsWithTheStep) {
  Motion<2> m;
  m.free_rotation = true;
  m.torque = 1e-6;
  m.free[0] = m.free[1] = true;
  m.load = Vec<2>(0.5, -1.0) * 2.9e-3;
  double previous = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double dt = 0.01 / (1 << k);
    const int steps = 20 << k;
    const Record r = run_set<2>(row2(), origin2, m, L2, cells2, steps, dt);
    // of T t + |L| l t: the summed lag over the run's steps
    const double summed = r.lag_sum / steps;
    std::printf(
        "[angular balance pc] 2D wheel, dt %.4g s: summed E %.3e, largest step's %.3e, the moving centre's "
        "%.3e, identity %.1e\n",
        dt, summed, r.lag, r.centre_part, r.identity);
    EXPECT_LT(r.identity, 1e-9);
    if (k > 0) {
      std::printf("  ratio %.3f\n", previous / summed);
      // first order over the run: ratio 2 in the limit (measured 1.76, then 1.95: the first halving not yet
      // asymptotic); a lag that did not fall with dt, ratio 1, fails
      EXPECT_GT(previous / summed, 1.5);
      EXPECT_LT(previous / summed, 2.6);
    }
    previous = summed;
  }
}
