// The angular-momentum balance of the fluid-grain exchange over whole steps under the two configurations that
// test_angular_balance.cpp (the staggered scheme, PCM) leaves: OCM porosity (coupling.porosity = "ocm") and the
// predictor-corrector (docs/coupling.md, "Free sets in a fluid", *In a periodic box*, the angular balance over whole
// steps, and its *OCM and the predictor-corrector* paragraph). In a triply periodic box of Stokes liquid, every moment
// about a point c with the arms the nearest images of x - c (test::angular_parts, angular_balance.hpp, where the parts
// are derived).
//
// (a) OCM, staggered, exact_momentum. The fluid's rows are those of PCM with the OCM porosity in the masses, the
// pressure rows and the lumped drag gamma_a V_a = sum_q beta_q s_qa, s_qa the exact overlap shares
// (OverlapTransfer: sum_e |B_q ∩ e| lambda_a(c_qe) / V_q, c_qe the overlap's exact centroid); the grains' pressure
// force with exact_momentum is the adjoint -V_q sum_a s_qa G_a, and the kick spreads I_q over the same shares. So the
// identity of the PCM balance holds with the OCM shares in every part,
//   dL_fluid + n (I dw - dt T) + (1 - n n^T) received = C + dt (V + Pi - D) + K,                              (*)
//   D = sum_q beta_q sum_a s_qa (r_a - r_q) x u*_a - sum_q beta_q (xbar_q - r_q) x v_q^n,
//   K = sum_q (xbar_q - r_q) x I_q,   xbar_q = sum_a s_qa r_a,
// and since the overlap centroids are exact, P1 reproduces x and xbar_q = r_q to round-off (asserted, 1e-15 of the
// element size): the second term of D and K vanish as with PCM, and D is again the moment of the drag spread over the
// shares about the point grain, which now reach every node of every element the grain overlaps. The shares the test
// uses are a transfer of its own (ocm_shares: the same mesh, the same periodic copies and translations); that they
// are the stepper's is asserted through u*(x_q) against fluid_velocity_at_grains (1e-12 of the largest |u|).
// A free cluster (a body of several grains, not a fixed set) turning and drifting: since session 28 its implicit step
// is the exact backward Euler of its generalised mass A = M + dt K, K = sum_q beta_q J_q^T J_q, J_q dV = dv_b + dw_b x
// r_q (r_q = x_q - x_b^n; hold_forces, GrainSystem::implicit_cluster), and the kick returns the part of the drag that
// step took, I_q = dt beta_q (dv_b + dw_b x r_q) at each grain (give_backward_euler_impulse), so (*) holds with R =
// dL_fluid + (dt T_F - sum_q r_q x I_q), T_F = sum_q r_q x F_q, what the cluster received (2D: I dw exactly, asserted),
// and the test's impulses; asserted, with the linear balance, and that the kick's rotational part is not small.
// (Session 27 held the torque with the translation's 1 / (1 + a) and returned the part it took, Q = dt (a T_h - s x
// dv_b), as a turn about the grains' beta-weighted centre: replaced, tests/coupling/test_cluster_rotation.cpp.)
//
// (b) The predictor-corrector (PCM, and OCM below; it refuses exact_momentum, so no kick). Its fluid step (the
// corrector's) sees the predicted centres x*, the grains' shares s*_qa there (PCM's P1 weights, OCM's overlap shares),
// beta from the mid-step slip and the drag towards the predicted mean vbar_q = (v_q^n + v*_q) / 2; its rows hold at the
// corrector's solve field u^{n+1}, p^{n+1}. The corrected rotor's row (hold_driven_sets with theta = 1/2) is I dw = dt
// T + n . received,
//   received = dt sum_q rbar_q x F_q - dt sum_q (beta_q / 2) r_q^n x (dw n x r_q^n),
//   F_q = (F_p,q^n + F_p,q^{n+1}) / 2 + beta_q ((u^n(x_q^n) + u^{n+1}(x*_q)) / 2 - v_q^n)  (fluid_force),
// rbar_q = (r_q^n + r*_q) / 2 the mean of the start's and the predicted lever arms, the implicit half at the start's
// arms. So with the fluid's parts about the predicted point grains (test::corrector_parts: C, V at u^{n+1}; Pi the
// pressure rows' moment + sum_q r*_q x F_p,q^{n+1}; D = sum_q beta_q sum_a s*_qa (r_a - r*_q) x u_a^{n+1}, the
// fluid's drag towards vbar),
//   R = dL_fluid + n (I dw - dt T) + (1 - n n^T) received = C + dt (V + Pi - D) + E,                         (**)
//   E = received - dt sum_q r*_q x (F_p,q^{n+1} + beta_q (u^{n+1}(x*_q) - vbar_q))
//     = E_arm + E_p + E_u + E_v:  dt sum_q (rbar_q - r*_q) x F*_q (the arms' time level), dt sum_q rbar_q x
//       (F_p,q^n - F_p,q^{n+1}) / 2 (the pressure's), dt sum_q rbar_q x beta_q (u^n(x_q^n) - u^{n+1}(x*_q)) / 2 (the
//       fluid velocity's at the grain), dt sum_q [rbar_q x beta_q (vbar_q - v_q^n) - (beta_q / 2) r_q^n x (dw n x
//       r_q^n)] (the grains' velocity: the fluid was given the predicted mean, the grains took their own trapezoid),
// each computed from the states (review RH3, session 27: F_p^n and u^n(x^n) from p^n, u^n at x^n, start_fields;
// F_p^{n+1} and u^{n+1}(x*) from p^{n+1}, u^{n+1} at x*; before, E_p and E_u were read back from the stepper's held
// force, so the sum was E by construction and a held force that was not the trapezoid, e.g. F_p^{n+1} for the mean
// pressure force, passed), so that their sum is E only if the held force is the trapezoid of those states (also
// asserted: 1e-12), the trapezoid's lag: what the set received against the reaction of the fluid step it was coupled
// to, each term a difference of time levels (O(dt^2) a step, against D's O(dt)). vbar is not exposed: for a rotor about
// a fixed centre v*_q = w* n x r*_q, and w* is fitted (least squares, one unknown) to the fluid's drag rows V_a gamma_a
// v_d,a = sum_q beta_q s*_qa vbar_q (summed over a node's periodic copies), whose residual (round-off, asserted 1e-12
// of the largest row) checks that the fluid's drag velocity is the mean of the start's and the predicted rigid motion.
// vbar and u^{n+1}(x*) cancel between D and E, so (**) itself does not depend on the fit.
//
// Tolerances (test_angular_balance.cpp's, their source the same), of the scale dt T (the rotor's torque impulse) or,
// for the cluster, of its initial angular momentum I |w_0|: the first step from rest (the rotors) 1e-10; the identities
// (*) and (**), the fluid rows' and the set's rows' residuals every step 1e-9: identities of the discrete equations,
// met to round-off and the fluid solve's relative residual (1e-12, fluid/linear_solver.hpp); the shares' first moment
// 1e-12 of h and the test's u*(x_q) against the stepper's 1e-12 of |u| (round-off); the cluster's linear balance 1e-10
// of m |v_0| (test_momentum.cpp's).
// Measured (2026-12-16; OCM 2D rotor, 3D rotor; PCM in brackets): the identity 1.6e-12, 5.5e-13 (2.1e-12, 6.4e-13);
// |R_1| of the rotors 1.7e-16, 4.3e-16; K up to 3.4e-16; |xbar - r| 3.5e-15 h at most; D 0.345, 0.093 (0.328, 0.091):
// OCM's D is PCM's within 5 %, nearly all of R again (R 0.336, 0.105). The free clusters (session 28, booked with the
// impulses dt beta_q (dv_b + dw_b x r_q); 2D, 3D straight row, OCM (PCM)): identity 6.1e-13, 2.3e-13 (1.0e-12,
// 2.0e-13), D 0.418, 0.037 (0.418, 0.039), R 0.442, 0.047, the kick's rotational part up to 2.0 and 0.99 of I |w_0|
// (a 2.7 and 1.7), their linear balance 3.9e-13, 3.3e-13; booked without dw_b x r_q the identity misses by 2.8, 1.1
// (asserted to fail). The predictor-corrector
// (2D, 3D; 10 ms): the identity 1.6e-12, 1.9e-13; |R_1| 0.35, 0.16 of dt T (not exact from rest: no kick); E up to
// 0.33, 0.16 (its fluid velocity part 0.23, 0.035, the grains' velocity 0.26, 0.15, the pressure 1.5e-2, 4.1e-3, the
// arms 1.9e-4, 4.0e-6), D up to 0.29, 0.091; the drag rows' fit 4.4e-16, 1.1e-15; over 0.1 s the summed E falls as dt
// (0.192, 0.093, 0.041 of T t at 10, 5, 2.5 ms: ratios 2.07, 2.24) and D does not (0.185, 0.202, 0.208 of dt T).
// Review RH3 (session 27), rebooked in session 28: the clusters across periodic faces (2D about the corner, 3D bent,
// B's smallest eigenvalue 0.52 of its largest; grains outside the box): identity 1.7e-13, 4.4e-14 (OCM), 4.4e-13,
// 1.8e-13 (PCM), linear balance 1.0e-13 to 2.5e-13, the kick's rotational part 1.5, 0.95; the straight row (B
// singular along its line, its eigenvalue there -2.8e-16 of its largest) needs no pseudo-inverse any more: its
// generalised mass I + dt B - m' [d]x^T [d]x is positive definite (identity 2.0e-13). The predictor-corrector's held
// force against the states' trapezoid 6.7e-17, 1.7e-17. Breaking it: the corrector's pressure force F_p^{n+1} instead
// of the mean fails the trapezoid (0.12, 0.50) and the identity (1.4e-2, 4.0e-3), where the test before the review
// passed (1.5e-12).
// The predictor-corrector with OCM shares (session 27, helper H7; AngularBalancePredictorCorrector.
// RotorsBalanceWithOverlapSharesIn2DAnd3D): (**) with the overlap shares at x* in D, u^{n+1}(x*) and the drag rows'
// fit, the pressure force -V_q sum_e f_qe grad p_e from the overlap fractions (no exact_momentum: no adjoint), the
// start's fields with the shares at x^n. Measured (2D, 3D; 10 ms): the identity 7.5e-13, 4.6e-13; E 0.325, 0.161 (as
// PCM's 0.329, 0.162); D 0.307, 0.093 (PCM 0.286, 0.091); the held force against the states' trapezoid 1.5e-16,
// 8.6e-17; the fit 6.5e-16, 4.5e-16. Breaking it (each fails): in grain_forces.cpp the grains' pressure force from the
// first overlapped element only (the PCM tests pass): trapezoid 9.6e-3, 0.19, identity 4.6e-3, 4.8e-4; in the test the
// OCM corrector booked with PCM shares: identity 6.7e-2, 1.1e-2, fit 5.1e-2, 7.3e-2.
// Breaking it (each fails): in exact_momentum.cpp the clusters' kick without dw_b x r_q (session 28: identity 2.8,
// 1.1, 2.2, 1.0 for the 2D, 3D row, corner and bent clusters; linear balance 0.18, 0.12, 0.27, 0.084), the rotor's kick
// arm moved by 0.1 mm (0.069, 7.4e-3, |R_1| 2.2e-2); in hold_driven_sets the corrector's torque at the start's arms
// (1.7e-4, 9.5e-7); the corrector's drag weight theta = 1 (0.40, 0.29); in the test: E left out (0.33, 0.16), the
// set's torque at the start's arms (1.7e-4, 3.9e-6), the OCM rotors booked with PCM shares (7.2e-2, 8.2e-3).
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>
#include <vector>

