#pragma once
// Test helper: the exact parts of the angular residual of one coupled step in a periodic box (Stokes, PCM point
// grains, the staggered scheme with exact_momentum; docs/coupling.md "Free sets in a fluid", *In a periodic box*,
// the angular balance over whole steps), about a point c with every arm the nearest image of x - c (the same at
// every copy of a periodic node), 2D and 3D; used by test_periodic_set_combinations.cpp (the 2D rotor) and
// test_angular_balance.cpp (the 3D rotor about a tilted axis and the wheel, whose centre moves) and
// test_angular_balance_ocm_pc.cpp (with OCM shares, `shares`, and the predictor-corrector's corrector_parts, below).
//
// The fluid's discrete momentum equation (its assembly, fluid/solver.cpp: backward Euler, the consistent mass M_ab =
// int rho eps_h N_a N_b at its degree-2 rule (3 points in 2D, 4 in 3D), the viscous mu |e| eps_c grad N_a . grad N_b
// (and its symmetric part), the pressure -int p div(eps_h N_a e_c), the lumped drag |e| gamma_a / (dim + 1) (v_d,a -
// u_a)), summed over a periodic node's copies (whose rows the solve joins), holds at the solve's field u* = u^{n+1} - k
// (k the shared kick, rebuilt here from the grains' impulses I_q over their shares, as give_backward_euler_impulse
// does); a free set's implicit step received, per grain, the pressure force F_p,q and the drag beta_q (u*(x_q) -
// v_q^n) less its backward-Euler part I_q / dt, which the kick gives the fluid. So, with the moments about c,
//   dL_fluid + (what the set received about c) = C + dt (V + Pi - D) + K + (the fluid rows' residual),
// C = sum_a (m_a r_a - sum_b M_ab r_b) x du*_a the lumped masses' moment against the consistent ones' (the balance
// weighs du by the lumped m_a, the solve by M), V the viscous rows' moment, Pi = the pressure rows' moment + sum_q r_q
// x F_p,q, D = sum_q beta_q sum_a s_qa (r_a - r_q) x u*_a the lumped drag's moment about the point grains (the fluid
// gets beta_q s_qa (u*_a - v_q) at the nodes a, the grain beta_q (u*(x_q) - v_q) at x_q; sum_a s_qa r_a = r_q, so
// only u*'s spread over the shares has a moment), K the kick's moment in the lumped masses against sum_q r_q x I_q
// (zero: the shares reproduce the arms). Every part whose linear sum vanishes (C: the rule integrates rho eps N_b
// exactly, so M's column sums are the lumped masses; V: sum_a grad N_a = 0; Pi: with exact_momentum the grains'
// pressure force is the adjoint of the pressure rows' sum; D: the shares reproduce u*(x_q)) is the same about any
// point up to the cut planes' strip (nodes whose nearest image differs between two points).
// Moments are 3-vectors (2D: along z).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <utility>
#include <vector>

#include "grainflow/coupling/coupled_stepper.hpp"
#include "grainflow/coupling/overlap_transfer.hpp"
#include "grainflow/mesh/mesh.hpp"
#include "grainflow/mesh/point_locator.hpp"
#include "node_masses.hpp"
#include "periodic_liquid.hpp"