#include "angular_balance.hpp"
#include "fluid_momentum.hpp"
#include "grainflow/coupling/coupled_stepper.hpp"
#include "periodic_liquid.hpp"

using namespace grainflow;
using namespace grainflow::coupling;

namespace {

constexpr double rho_f = 1000.0, mu = 1e-2;

template <int dim>
using Motion = typename grains::GrainSystem<dim>::FixedMotion;

template <int dim>
using Set = test::GrainSet<dim>;
using test::cut_plane_clearance;

struct Record {
  double first = 0.0;                   // |R_1| of the scale
  double identity = 0.0;                // worst |R - (*)|, |R - (**)| and the rows' residuals
  double largest_r = 0.0;               // largest |R|
  double part[4] = {0, 0, 0, 0};        // largest |D|, |V|, |C|, |Pi|
  double kick = 0.0;                    // largest |K|
  double first_moment = 0.0;            // worst |xbar_q - r_q| over the element size
  double share_check = 0.0;             // worst |u*(x_q) - fluid_velocity_at_grains| over the largest |u|
  double linear = 0.0;                  // worst change of a part with every arm moved (its linear sum)
  double lag = 0.0;                     // (b) largest |E|
  double lag_part[4] = {0, 0, 0, 0};    // (b) largest |E_arm|, |E_p|, |E_u|, |E_v|
  double lag_sum[5] = {0, 0, 0, 0, 0};  // (b) |sum over the run| of E_arm, E_p, E_u, E_v and E
  double stiffness = 0.0;               // the largest implicit factor b = dt sum_q beta_q |r_q,perp|^2 / I
  double fit = 0.0;                     // (b) worst drag rows' residual of the fitted vbar over the largest row
  double trapezoid = 0.0;               // (b) worst |held F_q - its trapezoid from the states| over the largest |F_q|
  double cluster = 0.0;                 // (a) cluster: largest |the kick's rotational part's moment|
  double momentum = 0.0;                // (a) cluster: worst |dP_fluid + m dv_b| of m |v_0|
  int outside = 0;                      // (a) cluster: its grains outside the box [0, side) at the start
  double b_ratio = 1.0;                 // (a) 3D cluster: the smallest eigenvalue of B over its largest (worst step)
  double w_end = 0.0;
};

template <int dim>
double element_size(double side, int cells) {
  return side / cells;
}

double largest_norm(const std::vector<double>& u) {
  double m = 0.0;
  for (double x : u) m = std::max(m, std::abs(x));
  return m;
}

template <int dim>
Vec<dim> turn(const Eigen::Vector3d& n, double dw, const Vec<dim>& r) {
  if constexpr (dim == 2)
    return dw * Vec<2>(-r.y(), r.x());
  else
    return (dw * n).cross(r);
}

// (b) The predictor's fields at the start, from the start's state (review RH3, session 27): F_p,q^n = -V_q sum_e f_qe
// grad p_e^n over the elements the grain at x_q^n overlaps (without exact_momentum: PCM the one holding x_q^n, OCM its
// overlap fractions; test::grain_fields) and u^n(x_q^n) over its shares there (PCM's P1 weights or OCM's overlap
// shares at x^n: session 27, H7), so that E's pressure and fluid-velocity parts are time-level differences of states,
// and the held force's trapezoid is checked against them instead of read back from the stepper.
template <int dim>
void start_fields(const test::PeriodicBoxLiquid<dim>& run, const std::vector<Vec<dim>>& x, const std::vector<double>& p,
                  const std::vector<double>& u, bool overlap, std::vector<Vec<dim>>& fp, std::vector<Vec<dim>>& ux) {
  const test::Shares sh = overlap ? test::ocm_shares<dim>(run, x) : test::pcm_shares<dim>(run, x);
  test::grain_fields<dim>(run, sh, p, u, fp, ux);
}

// A rotor (a freely rotating fixed set about its centre of mass, its centre imposed) in the periodic box, `steps` of
// dt; OCM or PCM; staggered with exact_momentum, or the predictor-corrector.
template <int dim>
Record run_rotor(const Set<dim>& set, const Vec<dim>& origin, const Motion<dim>& motion, double side, int cells,
                 int steps, double dt, PorosityMethod porosity, CouplingScheme scheme) {
  test::PeriodicBoxLiquid<dim> run(side, cells, rho_f, mu);
  for (std::size_t k = 0; k < set.centres.size(); ++k)
    run.grains.set_fixed_group(run.grains.add_grain(run.wrap(set.centres[k] + origin), set.radius, set.densities[k], 0),
                               0);
  run.grains.set_fixed_motion(0, motion);
  run.close();
  CoupledParameters cp;
  cp.drag = DragLaw::di_felice;
  cp.drag_linearisation = DragLinearisation::picard;
  cp.porosity = porosity;
  cp.scheme = scheme;
  const bool corrector = scheme == CouplingScheme::predictor_corrector;
  cp.exact_momentum = !corrector;
  CoupledStepper<dim> stepper(run.grains, run.fluid, run.m, cp);
  const double scale = dt * std::abs(motion.torque), h = element_size<dim>(side, cells);
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  if constexpr (dim == 3) n = run.grains.fixed_set_axis(0);
  const Eigen::Matrix3d across = Eigen::Matrix3d::Identity() - n * n.transpose();
  const double inertia = run.grains.fixed_set_inertia(0);
  const Vec<dim> c = run.grains.fixed_set_rotation_centre(0);  // imposed: fixed
  EXPECT_GT(cut_plane_clearance<dim>(c, side, cells), 1e-5);
  Record rec;
  const auto worst = [](double& w, const Eigen::Vector3d& v) { w = std::max(w, v.norm()); };
  const std::size_t nq = run.grains.n_particles();
  Eigen::Vector3d lag_sum[5] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                                Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  for (int s = 0; s < steps; ++s) {
    const std::vector<double> u0 = run.fluid.velocity(), p0 = run.fluid.pressure();
    const double w0 = run.grains.fixed_set_angular_velocity(0);
    std::vector<Vec<dim>> v0, x0;
    for (std::size_t q = 0; q < nq; ++q) {
      v0.push_back(run.grains.particle_velocity(static_cast<int>(q)));
      x0.push_back(run.grains.particle_position(static_cast<int>(q)));
    }
    const CoupledReport report = stepper.step(dt);
    EXPECT_EQ(report.n_outside_mesh, 0);
    rec.stiffness = std::max(rec.stiffness, report.max_implicit_factor);
    const double dw = run.grains.fixed_set_angular_velocity(0) - w0;
    const Eigen::Vector3d spin = n * (inertia * dw - dt * motion.torque);
    const auto& beta = stepper.exchange_coefficients();
    const auto& xq = stepper.fluid_step_centres();
    const double u_scale = std::max(largest_norm(run.fluid.velocity()), 1e-300);
    if (!corrector) {
      std::vector<Vec<dim>> impulse(nq);
      for (std::size_t q = 0; q < nq; ++q) impulse[q] = dt * beta[q] * turn<dim>(n, dw, run.nearest(xq[q] - c));
      const test::Shares ocm = porosity == PorosityMethod::overlap ? test::ocm_shares<dim>(run, xq) : test::Shares{};
      const test::Shares* shares = porosity == PorosityMethod::overlap ? &ocm : nullptr;
      const test::AngularParts pc =
          test::angular_parts<dim>(run, stepper, rho_f, c, u0, v0, impulse, dt, Vec<dim>::Zero(), shares);
      const Eigen::Vector3d r = test::fluid_angular_change<dim>(run, rho_f, c, u0) + spin + across * pc.received;
      if (s == 0) rec.first = r.norm() / scale;
      worst(rec.identity, (r - pc.predicted()) / scale);
      worst(rec.identity, pc.fluid_identity / scale);
      rec.identity = std::max(rec.identity, std::abs(n.dot(pc.received) - (inertia * dw - dt * motion.torque)) / scale);
      worst(rec.largest_r, r / scale);
      worst(rec.kick, pc.kick / scale);
      rec.first_moment = std::max(rec.first_moment, pc.first_moment / h);
      rec.share_check = std::max(rec.share_check, pc.share_check / u_scale);
      const double part[4] = {pc.drag.norm(), pc.viscous.norm(), pc.mass.norm(), pc.pressure.norm()};
      for (int k = 0; k < 4; ++k) rec.part[k] = std::max(rec.part[k], part[k] / scale);
      // each part's linear sum is zero: every arm moved by a fixed vector leaves it unchanged
      const Vec<dim> moved = Vec<dim>::Constant(0.3 * h);
      const test::AngularParts ps =
          test::angular_parts<dim>(run, stepper, rho_f, c, u0, v0, impulse, dt, moved, shares);
      worst(rec.linear, (ps.mass - pc.mass) / scale);
      worst(rec.linear, (ps.viscous - pc.viscous) / scale);
      worst(rec.linear, (ps.pressure - pc.pressure) / scale);
      worst(rec.linear, (ps.drag - pc.drag) / scale);
      worst(rec.linear, (ps.kick - pc.kick) / scale);
      continue;
    }
    // (b) the predictor-corrector: the arms at the start (x^n), predicted (x*) and their mean
    std::vector<Vec<dim>> rn(nq), rs(nq), rbar(nq);
    for (std::size_t q = 0; q < nq; ++q) {
      rn[q] = run.nearest(x0[q] - c);
      rs[q] = run.nearest(xq[q] - c);
      rbar[q] = 0.5 * (rn[q] + rs[q]);
    }
    const auto& force = stepper.fluid_force();  // F_q as held (the trapezoidal mean, from v^n)
    Eigen::Vector3d received = Eigen::Vector3d::Zero();
    for (std::size_t q = 0; q < nq; ++q)
      received +=
          dt * test::moment(rbar[q], force[q]) - 0.5 * dt * beta[q] * test::moment(rn[q], turn<dim>(n, dw, rn[q]));
    // vbar_q = (v_q^n + w* n x r*_q) / 2: w* fitted to the fluid's drag rows V_a gamma_a v_d,a = sum_q beta_q s*_qa
    // vbar_q, each summed over a node's periodic copies
    const bool overlap = porosity == PorosityMethod::overlap;
    const test::Shares sh = overlap ? test::ocm_shares<dim>(run, xq) : test::pcm_shares<dim>(run, xq);
    const auto source = run.fluid.periodic_sources();
    const auto rep = [&](std::size_t a) { return source[a] >= 0 ? std::size_t(source[a]) : a; };
    const std::size_t nodes = run.m.nodes().size();
    std::vector<Vec<dim>> target(nodes, Vec<dim>::Zero()), known(nodes, Vec<dim>::Zero()),
        per_w(nodes, Vec<dim>::Zero());
    const auto& gamma = stepper.drag_coefficient();
    const auto& vd = stepper.drag_velocity();
    const auto& volume = stepper.lumped_nodal_volume();
    for (std::size_t a = 0; a < nodes; ++a) target[rep(a)] += volume[a] * gamma[a] * test::node_vector<dim>(vd, a);
    for (std::size_t q = 0; q < nq; ++q)
      for (std::size_t j = 0; j < sh.node[q].size(); ++j) {
        const std::size_t a = rep(std::size_t(sh.node[q][j]));
        known[a] += 0.5 * beta[q] * sh.weight[q][j] * v0[q];
        per_w[a] += 0.5 * beta[q] * sh.weight[q][j] * turn<dim>(n, 1.0, rs[q]);
      }
    double num = 0.0, den = 0.0, row = 0.0;
    for (std::size_t a = 0; a < nodes; ++a) {
      num += per_w[a].dot(target[a] - known[a]);
      den += per_w[a].squaredNorm();
      row = std::max(row, target[a].norm());
    }
    const double w_star = num / den;
    for (std::size_t a = 0; a < nodes; ++a)
      rec.fit = std::max(rec.fit, (target[a] - known[a] - w_star * per_w[a]).norm() / row);
    std::vector<Vec<dim>> vbar(nq);
    for (std::size_t q = 0; q < nq; ++q) vbar[q] = 0.5 * (v0[q] + turn<dim>(n, w_star, rs[q]));
    std::vector<Vec<dim>> fp_new, u_new;
    const test::AngularParts pc =
        test::corrector_parts<dim>(run, stepper, rho_f, c, u0, vbar, dt, fp_new, u_new, Vec<dim>::Zero(), &sh);
    const Eigen::Vector3d lag = received - pc.received;
    // the parts from the states: the start's F_p^n, u^n(x^n) (start_fields, from p^n, u^n at x^n), the corrector's
    // F_p^{n+1}, u^{n+1}(x*) (corrector_parts, from p^{n+1}, u^{n+1} at x*), vbar (the drag rows), dw; their sum is E
    // only if the held force is the trapezoid F_q = (F_p^n + F_p^{n+1}) / 2 + beta_q ((u^n(x^n) + u^{n+1}(x*)) / 2 -
    // v^n) of those states (asserted too, of the largest |F_q|)
    std::vector<Vec<dim>> fp_start, u_start;
    start_fields<dim>(run, x0, p0, u0, overlap, fp_start, u_start);
    double largest_force = 0.0, trapezoid = 0.0;
    for (std::size_t q = 0; q < nq; ++q) {
      const Vec<dim> mean = 0.5 * (fp_start[q] + fp_new[q]) + beta[q] * (0.5 * (u_start[q] + u_new[q]) - v0[q]);
      largest_force = std::max(largest_force, force[q].norm());
      trapezoid = std::max(trapezoid, (force[q] - mean).norm());
    }
    rec.trapezoid = std::max(rec.trapezoid, trapezoid / largest_force);
    Eigen::Vector3d e[4] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                            Eigen::Vector3d::Zero()};
    for (std::size_t q = 0; q < nq; ++q) {
      const Vec<dim> reaction = fp_new[q] + beta[q] * (u_new[q] - vbar[q]);
      e[0] += dt * test::moment(Vec<dim>(rbar[q] - rs[q]), reaction);
      e[1] += 0.5 * dt * test::moment(rbar[q], Vec<dim>(fp_start[q] - fp_new[q]));
      e[2] += 0.5 * dt * test::moment(rbar[q], Vec<dim>(beta[q] * (u_start[q] - u_new[q])));
      e[3] += dt * (test::moment(rbar[q], Vec<dim>(beta[q] * (vbar[q] - v0[q]))) -
                    0.5 * beta[q] * test::moment(rn[q], turn<dim>(n, dw, rn[q])));
    }
    const Eigen::Vector3d r = test::fluid_angular_change<dim>(run, rho_f, c, u0) + spin + across * received;
    if (s == 0) rec.first = r.norm() / scale;
    worst(rec.identity, (r - pc.predicted() - lag) / scale);
    worst(rec.identity, pc.fluid_identity / scale);
    worst(rec.identity, (lag - e[0] - e[1] - e[2] - e[3]) / scale);
    rec.identity = std::max(rec.identity, std::abs(n.dot(received) - (inertia * dw - dt * motion.torque)) / scale);
    worst(rec.largest_r, r / scale);
    worst(rec.lag, lag / scale);
    for (int k = 0; k < 4; ++k) worst(rec.lag_part[k], e[k] / scale), lag_sum[k] += e[k] / scale;
    lag_sum[4] += lag / scale;
    if (std::getenv("GRAINFLOW_PRINT_LAG"))
      std::printf("  step %d: E %.3e, E_arm %.3e, E_p %.3e, E_u %.3e, E_v %.3e, D %.3e (along n)\n", s,
                  n.dot(lag) / scale, n.dot(e[0]) / scale, n.dot(e[1]) / scale, n.dot(e[2]) / scale,
                  n.dot(e[3]) / scale, n.dot(pc.drag) / scale);
    rec.first_moment = std::max(rec.first_moment, pc.first_moment / h);
    rec.share_check = std::max(rec.share_check, pc.share_check / u_scale);
    const double part[4] = {pc.drag.norm(), pc.viscous.norm(), pc.mass.norm(), pc.pressure.norm()};
    for (int k = 0; k < 4; ++k) rec.part[k] = std::max(rec.part[k], part[k] / scale);
  }
  rec.w_end = run.grains.fixed_set_angular_velocity(0);
  for (int k = 0; k < 5; ++k) rec.lag_sum[k] = lag_sum[k].norm();
  return rec;
}

void print(const char* what, const Record& r) {
  std::printf(
      "[angular balance] %s: w %.4g rad/s at the end; of the scale: |R_1| %.1e, worst identity %.1e, largest |R| "
      "%.3g, D %.3g, V %.3g, C %.3g, Pi %.3g, K %.1e; the parts' linear sums %.1e; |xbar - r| %.1e of h; u*(x_q) "
      "against the stepper's %.1e of |u|",
      what, r.w_end, r.first, r.identity, r.largest_r, r.part[0], r.part[1], r.part[2], r.part[3], r.kick, r.linear,
      r.first_moment, r.share_check);
  if (r.lag > 0.0)
    std::printf(
        "; the trapezoid's lag E %.3g (arms %.3g, pressure %.3g, fluid velocity %.3g, grains' velocity %.3g), "
        "the drag rows' fit %.1e, the held force against the states' trapezoid %.1e; summed over the run E %.3g "
        "(arms %.3g, pressure %.3g, fluid velocity %.3g, grains' velocity %.3g)",
        r.lag, r.lag_part[0], r.lag_part[1], r.lag_part[2], r.lag_part[3], r.fit, r.trapezoid, r.lag_sum[4],
        r.lag_sum[0], r.lag_sum[1], r.lag_sum[2], r.lag_sum[3]);
  std::printf("; largest implicit factor %.3g", r.stiffness);
  if (r.cluster > 0.0)
    std::printf("; the kick's rotational part %.3g; the linear balance %.1e of m |v_0|", r.cluster, r.momentum);
  std::printf("\n");
}