namespace grainflow::test {

inline Eigen::Vector3d moment(const Vec<2>& r, const Vec<2>& f) {
  return Eigen::Vector3d(0.0, 0.0, r.x() * f.y() - r.y() * f.x());
}
inline Eigen::Vector3d moment(const Vec<3>& r, const Vec<3>& f) { return r.cross(f); }

// A node's (dim values, node-major) vector.
template <int dim>
Vec<dim> node_vector(const std::vector<double>& u, std::size_t a) {
  Vec<dim> v;
  for (int k = 0; k < dim; ++k) v[k] = u[dim * a + std::size_t(k)];
  return v;
}

// sum_a m_a r_a x (u_a - u0_a), the arms the nearest images of x_a - c, the lumped masses at the step's porosity
// (node_masses, as the linear tests); `gross` gets sum_a |m_a r_a x (u_a - u0_a)|.
template <int dim>
Eigen::Vector3d fluid_angular_change(const PeriodicBoxLiquid<dim>& run, double rho, const Vec<dim>& c,
                                     const std::vector<double>& u0, double* gross = nullptr) {
  const auto masses = node_masses(run.m, run.fluid.porosity(), rho);
  const std::vector<double>& u = run.fluid.velocity();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  if (gross) *gross = 0.0;
  for (std::size_t a = 0; a < masses.size(); ++a) {
    const Eigen::Vector3d l = masses[a] * moment(run.nearest(run.m.nodes()[a] - c),
                                                 Vec<dim>(node_vector<dim>(u, a) - node_vector<dim>(u0, a)));
    sum += l;
    if (gross) *gross += l.norm();
  }
  return sum;
}

// The grains' node shares: per grain its nodes and weights (PCM: the P1 weights at x_q in the element holding it, or
// holding its image in the box, by brute force; OCM: OverlapTransfer's exact overlap shares, the copies of a periodic
// node as the stepper's), and for PCM that element (for the pressure force -V_q grad p^{n+1} there); per grain the
// elements it overlaps with its volume fraction in each (PCM: the one holding x_q, 1; OCM: |B_q ∩ e| / V_q, the sum
// of OverlapTransfer's dim + 1 shares in e), for the pressure force without exact_momentum, -V_q sum_e f_qe grad p_e
// (CoupledStepper::evaluate_fluid_fields; grain_fields below).
struct Shares {
  std::vector<std::vector<int>> node;
  std::vector<std::vector<double>> weight;
  std::vector<int> element;  // PCM only
  std::vector<std::vector<std::pair<int, double>>> fraction;
};

template <int dim>
Shares pcm_shares(const PeriodicBoxLiquid<dim>& run, const std::vector<Vec<dim>>& xq) {
  using Jacobian = Eigen::Matrix<double, dim, dim>;
  const auto& nodes = run.m.nodes();
  Shares s;
  s.node.resize(xq.size());
  s.weight.resize(xq.size());
  s.element.assign(xq.size(), -1);
  s.fraction.resize(xq.size());
  for (std::size_t q = 0; q < xq.size(); ++q)
    for (int e = 0; e < run.m.n_simplices(); ++e) {
      const auto& sx = run.m.simplices()[std::size_t(e)];
      Jacobian J;
      for (int k = 0; k < dim; ++k) J.col(k) = nodes[std::size_t(sx[std::size_t(k + 1)])] - nodes[std::size_t(sx[0])];
      // a cluster's grain may lie outside the box (its body's centre is wrapped, not its grains): its image inside
      const Vec<dim> l = J.inverse() * Vec<dim>(run.wrap(xq[q]) - nodes[std::size_t(sx[0])]);
      if (1.0 - l.sum() < -1e-12 || l.minCoeff() < -1e-12) continue;
      for (int a = 0; a <= dim; ++a) s.node[q].push_back(sx[std::size_t(a)]);
      s.weight[q].push_back(1.0 - l.sum());
      for (int k = 0; k < dim; ++k) s.weight[q].push_back(l[k]);
      s.element[q] = e;
      s.fraction[q].emplace_back(e, 1.0);
      break;
    }
  return s;
}

// OCM: a transfer of the test's own on the same mesh, periodic as the stepper's (the fluid's periodic_sources, the
// box's +-1 translations: CoupledStepper::find_periodic_pairs), located at x_q with the grains' radii.
template <int dim>
Shares ocm_shares(const PeriodicBoxLiquid<dim>& run, const std::vector<Vec<dim>>& xq) {
  const mesh::PointLocator<dim> locator(run.m);
  coupling::OverlapTransfer<dim> t(run.m, locator);
  std::vector<Vec<dim>> shifts{Vec<dim>::Zero()};
  for (int k = 0; k < dim; ++k) {
    const std::size_t n = shifts.size();
    for (std::size_t j = 0; j < n; ++j) {
      shifts.push_back(shifts[j] + run.side * Vec<dim>::Unit(k));
      shifts.push_back(shifts[j] - run.side * Vec<dim>::Unit(k));
    }
  }
  shifts.erase(shifts.begin());
  const std::vector<int> copy_of = run.fluid.periodic_sources();
  t.set_periodic(copy_of, shifts);
  std::vector<double> radii(xq.size());
  for (std::size_t q = 0; q < xq.size(); ++q) radii[q] = run.grains.particles.radius[q];
  t.locate(xq, radii);
  Shares s;
  s.node.resize(xq.size());
  s.weight.resize(xq.size());
  s.fraction.resize(xq.size());
  for (std::size_t q = 0; q < xq.size(); ++q)
    for (int k = t.share_offsets()[q]; k < t.share_offsets()[q + 1]; ++k) {
      s.node[q].push_back(t.share_node()[std::size_t(k)]);
      s.weight[q].push_back(t.share()[std::size_t(k)]);
      // each element's dim + 1 consecutive shares (share_element: their sum is |B_q ∩ e| / V_q)
      if (k % (dim + 1) == 0) s.fraction[q].emplace_back(t.share_element()[std::size_t(k / (dim + 1))], 0.0);
      s.fraction[q].back().second += t.share()[std::size_t(k)];
    }
  return s;
}

// Per grain u(x_q) over its shares and the pressure force without exact_momentum, -V_q sum_e f_qe grad p_e (its
// elements' P1 gradients weighted with its volume fractions there: CoupledStepper::evaluate_fluid_fields).
template <int dim>
void grain_fields(const PeriodicBoxLiquid<dim>& run, const Shares& sh, const std::vector<double>& p,
                  const std::vector<double>& u, std::vector<Vec<dim>>& fp, std::vector<Vec<dim>>& ux) {
  using Jacobian = Eigen::Matrix<double, dim, dim>;
  const auto& nodes = run.m.nodes();
  const std::size_t nq = sh.node.size();
  fp.assign(nq, Vec<dim>::Zero());
  ux.assign(nq, Vec<dim>::Zero());
  for (std::size_t q = 0; q < nq; ++q) {
    for (std::size_t j = 0; j < sh.node[q].size(); ++j)
      ux[q] += sh.weight[q][j] * node_vector<dim>(u, std::size_t(sh.node[q][j]));
    Vec<dim> grad = Vec<dim>::Zero();
    for (const auto& [e, f] : sh.fraction[q]) {
      const auto& sx = run.m.simplices()[std::size_t(e)];
      Jacobian J;
      for (int k = 0; k < dim; ++k) J.col(k) = nodes[std::size_t(sx[std::size_t(k + 1)])] - nodes[std::size_t(sx[0])];
      const Jacobian Ji = J.inverse();
      for (int k = 0; k < dim; ++k)
        grad += f * (p[std::size_t(sx[std::size_t(k + 1)])] - p[std::size_t(sx[0])]) * Vec<dim>(Ji.row(k).transpose());
    }
    const double r = run.grains.particles.radius[q];
    fp[q] = -(dim == 2 ? std::numbers::pi * r * r : 4.0 / 3.0 * std::numbers::pi * r * r * r) * grad;
  }
}

// The moments of the fluid's momentum rows at the solve's field us and p^{n+1} about the arms `arm` (per node): the
// consistent mass at its degree-2 rule (fluid/solver.cpp, Quadrature: 3 points in 2D, 4 in 3D) and the lumped masses
// against u0, the viscous rows (and the symmetric part), the pressure rows -int p div(eps_h N_a e_c), the lumped drag
// |e| gamma_a / (dim + 1) (v_d,a - us_a) (the stepper's gamma and v_d).
struct RowMoments {
  Eigen::Vector3d consistent = Eigen::Vector3d::Zero(), viscous = Eigen::Vector3d::Zero(),
                  pressure = Eigen::Vector3d::Zero(), drag = Eigen::Vector3d::Zero(), lumped = Eigen::Vector3d::Zero();
};

// (Any mesh and liquid: test_wall_angular_balance.cpp's closed box sums them over its wall nodes too.)
template <int dim>
RowMoments row_moments(const mesh::Mesh<dim>& mesh, const fluid::Solver<dim>& liquid,
                       const coupling::CoupledStepper<dim>& stepper, double rho, const std::vector<Vec<dim>>& arm,
                       const std::vector<double>& u0, const std::vector<double>& us) {
  constexpr int nn = dim + 1;
  using Jacobian = Eigen::Matrix<double, dim, dim>;
  const auto& nodes = mesh.nodes();
  const auto& eps = liquid.porosity();
  const auto& p = liquid.pressure();
  const auto& gamma = stepper.drag_coefficient();
  const auto& vd = stepper.drag_velocity();
  const auto masses = node_masses(mesh, eps, rho);
  const double visc_mu = liquid.parameters().viscosity;
  const bool symmetric = liquid.parameters().symmetric_stress;
  RowMoments r;
  for (std::size_t a = 0; a < masses.size(); ++a)
    r.lumped += masses[a] * moment(arm[a], Vec<dim>(node_vector<dim>(us, a) - node_vector<dim>(u0, a)));
  constexpr int n_points = nn;
  const double qa = dim == 2 ? 2.0 / 3.0 : 0.5854101966249685, qb = dim == 2 ? 1.0 / 6.0 : 0.1381966011250105;
  for (int e = 0; e < mesh.n_simplices(); ++e) {
    const auto& sx = mesh.simplices()[std::size_t(e)];
    Jacobian J;
    for (int k = 0; k < dim; ++k) J.col(k) = nodes[std::size_t(sx[std::size_t(k + 1)])] - nodes[std::size_t(sx[0])];
    const Jacobian Ji = J.inverse();
    Vec<dim> G[nn];
    G[0] = Vec<dim>::Zero();
    for (int k = 0; k < dim; ++k) G[k + 1] = Ji.row(k).transpose(), G[0] -= G[k + 1];
    const double measure = mesh.measure(e);
    std::size_t s[nn];
    double eps_c = 0.0;
    Vec<dim> grad_eps = Vec<dim>::Zero(), u[nn], du[nn];
    for (int a = 0; a < nn; ++a) {
      s[a] = std::size_t(sx[std::size_t(a)]);
      eps_c += eps[s[a]] / nn;
      grad_eps += eps[s[a]] * G[a];
      u[a] = node_vector<dim>(us, s[a]);
      du[a] = u[a] - node_vector<dim>(u0, s[a]);
    }
    for (int a = 0; a < nn; ++a) {
      Vec<dim> f = Vec<dim>::Zero();
      for (int b = 0; b < nn; ++b) {
        f -= visc_mu * measure * eps_c * G[a].dot(G[b]) * u[b];
        if (symmetric) f -= visc_mu * measure * eps_c * G[b] * G[a].dot(u[b]);
      }
      r.viscous += moment(arm[s[a]], f);
      r.drag += moment(arm[s[a]], Vec<dim>(gamma[s[a]] * measure / nn * (node_vector<dim>(vd, s[a]) - u[a])));
    }
    for (int k = 0; k < n_points; ++k) {
      const double w = measure / n_points;
      double epsq = 0.0, pq = 0.0, lambda[nn];
      Vec<dim> rsum = Vec<dim>::Zero(), dusum = Vec<dim>::Zero();
      for (int a = 0; a < nn; ++a) {
        lambda[a] = a == k ? qa : qb;
        epsq += lambda[a] * eps[s[a]], pq += lambda[a] * p[s[a]];
        rsum += lambda[a] * arm[s[a]], dusum += lambda[a] * du[a];
      }
      r.consistent += w * rho * epsq * moment(rsum, dusum);
      for (int a = 0; a < nn; ++a)
        r.pressure += moment(arm[s[a]], Vec<dim>(w * pq * (epsq * G[a] + lambda[a] * grad_eps)));
    }
  }
  return r;
}

template <int dim>
RowMoments row_moments(const PeriodicBoxLiquid<dim>& run, const coupling::CoupledStepper<dim>& stepper, double rho,
                       const std::vector<Vec<dim>>& arm, const std::vector<double>& u0, const std::vector<double>& us) {
  return row_moments<dim>(run.m, run.fluid, stepper, rho, arm, u0, us);
}

// The parts, in N m s (2D: N s), not yet scaled: predicted() is C + dt (V + Pi - D) + K, what dL_fluid + `received`
// equals up to `fluid_identity` (the fluid rows' residual: round-off and the solve's tolerance).
struct AngularParts {
  Eigen::Vector3d mass = Eigen::Vector3d::Zero(), viscous = Eigen::Vector3d::Zero(), pressure = Eigen::Vector3d::Zero(),
                  drag = Eigen::Vector3d::Zero(), kick = Eigen::Vector3d::Zero();
  // consistent - dt (viscous + pressure + drag rows): the fluid rows' moment at u*, p^{n+1} (zero up to the solve)
  Eigen::Vector3d fluid_identity = Eigen::Vector3d::Zero();
  // what the set received about c over the step: dt sum_q r_q x (F_p,q + beta_q (u*(x_q) - v_q^n)) - sum_q r_q x I_q
  // (corrector_parts: the reaction of the corrector's fluid step at x*, dt sum_q r*_q x (F_p,q^{n+1} + beta_q
  // (u^{n+1}(x*_q) - vbar_q)))
  Eigen::Vector3d received = Eigen::Vector3d::Zero();
  // largest |u*(x_q) from the test's shares - the stepper's fluid_velocity_at_grains| (the shares are the stepper's)
  double share_check = 0.0;
  // largest |sum_a s_qa r_a - r_q| (the shares' first moment against the arm; PCM and OCM: round-off)
  double first_moment = 0.0;
  Eigen::Vector3d predicted() const { return mass + viscous + pressure - drag + kick; }
};

// The step just taken: u0 the fluid's velocity and v0 the grains' (particles') at its start, `impulse` the grains'
// backward-Euler impulses I_q = dt beta_q J_q dV (zero for grains outside the set), c the reference point, dt the
// step; `shift` is added to every arm (the images stay those of c: the moments about c - shift without its cut planes'
// strip, which differ from those about c by shift x each part's linear sum); `shares` the grains' (nullptr: PCM's).
template <int dim>
AngularParts angular_parts(const PeriodicBoxLiquid<dim>& run, const coupling::CoupledStepper<dim>& stepper, double rho,
                           const Vec<dim>& c, const std::vector<double>& u0, const std::vector<Vec<dim>>& v0,
                           const std::vector<Vec<dim>>& impulse, double dt, const Vec<dim>& shift = Vec<dim>::Zero(),
                           const Shares* shares = nullptr) {
  const auto& nodes = run.m.nodes();
  const std::size_t n = nodes.size();
  const auto& u1 = run.fluid.velocity();
  const auto& beta = stepper.exchange_coefficients();
  const auto& xq = stepper.fluid_step_centres();
  const auto& fp = stepper.pressure_force();
  const auto source = run.fluid.periodic_sources();
  const auto masses = node_masses(run.m, run.fluid.porosity(), rho);
  std::vector<Vec<dim>> arm(n);
  for (std::size_t a = 0; a < n; ++a) arm[a] = run.nearest(nodes[a] - c) + shift;
  const Shares pcm = shares ? Shares{} : pcm_shares<dim>(run, xq);
  const Shares& sh = shares ? *shares : pcm;
  std::vector<Vec<dim>> rq(xq.size());
  for (std::size_t q = 0; q < xq.size(); ++q) rq[q] = run.nearest(xq[q] - c) + shift;
  // the kick: impulses over the shares, summed over a node's copies over their summed mass
  std::vector<double> summed(dim * n, 0.0), mass_summed(n, 0.0);
  const auto rep = [&](std::size_t a) { return source[a] >= 0 ? std::size_t(source[a]) : a; };
  for (std::size_t q = 0; q < xq.size(); ++q)
    for (std::size_t j = 0; j < sh.node[q].size(); ++j)
      for (int k = 0; k < dim; ++k)
        summed[dim * rep(std::size_t(sh.node[q][j])) + std::size_t(k)] += sh.weight[q][j] * impulse[q][k];
  for (std::size_t a = 0; a < n; ++a) mass_summed[rep(a)] += masses[a];
  std::vector<double> us(dim * n);
  AngularParts parts;
  for (std::size_t a = 0; a < n; ++a) {
    Vec<dim> kick;
    for (int k = 0; k < dim; ++k) kick[k] = summed[dim * rep(a) + std::size_t(k)] / mass_summed[rep(a)];
    for (int k = 0; k < dim; ++k) us[dim * a + std::size_t(k)] = u1[dim * a + std::size_t(k)] - kick[k];
    parts.kick += masses[a] * moment(arm[a], kick);
  }
  const RowMoments rows = row_moments<dim>(run, stepper, rho, arm, u0, us);
  // the grains' side
  Eigen::Vector3d grain_pressure = Eigen::Vector3d::Zero(), grain_drag = Eigen::Vector3d::Zero(),
                  kicked = Eigen::Vector3d::Zero();
  const auto& ug = stepper.fluid_velocity_at_grains();
  for (std::size_t q = 0; q < xq.size(); ++q) {
    Vec<dim> uq = Vec<dim>::Zero(), first = Vec<dim>::Zero();
    for (std::size_t j = 0; j < sh.node[q].size(); ++j) {
      uq += sh.weight[q][j] * node_vector<dim>(us, std::size_t(sh.node[q][j]));
      first += sh.weight[q][j] * arm[std::size_t(sh.node[q][j])];
    }
    parts.share_check = std::max(parts.share_check, (uq - ug[q]).norm());
    parts.first_moment = std::max(parts.first_moment, (first - rq[q]).norm());
    grain_pressure += moment(rq[q], fp[q]);
    grain_drag += moment(rq[q], Vec<dim>(beta[q] * (uq - v0[q])));
    kicked += moment(rq[q], impulse[q]);
  }
  parts.fluid_identity = rows.consistent - dt * (rows.viscous + rows.pressure + rows.drag);
  parts.received = dt * (grain_pressure + grain_drag) - kicked;
  parts.mass = rows.lumped - rows.consistent;
  parts.viscous = dt * rows.viscous;
  parts.pressure = dt * (rows.pressure + grain_pressure);
  parts.drag = -dt * (rows.drag + grain_drag);
  parts.kick -= kicked;
  return parts;
}

// The predictor-corrector's step just taken (docs/coupling.md, "Free sets in a fluid", the angular balance of the
// corrector): its fluid step saw the predicted centres x*_q (stepper.fluid_step_centres()), the drag towards the
// predicted mean vbar_q = (v_q^n + v*_q) / 2 (given), the grains' shares at x* (`shares`, the stepper's at x*:
// nullptr PCM's; session 27, H7: OCM's too), and no kick (the scheme refuses
// exact_momentum). The parts about c at the corrector's solve field u^{n+1}, p^{n+1}: C, V, Pi = the pressure rows'
// moment + sum_q r*_q x F_p,q^{n+1} (F_p^{n+1} = -V_q sum_e f_qe grad p_e^{n+1} over the elements the grain at x*_q
// overlaps: PCM the one holding it; grain_fields), D = sum_q beta_q sum_a s*_qa (r_a - r*_q) x u_a^{n+1} (the lumped
// drag's moment about the predicted point grains), K = 0; `received` the reaction of that fluid step, dt sum_q r*_q x
// (F_p,q^{n+1} + beta_q (u^{n+1}(x*_q) - vbar_q)). pressure_new and velocity_new get F_p,q^{n+1} and u^{n+1}(x*_q).
template <int dim>
AngularParts corrector_parts(const PeriodicBoxLiquid<dim>& run, const coupling::CoupledStepper<dim>& stepper,
                             double rho, const Vec<dim>& c, const std::vector<double>& u0,
                             const std::vector<Vec<dim>>& vbar, double dt, std::vector<Vec<dim>>& pressure_new,
                             std::vector<Vec<dim>>& velocity_new, const Vec<dim>& shift = Vec<dim>::Zero(),
                             const Shares* shares = nullptr) {
  const auto& nodes = run.m.nodes();
  const std::size_t n = nodes.size();
  const auto& u1 = run.fluid.velocity();
  const auto& p = run.fluid.pressure();
  const auto& beta = stepper.exchange_coefficients();
  const auto& xq = stepper.fluid_step_centres();
  std::vector<Vec<dim>> arm(n);
  for (std::size_t a = 0; a < n; ++a) arm[a] = run.nearest(nodes[a] - c) + shift;
  const Shares pcm = shares ? Shares{} : pcm_shares<dim>(run, xq);
  const Shares& sh = shares ? *shares : pcm;
  const RowMoments rows = row_moments<dim>(run, stepper, rho, arm, u0, u1);
  AngularParts parts;
  Eigen::Vector3d grain_pressure = Eigen::Vector3d::Zero(), grain_drag = Eigen::Vector3d::Zero();
  const auto& ug = stepper.fluid_velocity_at_grains();
  grain_fields<dim>(run, sh, p, u1, pressure_new, velocity_new);
  for (std::size_t q = 0; q < xq.size(); ++q) {
    const Vec<dim> rq = run.nearest(xq[q] - c) + shift;
    Vec<dim> first = Vec<dim>::Zero();
    for (std::size_t j = 0; j < sh.node[q].size(); ++j) first += sh.weight[q][j] * arm[std::size_t(sh.node[q][j])];
    parts.share_check = std::max(parts.share_check, (velocity_new[q] - ug[q]).norm());
    parts.first_moment = std::max(parts.first_moment, (first - rq).norm());
    grain_pressure += moment(rq, pressure_new[q]);
    grain_drag += moment(rq, Vec<dim>(beta[q] * (velocity_new[q] - vbar[q])));
  }
  parts.fluid_identity = rows.consistent - dt * (rows.viscous + rows.pressure + rows.drag);
  parts.received = dt * (grain_pressure + grain_drag);
  parts.mass = rows.lumped - rows.consistent;
  parts.viscous = dt * rows.viscous;
  parts.pressure = dt * (rows.pressure + grain_pressure);
  parts.drag = -dt * (rows.drag + grain_drag);
  return parts;
}

// The rotors' fixtures shared by test_angular_balance.cpp (session 26) and test_angular_balance_ocm_pc.cpp (session
// 27). A set of single grains (centres relative to the run's origin, each moved into the box), one radius, their
// densities.
template <int dim>
struct GrainSet {
  std::vector<Vec<dim>> centres;
  std::vector<double> densities;
  double radius;
};

// The 3D rotor's grains: four spheres of `radius` in a row along z, 1.2 mm apart, two light (1050) and two heavy
// (2000), so that the set's centre of mass is off its centre of volume.
inline GrainSet<3> four_spheres_along_z(double radius) {
  GrainSet<3> s{{}, {}, radius};
  for (int k = 0; k < 4; ++k)
    s.centres.push_back(Vec<3>(0.0, 0.0, (k - 1.5) * 1.2e-3)), s.densities.push_back(k < 2 ? 1050.0 : 2000.0);
  return s;
}

// The cut planes c_k +- side / 2 of a reference point c must lie off the mesh's node planes (an arm of +- side / 2
// would be ambiguous between a periodic node's copies, whose rows are joined, and the round-off of c would pick either
// image for a node on the plane): the smallest distance.
template <int dim>
double cut_plane_clearance(const Vec<dim>& c, double side, int cells) {
  const double h = side / cells;
  double least = h;
  for (int k = 0; k < dim; ++k) {
    const double x = c[k] + 0.5 * side, s = x / h - std::floor(x / h);
    least = std::min(least, h * std::min(s, 1.0 - s));
  }
  return least;
}

}  // namespace grainflow::test