void expect_balanced(const Record& r, const std::string& what, bool from_rest_exact = true) {
  EXPECT_GT(std::abs(r.w_end), 1e-3) << what;  // it turns
  if (from_rest_exact) {
    EXPECT_LT(r.first, 1e-10) << what;
  }
  EXPECT_LT(r.identity, 1e-9) << what;
  EXPECT_LT(r.first_moment, 1e-12) << what;  // the shares reproduce the arms (exact overlap centroids)
  EXPECT_LT(r.share_check, 1e-12) << what;   // the test's shares are the stepper's
}

// The four spheres of test_angular_balance.cpp's 3D set (1 mm, 1.2 mm apart along z, two of 1050 and two of 2000
// kg/m^3) in its 1.6 cm cube of liquid (8^3 cells, h = 2 mm: d/h = 0.5), about n = (1, 2, 2) / 3 across z = 0.
constexpr double L3 = 0.016, r3 = 5e-4;
constexpr int cells3 = 8;
Set<3> spheres() { return test::four_spheres_along_z(r3); }
Motion<3> tilted_rotor() {
  Motion<3> m;
  m.free_rotation = true;
  m.rotation_axis.direction = Eigen::Vector3d(1.0, 2.0, 2.0) / 3.0;
  m.torque = 2e-11;
  return m;
}
const Vec<3> origin3(0.44 * L3, 0.5 * L3 + 3.7e-4, 3e-4);

// The 2D row: 8 disks of 0.5 mm (d/h 0.4 in the 2 x 2 cm box of 16^2 cells, 1.25 mm cells), 0.6 mm apart, glass and
// steel, straddling x = 0 (their middle 0.3 mm right of it, 0.37 mm off the middle in y).
constexpr double L2 = 0.02;
constexpr int cells2 = 16;
Set<2> row() {
  Set<2> s{{}, {}, 2.5e-4};
  for (int k = 0; k < 8; ++k)
    s.centres.push_back(Vec<2>((k - 3.5) * 6e-4, 0.0)), s.densities.push_back(k < 4 ? 2500.0 : 8000.0);
  return s;
}
Motion<2> rotor2() {
  Motion<2> m;
  m.free_rotation = true;
  m.torque = 1e-6;
  return m;
}
const Vec<2> origin2(3e-4, 0.5 * L2 + 3.7e-4);

// (a) A free cluster (one body, not a fixed set) thrown into the box, staggered, exact_momentum, OCM or PCM: about its
// centre of mass at the step's start, R = dL_fluid + (what the cluster received, dt T_F - sum_q r_q x I_q) = C + dt (V
// + Pi - D) + K with the kick's impulses I_q = dt beta_q (dv_b + dw_b x r_q) (the file comment; in 2D what it received
// is I dw exactly, asserted: no contacts, A constant over the sub-steps; in 3D the grains' explicit gyroscopic term and
// the world inertia's turn over the sub-steps move I w off it). with_turn = false books the kick without dw_b x r_q
// (R then misses by its moment). Also the linear balance dP_fluid + m dv_b = 0.
template <int dim>
struct Cluster {
  std::vector<Vec<dim>> centres;
  std::vector<double> radii;
  double density;
  Vec<dim> v;
  typename Dim<dim>::Spin w;
  double side;
  int cells;
};

template <int dim>
Record run_cluster(const Cluster<dim>& cl, PorosityMethod porosity, int steps, double dt, bool with_turn = true) {
  using Spin = typename Dim<dim>::Spin;
  test::PeriodicBoxLiquid<dim> run(cl.side, cl.cells, rho_f, mu);
  const int body = run.grains.add_cluster(cl.centres, cl.radii, cl.density, 0, cl.v);
  const auto b = std::size_t(body);
  run.grains.bodies.omega[b] = cl.w;
  run.close();
  CoupledParameters cp;
  cp.drag = DragLaw::di_felice;
  cp.drag_linearisation = DragLinearisation::picard;
  cp.porosity = porosity;
  cp.exact_momentum = true;
  CoupledStepper<dim> stepper(run.grains, run.fluid, run.m, cp);
  const double mass = 1.0 / run.grains.bodies.inverse_mass[b];
  // its initial angular momentum |I w_0| (principal inertia, the body frame's w)
  double l0 = 0.0;
  if constexpr (dim == 2) {
    l0 = std::abs(cl.w[0]) / run.grains.bodies.inverse_inertia[b][0];
  } else {
    const Eigen::Matrix3d rot = run.grains.bodies.q[b].toRotationMatrix();
    l0 = (rot * (rot.transpose() * cl.w).cwiseQuotient(run.grains.bodies.inverse_inertia[b])).norm();
  }
  const double scale = l0, h = element_size<dim>(cl.side, cl.cells);
  Record rec;
  const auto worst = [](double& w, const Eigen::Vector3d& v) { w = std::max(w, v.norm()); };
  const std::size_t nq = run.grains.n_particles();
  for (std::size_t q = 0; q < nq; ++q)
    if (run.wrap(run.grains.particle_position(static_cast<int>(q))) !=
        run.grains.particle_position(static_cast<int>(q)))
      ++rec.outside;
  for (int s = 0; s < steps; ++s) {
    const Vec<dim> c = run.grains.bodies.x[b], v_start = run.grains.bodies.v[b];
    EXPECT_GT(cut_plane_clearance<dim>(c, cl.side, cl.cells), 1e-9);
    const Spin w0 = run.grains.bodies.omega[b];
    const std::vector<double> u0 = run.fluid.velocity();
    std::vector<Vec<dim>> v0;
    for (std::size_t q = 0; q < nq; ++q) v0.push_back(run.grains.particle_velocity(static_cast<int>(q)));
    const CoupledReport report = stepper.step(dt);
    EXPECT_EQ(report.n_outside_mesh, 0);
    rec.stiffness = std::max(rec.stiffness, report.max_implicit_factor);
    const Vec<dim> dv = run.grains.bodies.v[b] - v_start;
    const Spin dw = run.grains.bodies.omega[b] - w0;
    const auto& beta = stepper.exchange_coefficients();
    const auto& xq = stepper.fluid_step_centres();
    // the kick's impulses I_q = dt beta_q (dv_b + dw_b x r_q), r_q = x_q - x_b^n (the cluster's own arms: x_q are
    // its grains' own positions, not wrapped), with_turn = false without dw_b x r_q; what the cluster received about
    // x_b^n, `held` = dt T_F - sum_q r_q x I_q, T_F = sum_q r_q x F_q from the stepper's fluid_force
    std::vector<Vec<dim>> impulse(nq);
    Eigen::Vector3d held = Eigen::Vector3d::Zero(), turn = Eigen::Vector3d::Zero();
    Vec<dim> weighted = Vec<dim>::Zero();
    double beta_sum = 0.0;
    for (std::size_t q = 0; q < nq; ++q) {
      const Vec<dim> arm = xq[q] - c;
      const Vec<dim> turn_q = dt * beta[q] * Dim<dim>::spin_cross(dw, arm);
      impulse[q] = dt * beta[q] * dv + (with_turn ? turn_q : Vec<dim>::Zero());
      held += dt * test::moment(arm, stepper.fluid_force()[q]) - test::moment(arm, impulse[q]);
      turn += test::moment(arm, turn_q);
      beta_sum += beta[q];
      weighted += beta[q] * xq[q];
    }
    if constexpr (dim == 2)  // 2D: I dw is what it received (its rotation row of A, summed over the sub-steps)
      rec.identity =
          std::max(rec.identity, std::abs(dw[0] / run.grains.bodies.inverse_inertia[b][0] - held.z()) / scale);
    const Vec<dim> centroid = weighted / beta_sum;  // B about the beta-weighted centre: its rank (3D)
    Eigen::Matrix3d stiffness = Eigen::Matrix3d::Zero();
    for (std::size_t q = 0; q < nq; ++q) {
      Eigen::Vector3d r = Eigen::Vector3d::Zero();
      r.head<dim>() = xq[q] - centroid;
      stiffness += beta[q] * (r.squaredNorm() * Eigen::Matrix3d::Identity() - r * r.transpose());
    }
    if constexpr (dim == 3) {
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(stiffness);
      rec.b_ratio = std::min(rec.b_ratio, eigen.eigenvalues().minCoeff() / eigen.eigenvalues().maxCoeff());
    }
    const test::Shares ocm = porosity == PorosityMethod::overlap ? test::ocm_shares<dim>(run, xq) : test::Shares{};
    const test::Shares* shares = porosity == PorosityMethod::overlap ? &ocm : nullptr;
    const test::AngularParts pc =
        test::angular_parts<dim>(run, stepper, rho_f, c, u0, v0, impulse, dt, Vec<dim>::Zero(), shares);
    const Eigen::Vector3d r = test::fluid_angular_change<dim>(run, rho_f, c, u0) + held;
    worst(rec.identity, (r - pc.predicted()) / scale);
    worst(rec.identity, pc.fluid_identity / scale);
    worst(rec.identity, (pc.received - held) / scale);  // the test's shares and the stepper's agree on it
    if (s == 0) rec.first = r.norm() / scale;
    if (std::getenv("GRAINFLOW_PRINT_LAG"))
      std::printf("  step %d: R - predicted %.2e, fluid rows %.2e, received - held %.2e, turn %.2e\n", s,
                  (r - pc.predicted()).norm() / scale, pc.fluid_identity.norm() / scale,
                  (pc.received - held).norm() / scale, turn.norm() / scale);
    // the linear balance, of m |v_0|
    const Vec<dim> dp = test::fluid_momentum_change<dim>(run.m, rho_f, run.fluid.porosity(), run.fluid.velocity(), u0);
    rec.momentum = std::max(rec.momentum, (dp + mass * dv).norm() / (mass * cl.v.norm()));
    worst(rec.largest_r, r / scale);
    worst(rec.kick, pc.kick / scale);
    worst(rec.cluster, turn / scale);
    const test::AngularParts ps =
        test::angular_parts<dim>(run, stepper, rho_f, c, u0, v0, impulse, dt, Vec<dim>::Constant(0.3 * h), shares);
    worst(rec.linear, (ps.mass - pc.mass) / scale);
    worst(rec.linear, (ps.viscous - pc.viscous) / scale);
    worst(rec.linear, (ps.pressure - pc.pressure) / scale);
    worst(rec.linear, (ps.drag - pc.drag) / scale);
    worst(rec.linear, (ps.kick - pc.kick) / scale);
    rec.first_moment = std::max(rec.first_moment, pc.first_moment / h);
    rec.share_check = std::max(rec.share_check, pc.share_check / std::max(largest_norm(run.fluid.velocity()), 1e-300));
    const double part[4] = {pc.drag.norm(), pc.viscous.norm(), pc.mass.norm(), pc.pressure.norm()};
    for (int k = 0; k < 4; ++k) rec.part[k] = std::max(rec.part[k], part[k] / scale);
  }
  rec.w_end = run.grains.bodies.omega[b].norm();
  return rec;
}

// The 2D cluster: four disks (radii 0.3, 0.2, 0.25 and 0.15 mm, glass, in an L) at (20, -10) mm/s and 30 rad/s in the
// 2 x 2 cm box; the 3D one: the four spheres of the rotor in a straight row (one of 1500 kg/m^3: B singular along its
// line) at (10, -5, 4) mm/s and 20 rad/s about (1, 2, 2)/3, in the 1.6 cm cube.
Cluster<2> cluster2() {
  const Vec<2> at(0.43 * L2, 0.52 * L2);
  return {{at, at + Vec<2>(7e-4, 0.0), at + Vec<2>(7e-4, 6e-4), at + Vec<2>(-6e-4, 4e-4)},
          {3e-4, 2e-4, 2.5e-4, 1.5e-4},
          2500.0,
          Vec<2>(0.02, -0.01),
          Dim<2>::Spin::Constant(30.0),
          L2,
          cells2};
}
Cluster<3> cluster3() {
  Cluster<3> c{{}, {}, 1500.0, Vec<3>(0.01, -0.005, 0.004), Eigen::Vector3d(1.0, 2.0, 2.0) * 20.0 / 3.0, L3, cells3};
  for (int k = 0; k < 4; ++k)
    c.centres.push_back(Vec<3>(0.44 * L3, 0.52 * L3, 0.5 * L3 + 3.7e-4 + (k - 1.5) * 1.2e-3)), c.radii.push_back(r3);
  return c;
}

// Across periodic faces (review RH3, session 27): a cluster's grains keep their offsets from its centre, which the
// grain solver wraps into the box, so grains beyond a face lie outside it and the kick's arms x_q - x_beta (and
// hold_forces' x_q - x_b) are the cluster's own, not images; the shares of a grain outside the box go to the nodes
// across the face. The 2D cluster of cluster2 (the same disks, another L) about the corner (0, 0), thrown at (-20, -10)
// mm/s so that its centre wraps across x = 0 and y = 0 during the run; the 3D one four spheres not in a line (B of full
// rank: the pseudo-inverse keeps all three directions) across x = 0 and z = 0 at (10, -5, -4) mm/s.
Cluster<2> corner_cluster2() {
  const Vec<2> at(3e-4, 2e-4);
  return {{at + Vec<2>(-7e-4, 0.0), at + Vec<2>(4e-4, 0.0), at + Vec<2>(4e-4, -6e-4), at + Vec<2>(-3e-4, 5e-4)},
          {3e-4, 2e-4, 2.5e-4, 1.5e-4},
          2500.0,
          Vec<2>(-0.02, -0.01),
          Dim<2>::Spin::Constant(30.0),
          L2,
          cells2};
}
Cluster<3> bent_cluster3() {
  const Vec<3> at(2e-4, 0.5 * L3 + 3.7e-4, 3e-4);
  Cluster<3> c{{at + Vec<3>(-6e-4, 0.0, -6e-4), at + Vec<3>(6e-4, 0.0, -6e-4), at + Vec<3>(6e-4, 9e-4, 3e-4),
                at + Vec<3>(-3e-4, -6e-4, 9e-4)},
               {r3, r3, r3, r3},
               1500.0,
               Vec<3>(0.01, -0.005, -0.004),
               Eigen::Vector3d(1.0, 2.0, 2.0) * 20.0 / 3.0,
               L3,
               cells3};
  return c;
}

}  // namespace

// (a) OCM, staggered, exact_momentum: the rotors of 2D and 3D, 20 and 10 steps of 10 ms, and the same rotors with PCM
// (whose D, the lumped drag's moment, the OCM one is compared with).
TEST(AngularBalanceOcm, RotorsBalanceWithTheOverlapSharesIn2DAnd3D) {
  for (const PorosityMethod porosity : {PorosityMethod::overlap, PorosityMethod::centroid}) {
    const bool ocm = porosity == PorosityMethod::overlap;
    const Record r2 = run_rotor<2>(row(), origin2, rotor2(), L2, cells2, 20, 0.01, porosity, CouplingScheme::staggered);
    const std::string what2 = std::string(ocm ? "OCM" : "PCM") + " 2D rotor across x = 0";
    print(what2.c_str(), r2);
    expect_balanced(r2, what2);
    EXPECT_LT(r2.kick, 1e-9) << what2;
    EXPECT_LT(r2.linear, 1e-9) << what2;
    const Record r3 =
        run_rotor<3>(spheres(), origin3, tilted_rotor(), L3, cells3, 10, 0.01, porosity, CouplingScheme::staggered);
    const std::string what3 = std::string(ocm ? "OCM" : "PCM") + " 3D rotor about (1, 2, 2)/3 across z = 0";
    print(what3.c_str(), r3);
    expect_balanced(r3, what3);
    EXPECT_LT(r3.kick, 1e-9) << what3;
    EXPECT_LT(r3.linear, 1e-9) << what3;
  }
}

// (b) The predictor-corrector (PCM): the same rotors, 20 and 10 steps of 10 ms.
TEST(AngularBalancePredictorCorrector, RotorsBalanceWithTheTrapezoidsLagIn2DAnd3D) {
  const Record r2 = run_rotor<2>(row(), origin2, rotor2(), L2, cells2, 20, 0.01, PorosityMethod::centroid,
                                 CouplingScheme::predictor_corrector);
  print("predictor-corrector 2D rotor across x = 0", r2);
  expect_balanced(r2, "predictor-corrector 2D rotor", false);
  EXPECT_LT(r2.fit, 1e-12);
  EXPECT_LT(r2.trapezoid, 1e-12);  // the held force is the trapezoid of the states (round-off)
  const Record r3 = run_rotor<3>(spheres(), origin3, tilted_rotor(), L3, cells3, 10, 0.01, PorosityMethod::centroid,
                                 CouplingScheme::predictor_corrector);
  print("predictor-corrector 3D rotor about (1, 2, 2)/3 across z = 0", r3);
  expect_balanced(r3, "predictor-corrector 3D rotor", false);
  EXPECT_LT(r3.fit, 1e-12);
  EXPECT_LT(r3.trapezoid, 1e-12);
}

// (b) The predictor-corrector with OCM shares (session 27, H7): the same rotors and steps, the corrector's fluid step's
// parts with the overlap shares at x* (D's spread, u^{n+1}(x*), F_p^{n+1} from the overlap fractions), the start's
// fields with those at x^n, the drag rows' fit with those at x*: the same identity (**), to the same tolerances.
TEST(AngularBalancePredictorCorrector, RotorsBalanceWithOverlapSharesIn2DAnd3D) {
  const Record r2 = run_rotor<2>(row(), origin2, rotor2(), L2, cells2, 20, 0.01, PorosityMethod::overlap,
                                 CouplingScheme::predictor_corrector);
  print("predictor-corrector OCM 2D rotor across x = 0", r2);
  expect_balanced(r2, "predictor-corrector OCM 2D rotor", false);
  EXPECT_LT(r2.fit, 1e-12);
  EXPECT_LT(r2.trapezoid, 1e-12);
  const Record r3 = run_rotor<3>(spheres(), origin3, tilted_rotor(), L3, cells3, 10, 0.01, PorosityMethod::overlap,
                                 CouplingScheme::predictor_corrector);
  print("predictor-corrector OCM 3D rotor about (1, 2, 2)/3 across z = 0", r3);
  expect_balanced(r3, "predictor-corrector OCM 3D rotor", false);
  EXPECT_LT(r3.fit, 1e-12);
  EXPECT_LT(r3.trapezoid, 1e-12);
}

// (b) The trapezoid's lag against dt: the 2D rotor over the same 0.1 s at dt = 10, 5, 2.5 ms.
TEST(AngularBalancePredictorCorrector, TrapezoidsLagFallsWithTheStep) {
  double previous[3] = {0.0, 0.0, 0.0};  // the last dt's summed lag, largest step's lag and D
  for (int k = 0; k < 3; ++k) {
    const double dt = 0.01 / (1 << k);
    const int steps = 10 << k;
    const Record r = run_rotor<2>(row(), origin2, rotor2(), L2, cells2, steps, dt, PorosityMethod::centroid,
                                  CouplingScheme::predictor_corrector);
    // of T t: the run's summed lag over the torque's impulse, its largest step's over dt T
    const double summed = r.lag_sum[4] / steps, per_step = r.lag, drag = r.part[0];
    std::printf(
        "[angular balance] predictor-corrector 2D rotor, dt %.4g s: summed lag %.3e of T t (fluid velocity "
        "%.3e, grains' velocity %.3e), largest step's %.3e of dt T, D %.3e, identity %.1e, a %.3g\n",
        dt, summed, r.lag_sum[2] / steps, r.lag_sum[3] / steps, per_step, drag, r.identity, r.stiffness);
    EXPECT_LT(r.identity, 1e-9);
    if (k > 0) {
      std::printf("  ratios %.3f (summed), %.3f (largest step), D %.3f\n", previous[0] / summed, previous[1] / per_step,
                  previous[2] / drag);
      // first order in dt over the run (ratio 2; a lag that did not fall with dt, ratio 1, fails), and D not: the
      // lumped drag's moment is the space discretisation's (within 15 %)
      EXPECT_GT(previous[0] / summed, 1.7);
      EXPECT_LT(previous[0] / summed, 2.6);
      EXPECT_NEAR(previous[2] / drag, 1.0, 0.15);
    }
    previous[0] = summed, previous[1] = per_step, previous[2] = drag;
  }
}

// (a) The free clusters, OCM and PCM, 20 steps of 5 ms (2D) and 10 of 10 ms (3D): the identity with the kick's
// rotational part dt beta_q dw_b x r_q, which is not small (without it the identity misses: measured below).
TEST(AngularBalanceOcm, FreeClusterBalancesWithItsRotationsBackwardEulerPart) {
  for (const PorosityMethod porosity : {PorosityMethod::overlap, PorosityMethod::centroid}) {
    const std::string ocm = porosity == PorosityMethod::overlap ? "OCM" : "PCM";
    const Record r2 = run_cluster<2>(cluster2(), porosity, 20, 0.005);
    const Record r3 = run_cluster<3>(cluster3(), porosity, 10, 0.01);
    for (const Record* r : {&r2, &r3}) {
      const std::string what = ocm + (r == &r2 ? " 2D free cluster" : " 3D free cluster (a straight row)");
      print(what.c_str(), *r);
      EXPECT_GT(r->largest_r, 0.01) << what;  // the balance is not empty (the cluster spins down)
      EXPECT_LT(r->identity, 1e-9) << what;
      EXPECT_LT(r->momentum, 1e-10) << what;  // test_momentum.cpp's tolerance for the linear balance
      EXPECT_LT(r->kick, 1e-9) << what;
      EXPECT_LT(r->linear, 1e-9) << what;
      EXPECT_LT(r->first_moment, 1e-12) << what;
      EXPECT_LT(r->share_check, 1e-12) << what;
      EXPECT_GT(r->cluster, 1e-3) << what;  // the rotational part is not small
    }
  }
  // the kick booked without its rotational part dt beta_q dw x r_q: the identity misses by it
  const Record old2 = run_cluster<2>(cluster2(), PorosityMethod::overlap, 20, 0.005, false);
  const Record old3 = run_cluster<3>(cluster3(), PorosityMethod::overlap, 10, 0.01, false);
  std::printf(
      "[angular balance] OCM free clusters booked without the kick's rotational part: worst identity %.3g "
      "(2D), %.3g (3D)\n",
      old2.identity, old3.identity);
  EXPECT_GT(old2.identity, 1e-3);
  EXPECT_GT(old3.identity, 1e-3);
  // the straight row's B is singular along its line (about its beta-weighted centre): its generalised mass I + dt B -
  // m' [d]x^T [d]x stays positive definite (I > 0), nothing is dropped (session 27's pseudo-inverse is gone)
  const Record row3 = run_cluster<3>(cluster3(), PorosityMethod::centroid, 10, 0.01);
  std::printf("[angular balance] 3D straight row: B's smallest eigenvalue %.1e of its largest, identity %.2e\n",
              row3.b_ratio, row3.identity);
  EXPECT_LT(row3.b_ratio, 1e-12);
  EXPECT_LT(row3.identity, 1e-9);
}

// (a) Free clusters across periodic faces (review RH3, session 27), OCM and PCM, 20 steps of 5 ms (2D) and 10 of 10 ms
// (3D): the same identity and linear balance as FreeClusterBalancesWithItsRotationsBackwardEulerPart, with grains
// outside the box and, in 3D, a cluster whose B has full rank.
TEST(AngularBalanceOcm, FreeClusterAcrossPeriodicFacesBalances) {
  for (const PorosityMethod porosity : {PorosityMethod::overlap, PorosityMethod::centroid}) {
    const std::string ocm = porosity == PorosityMethod::overlap ? "OCM" : "PCM";
    const Record r2 = run_cluster<2>(corner_cluster2(), porosity, 20, 0.005);
    const Record r3 = run_cluster<3>(bent_cluster3(), porosity, 10, 0.01);
    for (const Record* r : {&r2, &r3}) {
      const std::string what =
          ocm + (r == &r2 ? " 2D free cluster about the corner" : " 3D bent cluster across x, z = 0");
      print(what.c_str(), *r);
      EXPECT_GT(r->outside, 0) << what;  // it straddles a face: some grains lie outside the box
      EXPECT_GT(r->largest_r, 0.01) << what;
      EXPECT_LT(r->identity, 1e-9) << what;
      EXPECT_LT(r->momentum, 1e-10) << what;
      EXPECT_LT(r->kick, 1e-9) << what;
      EXPECT_LT(r->linear, 1e-9) << what;
      EXPECT_LT(r->first_moment, 1e-12) << what;
      EXPECT_LT(r->share_check, 1e-12) << what;
      EXPECT_GT(r->cluster, 1e-3) << what;
    }
    std::printf("[angular balance] %s 3D bent cluster: B's smallest eigenvalue %.3g of its largest\n", ocm.c_str(),
                r3.b_ratio);
    EXPECT_GT(r3.b_ratio, 0.01);  // not a straight row: B has full rank
  }
}
