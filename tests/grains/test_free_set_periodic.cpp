// Free sets (fixed sets with free axes or free rotation: GrainSystem::FixedMotion) in periodic and
// Lees-Edwards boxes (docs/grains.md, "Free sets in periodic boxes"). The set moves as one rigid body
// whose bodies wrap one by one; its centre, lever arms and pose take each body's offset through the
// images (Lees-Edwards: through the sheared images, a member n y-periods above the rigid body moving
// n gamma_dot L_y faster, as wrap_positions stores a grain that crossed). Checks:
// - translation invariance: a wheel (a centre grain and a ring of grains, free rotation about z, its
//   centre imposed) among a gas, and the same configuration translated so that the wheel straddles the
//   faces (in a Lees-Edwards box: across the top y face, every velocity + gamma_dot dy e_x, the wheel's
//   imposed one too: the box's Galilean invariance, Lees & Edwards 1972, J. Phys. C 5, 1921), run side by
//   side: every body at the translated position and velocity (through the images) to TOL_TRANSLATE, the
//   wheel's angular velocity to the same relative tolerance; a control translation that keeps the wheel
//   off the faces (its members cross nothing) bounds what round-off alone gives;
// - rigidity: the wheel's members keep their pairwise distances (through the images) to 1e-12 relative
//   at every step while they wrap (the pose is turned by a rotation matrix: round-off);
// - angular momentum: a freely rotating set with its centre imposed turns only by its contacts:
//   I (w_n+1 - w_n) = fixed_torque dt about its axis, every step, to 1e-9 relative (round-off of the
//   sweeps' sums; the contacts' torque report and the set's update are one solve's impulses); in a
//   sheared Lees-Edwards box at steady state the mean torque is 0 within 4 standard errors of block means;
// - a set free along a periodic axis moves as one body: the momentum along it (the gas's and the set's,
//   M V) is kept to 1e-12 relative, and its reported position (fixed_set_position) moves by dt V at every
//   step through the wraps (x_n+1 = x_n + dt v_n+1: 1e-12 of the period);
// - a restart in a Lees-Edwards box with the wheel across the y face is bit for bit (save() bytes);
// - two sets free along x meeting at the y face collide as they do away from it (a two-set contact's jump);
// - refusals: a set spanning half a period, a free axis y in a Lees-Edwards box, a centre on a y face.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <regex>
#include <sstream>
#include <vector>

#include "grainflow/core/error.hpp"
#include "helpers.hpp"

using namespace grainflow;
using namespace grainflow::grains;

using test::error_of;

namespace {

template <int dim>
using VecOf = typename Dim<dim>::Vec;

template <int dim>
VecOf<dim> vec(double x, double y, double z = 0.0) {
  VecOf<dim> v;
  v[0] = x;
  v[1] = y;
  if constexpr (dim == 3) v[2] = z;
  return v;
}

// A box [0, L)^dim periodic along every axis; Lees-Edwards at gamma_dot where it is not 0
template <int dim>
PeriodicBox<dim> box_of(const VecOf<dim>& lengths, double gamma_dot) {
  PeriodicBox<dim> box;
  for (int k = 0; k < dim; ++k) box.axis[std::size_t(k)] = true;
  box.hi = lengths;
  box.lees_edwards = gamma_dot != 0.0;
  box.shear_rate = gamma_dot;
  return box;
}

constexpr int ring = 10;  // the wheel's ring grains (bodies 1..ring; body 0 its centre grain)

// The wheel (centre grain of 1.5 mm, a ring of `ring` grains of 1 mm at 4 mm from it, in the x-y plane,
// fixed group 0, spinning at w0 about z) at `centre`, and a gas on a jittered lattice (spacing 3 mm,
// r in [0.9, 1.05] mm) clear of it, random velocities (speed `speed`) plus the affine field, friction
// 0.5; everything translated by `shift` and moved into the box (the sheared images at s = 0: a body
// moved down across the top face gets -gamma_dot L_y along x), every velocity + gamma_dot shift_y e_x.
template <int dim>
GrainSystem<dim> wheel_in_gas(const VecOf<dim>& lengths, double gamma_dot, const VecOf<dim>& centre,
                              const VecOf<dim>& shift, double speed, double w0, std::uint32_t seed,
                              double body0_dy = 0.0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> radius(0.9e-3, 1.05e-3), velocity(-speed, speed), jitter(-0.2e-3, 0.2e-3);
  const PeriodicBox<dim> box = box_of<dim>(lengths, gamma_dot);
  const double y_mid = 0.5 * lengths[1], boost = gamma_dot * shift[1], jump = gamma_dot * lengths[1];
  GrainSystem<dim> sys;
  sys.set_friction(0, 0, 0.5);
  auto add = [&](const VecOf<dim>& x, double r, VecOf<dim> v) {
    int image = 0;
    const VecOf<dim> at =
        box.lees_edwards ? box.sheared_wrapped(VecOf<dim>(x + shift), 0.0, image) : box.wrapped(VecOf<dim>(x + shift));
    v[0] += boost - image * jump;
    return sys.add_grain(at, r, 2500, 0, v);
  };
  const double pi = std::acos(-1.0);
  std::vector<int> wheel{add(VecOf<dim>(centre + body0_dy * vec<dim>(0.0, 1.0)), 1.5e-3, VecOf<dim>::Zero())};
  for (int i = 0; i < ring; ++i)
    wheel.push_back(add(VecOf<dim>(centre + 4e-3 * vec<dim>(std::cos(2 * pi * i / ring), std::sin(2 * pi * i / ring))),
                        1e-3, VecOf<dim>::Zero()));
  for (const int b : wheel) {
    sys.set_fixed_group(b, 0);
    sys.bodies.omega[std::size_t(b)].setZero();
    sys.bodies.omega[std::size_t(b)][dim == 2 ? 0 : 2] = w0;
  }
  const double a = 3e-3;
  const int nx = int(std::lround(lengths[0] / a)), ny = int(std::lround(lengths[1] / a)),
            nz = dim == 3 ? int(std::lround(lengths[dim - 1] / a)) : 1;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const VecOf<dim> x =
            vec<dim>((i + 0.5) * a + jitter(rng), (j + 0.5) * a + jitter(rng), (k + 0.5) * a + jitter(rng));
        VecOf<dim> v;
        for (int q = 0; q < dim; ++q) v[q] = velocity(rng);
        const double r = radius(rng);
        VecOf<dim> d = box.nearest(VecOf<dim>(x - centre));  // (clear of its images too: s = 0 at the start)
        if constexpr (dim == 3) d[2] = 0.0;
        if (d.norm() < 6.6e-3) continue;
        v[0] += gamma_dot * (x[1] - y_mid);
        add(x, r, v);
      }
  return sys;
}

template <int dim>
typename GrainSystem<dim>::FixedMotion wheel_motion(double vx) {
  typename GrainSystem<dim>::FixedMotion m;
  m.free_rotation = true;
  if constexpr (dim == 3) m.rotation_axis = 2;
  m.velocity[0] = vx;
  return m;
}

// The largest offset of b's bodies from a's translated by `shift` + gamma_dot shift_y t e_x (through the
// images at s(t)), and of their velocities from a's + gamma_dot shift_y e_x (+ the image's n gamma_dot L_y)
template <int dim>
std::pair<double, double> distance(const GrainSystem<dim>& a, const GrainSystem<dim>& b, const PeriodicBox<dim>& box,
                                   const VecOf<dim>& shift) {
  const double s = box.lees_edwards ? box.shift(a.time) : 0.0, jump = box.lees_edwards ? box.jump_speed() : 0.0;
  double dx = 0.0, dv = 0.0;
  VecOf<dim> moved = shift;  // b's bodies move at gamma_dot shift_y along x relative to a's
  moved[0] += box.shear_rate * shift[1] * a.time;
  for (std::size_t i = 0; i < a.n_bodies(); ++i) {
    int image = 0;
    const VecOf<dim> d = VecOf<dim>(b.bodies.x[i] - a.bodies.x[i] - moved);
    const VecOf<dim> e = box.lees_edwards ? box.sheared_nearest(d, s, image) : box.nearest(d);
    VecOf<dim> w = b.bodies.v[i] - a.bodies.v[i];
    w[0] -= box.shear_rate * shift[1] + image * jump;
    dx = std::max(dx, e.norm());
    dv = std::max(dv, w.norm());
  }
  return {dx, dv};
}

// The wheel's members' pairwise distances through the images
template <int dim>
std::vector<double> wheel_distances(const GrainSystem<dim>& sys, const PeriodicBox<dim>& box) {
  std::vector<double> out;
  const double s = box.lees_edwards ? box.shift(sys.time) : 0.0;
  for (int i = 0; i <= ring; ++i)
    for (int j = i + 1; j <= ring; ++j) {
      int image = 0;
      const VecOf<dim> d = sys.bodies.x[std::size_t(i)] - sys.bodies.x[std::size_t(j)];
      out.push_back((box.lees_edwards ? box.sheared_nearest(d, s, image) : box.nearest(d)).norm());
    }
  return out;
}

struct Translated {
  double dx, dv, dw;  // the largest position [m], velocity [m/s] and wheel angular velocity [rad/s] offsets
  int member_wraps;   // the wheel's members' wraps in the translated run
};

// Runs the wheel in a gas (A), the same translated by `shift` (B), side by side for n steps of dt. With
// `translating`, the wheel does not rotate but is free along x (its velocity along y imposed, 0), its
// centre grain (body 0, the set's first) moved 3 mm up from the ring's centre: across the top face it is
// stored an image away from the set's mass centre (Lees-Edwards: n = -1, its stored velocity -gamma_dot L_y)
template <int dim>
Translated run_translated(const VecOf<dim>& lengths, double gamma_dot, const VecOf<dim>& shift, int n, double dt,
                          bool translating = false) {
  const VecOf<dim> centre = 0.5 * lengths;
  const PeriodicBox<dim> box = box_of<dim>(lengths, gamma_dot);
  const double dy = translating ? 3e-3 : 0.0;
  GrainSystem<dim> a = wheel_in_gas<dim>(lengths, gamma_dot, centre, VecOf<dim>::Zero(), 0.3, 20.0, 3, dy);
  GrainSystem<dim> b = wheel_in_gas<dim>(lengths, gamma_dot, centre, shift, 0.3, 20.0, 3, dy);
  typename GrainSystem<dim>::FixedMotion sled;
  sled.free[0] = true;
  a.set_fixed_motion(0, translating ? sled : wheel_motion<dim>(0.0));
  b.set_fixed_motion(0, translating ? sled : wheel_motion<dim>(gamma_dot * shift[1]));
  a.set_periodic(box);
  b.set_periodic(box);
  const std::vector<double> d0 = wheel_distances(b, box);
  Translated out{0, 0, 0, 0};
  double rigid = 0.0;
  for (int k = 0; k < n; ++k) {
    const auto before = b.bodies.x;
    EXPECT_TRUE(a.step(dt).converged);
    EXPECT_TRUE(b.step(dt).converged);
    for (int i = 0; i <= ring; ++i)
      out.member_wraps += (b.bodies.x[std::size_t(i)] - before[std::size_t(i)]).norm() > 0.5 * lengths[0];
    const std::vector<double> dd = wheel_distances(b, box);
    for (std::size_t q = 0; q < dd.size(); ++q) rigid = std::max(rigid, std::abs(dd[q] - d0[q]) / d0[q]);
    const auto [dx, dv] = distance(a, b, box, shift);
    out.dx = std::max(out.dx, dx);
    out.dv = std::max(out.dv, dv);
    out.dw = std::max(out.dw, std::abs(b.fixed_set_angular_velocity(0) - a.fixed_set_angular_velocity(0)));
    if (out.dx > 1e-6 || out.dv > 1e-3) break;  // a defect (the checks below fail): no runaway's sub-steps
  }
  EXPECT_LT(rigid, 1e-12) << "the wheel's members' distances";
  if (translating) {
    EXPECT_GT(std::abs(a.fixed_set_velocity(0)[0]), 1e-3) << "the gas did not push the set";
    EXPECT_EQ(a.fixed_set_angular_velocity(0), 0.0);
  } else {
    EXPECT_GT(std::abs(a.fixed_set_angular_velocity(0) - 20.0), 1.0) << "the gas did not turn the wheel";
  }
  std::printf(
      "[ periodic ] %dD gamma_dot %g, shift (%g, %g): |dx| %.3g m, |dv| %.3g m/s, |dw| %.3g rad/s, "
      "%d member wraps, rigid %.3g\n",
      dim, gamma_dot, shift[0], shift[1], out.dx, out.dv, out.dw, out.member_wraps, rigid);
  return out;
}

template <int dim>
void expect_translation_invariance(const VecOf<dim>& lengths, double gamma_dot, bool translating = false) {
  const int n = 300;
  const double dt = 1e-4;
  // the wheel's centre moved to 2 mm below the top y face (and across x: 1.5 mm from the right face),
  // its members crossing both; the control: 1 mm along x and 0.5 mm along y, crossing nothing
  VecOf<dim> across = VecOf<dim>::Zero(), control = VecOf<dim>::Zero();
  across[0] = 0.5 * lengths[0] - 1.5e-3;
  across[1] = 0.5 * lengths[1] - 2e-3;
  control[0] = 1e-3;
  control[1] = 0.5e-3;
  const Translated c = run_translated<dim>(lengths, gamma_dot, control, n, dt, translating);
  const Translated t = run_translated<dim>(lengths, gamma_dot, across, n, dt, translating);
  EXPECT_EQ(c.member_wraps, 0);
  EXPECT_GT(t.member_wraps, 0);
  // the control is round-off (so that the tolerance below cannot grow with a defect that moves both)
  EXPECT_LT(c.dx, 1e-12);
  EXPECT_LT(c.dv, 1e-8);
  EXPECT_LT(c.dw, 1e-8);
  // TOL_TRANSLATE: round-off (1e-16 of the positions) grown by the collisions over n steps, what the
  // control shows, with a margin of 100 (the two runs' round-off differs); the defects this catches are
  // a period's lever arm or a jump's velocity (1e-2 m, 0.6 m/s)
  const double tol_x = 100 * std::max(c.dx, 1e-14), tol_v = 100 * std::max(c.dv, 1e-12),
               tol_w = 100 * std::max(c.dw, 1e-10);
  EXPECT_LT(t.dx, tol_x);
  EXPECT_LT(t.dv, tol_v);
  EXPECT_LT(t.dw, tol_w);
}

// The wheel across the top y face of a sheared Lees-Edwards box (its centre 2 mm below it, imposed at
// the affine velocity of its height), free rotation: every step I dw = T dt (T its torque report about
// its axis), the gas's momentum changes by its wraps less the wheel's force report (as
// LeesEdwardsFixed.ForceOnTheIntrudersBalancesTheBoxsMomentum), and after a transient the mean torque
// is 0 within 4 standard errors of 10 block means.
template <int dim>
void expect_torque_balance(const VecOf<dim>& lengths, int n_transient, int n_window) {
  const double gamma_dot = 20.0, dt = 1e-4, ly = lengths[1], jump = gamma_dot * ly;
  const PeriodicBox<dim> box = box_of<dim>(lengths, gamma_dot);
  VecOf<dim> centre = 0.5 * lengths;
  centre[1] = ly - 2e-3;
  GrainSystem<dim> sys = wheel_in_gas<dim>(lengths, gamma_dot, centre, VecOf<dim>::Zero(), 0.1, 0.0, 11);
  sys.set_fixed_motion(0, wheel_motion<dim>(gamma_dot * (centre[1] - 0.5 * ly)));
  sys.set_periodic(box);
  const double inertia = sys.fixed_set_inertia(0);
  std::vector<double> torques;
  int wraps = 0, member_wraps = 0;
  double torque_scale = 0.0;
  for (int k = 0; k < n_transient + n_window; ++k) {
    const auto before = sys.bodies.x;
    const double w0 = sys.fixed_set_angular_velocity(0);
    VecOf<dim> pa = VecOf<dim>::Zero();
    double scale = 0.0;
    for (std::size_t b = ring + 1; b < sys.n_bodies(); ++b)
      pa += sys.mass(int(b)) * sys.bodies.v[b], scale += sys.mass(int(b)) * sys.bodies.v[b].norm();
    ASSERT_TRUE(sys.step(dt).converged) << "step " << k;
    const double torque = sys.fixed_torque[0][dim == 2 ? 0 : 2];
    torque_scale = std::max(torque_scale, std::abs(torque));
    EXPECT_NEAR(inertia * (sys.fixed_set_angular_velocity(0) - w0), torque * dt,
                1e-9 * std::max(std::abs(torque * dt), inertia * std::abs(w0)))
        << "step " << k;
    VecOf<dim> expected = -sys.fixed_force[0] * dt, pb = VecOf<dim>::Zero();
    for (std::size_t b = 0; b < sys.n_bodies(); ++b) {
      const double dy = sys.bodies.x[b][1] - before[b][1];
      const int n = dy < -ly / 2 ? 1 : (dy > ly / 2 ? -1 : 0);
      if (b > std::size_t(ring)) {
        expected[0] -= n * jump * sys.mass(int(b));
        pb += sys.mass(int(b)) * sys.bodies.v[b];
        wraps += n != 0;
      } else {
        member_wraps += n != 0;
      }
    }
    for (int q = 0; q < dim; ++q) EXPECT_NEAR(pb[q] - pa[q], expected[q], 1e-12 * scale) << "step " << k << ", " << q;
    if (k >= n_transient) torques.push_back(torque);
  }
  EXPECT_GT(wraps, 10);
  EXPECT_GT(member_wraps, 0);
  EXPECT_GT(torque_scale, 0.0);
  const int blocks = 10, per = n_window / blocks;
  std::vector<double> means(blocks, 0.0);
  for (int i = 0; i < blocks * per; ++i) means[std::size_t(i / per)] += torques[std::size_t(i)] / per;
  double mean = 0.0, var = 0.0;
  for (const double m : means) mean += m / blocks;
  for (const double m : means) var += (m - mean) * (m - mean) / (blocks - 1);
  const double error = std::sqrt(var / blocks);
  std::printf(
      "[ periodic ] %dD torque: mean %.3g, standard error %.3g (block means), largest %.3g N m; w = %.3g rad/s "
      "(-gamma_dot / 2 = %.3g); %d wraps, %d member wraps\n",
      dim, mean, error, torque_scale, sys.fixed_set_angular_velocity(0), -0.5 * gamma_dot, wraps, member_wraps);
  EXPECT_LT(std::abs(mean), 4.0 * error);
  EXPECT_GT(error, 0.0);
}

// The wheel across the top y face of the sheared box run 100 steps, saved, loaded into a fresh system
// (its motion and the box set again: not in checkpoints), both run 100 more: save() bytes equal, the
// torque and force reports equal at every step.
template <int dim>
void expect_restart(const VecOf<dim>& lengths, double gamma_dot = 20.0, double below_top = 2e-3) {
  const double dt = 1e-4;
  const PeriodicBox<dim> box = box_of<dim>(lengths, gamma_dot);
  VecOf<dim> centre = 0.5 * lengths;
  centre[1] = lengths[1] - below_top;
  const auto motion = wheel_motion<dim>(gamma_dot * (centre[1] - 0.5 * lengths[1]));
  GrainSystem<dim> first = wheel_in_gas<dim>(lengths, gamma_dot, centre, VecOf<dim>::Zero(), 0.3, 30.0, 13);
  first.set_fixed_motion(0, motion);
  first.set_periodic(box);
  for (int k = 0; k < 100; ++k) ASSERT_TRUE(first.step(dt).converged);
  std::stringstream checkpoint;
  first.save(checkpoint);
  GrainSystem<dim> resumed;
  resumed.load(checkpoint);
  resumed.set_fixed_motion(0, motion);
  resumed.set_periodic(box);
  // the reports before the first step after the load: through the images at s(t) (the walls' clock,
  // 0 after a load before review RH2's fix, gave a position 4 mm off along x); 1e-12 m: the clock is
  // the step's end summed over its sub-steps, not the checkpoint's time
  EXPECT_LT((resumed.fixed_set_position(0) - first.fixed_set_position(0)).norm(), 1e-12);
  EXPECT_LT((resumed.fixed_set_velocity(0) - first.fixed_set_velocity(0)).norm(), 1e-12);
  double torque = 0.0;
  for (int k = 0; k < 100; ++k) {
    ASSERT_TRUE(first.step(dt).converged);
    ASSERT_TRUE(resumed.step(dt).converged);
    EXPECT_TRUE(first.fixed_torque[0] == resumed.fixed_torque[0]) << "step " << k;
    EXPECT_TRUE(first.fixed_force[0] == resumed.fixed_force[0]) << "step " << k;
    torque += first.fixed_torque[0].norm();
  }
  EXPECT_GT(torque, 0.0);
  std::stringstream a, b;
  first.save(a);
  resumed.save(b);
  EXPECT_TRUE(a.str() == b.str());
}

}  // namespace

TEST(FreeSetPeriodic, WheelAcrossTheFacesMatchesTheSameWheelAwayFromThem2D) {
  expect_translation_invariance<2>(Vec2(0.03, 0.03), 0.0);
}

TEST(FreeSetPeriodic, WheelAcrossTheFacesMatchesTheSameWheelAwayFromThem3D) {
  expect_translation_invariance<3>(Vec3(0.03, 0.03, 0.012), 0.0);
}

TEST(FreeSetPeriodic, WheelAcrossTheYFaceOfALeesEdwardsBoxMatchesTheSameWheelAwayFromIt2D) {
  expect_translation_invariance<2>(Vec2(0.03, 0.03), 20.0);
}

TEST(FreeSetPeriodic, WheelAcrossTheYFaceOfALeesEdwardsBoxMatchesTheSameWheelAwayFromIt3D) {
  expect_translation_invariance<3>(Vec3(0.03, 0.03, 0.012), 20.0);
}

// A set free along x (no rotation) across the top y face of a sheared box, its first body stored an
// image away from its centre (a defect found in review, session 22: that body's image velocity counted
// twice, the set's velocity ran away by gamma_dot L_y per step)
TEST(FreeSetPeriodic, SetFreeAlongXAcrossTheYFaceOfALeesEdwardsBoxMatchesTheSameSetAwayFromIt2D) {
  expect_translation_invariance<2>(Vec2(0.03, 0.03), 20.0, true);
}

TEST(FreeSetPeriodic, SetFreeAlongXAcrossTheYFaceOfALeesEdwardsBoxMatchesTheSameSetAwayFromIt3D) {
  expect_translation_invariance<3>(Vec3(0.03, 0.03, 0.012), 20.0, true);
}

TEST(FreeSetPeriodic, WheelAcrossTheYFaceTurnsByItsTorqueReportWhichAveragesToZero2D) {
  expect_torque_balance<2>(Vec2(0.03, 0.03), 1000, 3000);
}

TEST(FreeSetPeriodic, WheelAcrossTheYFaceTurnsByItsTorqueReportWhichAveragesToZero3D) {
  expect_torque_balance<3>(Vec3(0.03, 0.03, 0.012), 300, 1000);
}

TEST(FreeSetPeriodic, RestartWithAWheelAcrossTheYFaceIsBitForBit2D) { expect_restart<2>(Vec2(0.03, 0.03)); }

TEST(FreeSetPeriodic, RestartWithAWheelAcrossTheYFaceIsBitForBit3D) { expect_restart<3>(Vec3(0.03, 0.03, 0.012)); }

// A bar of 11 grains (two rows of 5, 2.2 mm apart, and one) free along the periodic x axis (y imposed: 0), starting at
// 0.5 m/s among a gas in a box periodic along x and y: the momentum along x of the gas and the bar (M V,
// M its grains' mass) is kept to 1e-12 relative every step; the bar's reported position moves by dt V
// every step (x_n+1 = x_n + dt v_n+1, one sub-step) to 1e-12 of the period through its grains' wraps.
TEST(FreeSetPeriodic, SetFreeAlongAPeriodicAxisKeepsTheMomentumAndMovesWithoutJumps) {
  const Vec2 lengths(0.03, 0.03);
  GrainSystem<2> sys = wheel_in_gas<2>(lengths, 0.0, Vec2(0.015, 0.015), Vec2::Zero(), 0.3, 0.0, 17);
  // the wheel's grains as the bar: placed on a line, at the bar's speed
  for (int i = 0; i <= ring; ++i) {
    sys.bodies.x[std::size_t(i)] =
        i < 10 ? Vec2(0.0106 + 2.2e-3 * (i % 5), i < 5 ? 0.015 : 0.0172) : Vec2(0.015, 0.0128);
    sys.bodies.v[std::size_t(i)] = Vec2(0.5, 0.0);
    sys.bodies.omega[std::size_t(i)].setZero();
  }
  GrainSystem<2>::FixedMotion m;
  m.free[0] = true;
  sys.set_fixed_motion(0, m);
  sys.set_periodic(box_of<2>(lengths, 0.0));
  double mass = 0.0;
  for (int i = 0; i <= ring; ++i) mass += sys.mass(i);
  auto momentum = [&] {
    double p = mass * sys.bodies.v[0][0], scale = mass * std::abs(sys.bodies.v[0][0]);
    for (std::size_t b = ring + 1; b < sys.n_bodies(); ++b)
      p += sys.mass(int(b)) * sys.bodies.v[b][0], scale += sys.mass(int(b)) * sys.bodies.v[b].norm();
    return std::pair{p, scale};
  };
  int wraps = 0, checked = 0;
  double hit = 0.0;
  for (int k = 0; k < 800; ++k) {
    const auto [p0, scale] = momentum();
    const Vec2 x0 = sys.fixed_set_position(0);
    const auto before = sys.bodies.x;
    const StepReport r = sys.step(1e-4);
    ASSERT_TRUE(r.converged);
    EXPECT_NEAR(momentum().first, p0, 1e-12 * scale) << "step " << k;
    for (int i = 0; i <= ring; ++i)
      wraps += std::abs(sys.bodies.x[std::size_t(i)][0] - before[std::size_t(i)][0]) > 0.015;
    hit += sys.fixed_force[0].norm();
    if (r.n_substeps != 1) continue;
    ++checked;
    Vec2 d = sys.fixed_set_position(0) - x0;
    d[0] -= std::round(d[0] / lengths[0]) * lengths[0];
    EXPECT_NEAR(d[0], 1e-4 * sys.bodies.v[0][0], 1e-12 * lengths[0]) << "step " << k;
    EXPECT_NEAR(d[1], 0.0, 1e-12 * lengths[1]) << "step " << k;
  }
  std::printf("[ periodic ] bar: %d member wraps, %d steps of one sub-step, V = %.3g m/s at the end\n", wraps, checked,
              sys.bodies.v[0][0]);
  EXPECT_GT(wraps, 5);
  EXPECT_GT(checked, 600);
  EXPECT_GT(hit, 0.0);
}

// Two sets free along x meeting at the top y face of a sheared box (review RH2, session 22): A, three
// grains in a column straddling the face (its top one stored at the bottom, an image from A's centre),
// at 0.2 m/s; B, one grain beside A's top one, at -0.2 m/s: a head-on plastic collision (no friction
// matters: the normal is along x), V = (3 m 0.2 - m 0.2) / 4 m = 0.1 m/s for both. The same with
// everything 10 mm lower (nothing across; every velocity + gamma_dot 10 mm e_x, Lees & Edwards' Galilean
// invariance) gives the same velocities to 1e-12 m/s (round-off), B's less gamma_dot L_y where it is
// stored across the face (its own image). The two-set contact's jump gets n_b - n_a = +1 of gamma_dot L_y.
TEST(FreeSetPeriodic, TwoFreeSetsMeetAcrossTheYFaceAsAwayFromIt) {
  const double L = 0.03, gamma_dot = 20.0;
  const PeriodicBox<2> box = box_of<2>(Vec2(L, L), gamma_dot);
  auto run = [&](double dy) {
    GrainSystem<2> sys;
    const double boost = -gamma_dot * dy;
    auto add = [&](Vec2 x, Vec2 v) {
      x[1] -= dy;
      int image = 0;
      x = box.sheared_wrapped(x, 0.0, image);
      v[0] += boost - image * gamma_dot * L;
      return sys.add_grain(x, 1e-3, 2500, 0, v);
    };
    for (const double y : {L + 0.5e-3, L - 1.5e-3, L - 3.5e-3})
      sys.set_fixed_group(add(Vec2(0.01, y), Vec2(0.2, 0.0)), 0);
    sys.set_fixed_group(add(Vec2(0.01205, L + 0.5e-3), Vec2(-0.2, 0.0)), 1);
    GrainSystem<2>::FixedMotion m;
    m.free[0] = true;
    sys.set_fixed_motion(0, m);
    sys.set_fixed_motion(1, m);
    sys.set_periodic(box);
    for (int k = 0; k < 20; ++k) EXPECT_TRUE(sys.step(1e-4).converged);
    return std::pair{sys.fixed_set_velocity(0)[0] - boost, sys.fixed_set_velocity(1)[0] - boost};
  };
  const auto [a_across, b_across] = run(0.0);
  const auto [a_away, b_away] = run(0.01);
  std::printf("[ periodic ] two sets: across V_A %.15g, V_B + gamma_dot L_y %.15g; away %.15g, %.15g m/s\n", a_across,
              b_across + gamma_dot * L, a_away, b_away);
  EXPECT_NEAR(a_away, 0.1, 1e-12);  // they met (plastic: the contact law's restitution 0)
  EXPECT_NEAR(b_away, 0.1, 1e-12);
  EXPECT_NEAR(a_across, a_away, 1e-12);
  EXPECT_NEAR(b_across + gamma_dot * L, b_away, 1e-12);
}

TEST(FreeSetPeriodic, UnsupportedSetUpsAreRefusedNamingTheSet) {
  // a wheel spanning 8 mm (twice its ring's 4 mm) in a box of 15 mm: not less than half the period
  GrainSystem<2> small = wheel_in_gas<2>(Vec2(0.015, 0.03), 0.0, Vec2(0.0075, 0.015), Vec2::Zero(), 0.1, 0.0, 1);
  small.set_fixed_motion(0, wheel_motion<2>(0.0));
  std::string e = error_of([&] { small.set_periodic(box_of<2>(Vec2(0.015, 0.03), 0.0)); });
  EXPECT_NE(e.find("not less than half its period"), std::string::npos) << e;
  EXPECT_NE(e.find("fixed group 0"), std::string::npos) << e;
  EXPECT_NE(e.find("or make the box not periodic along x"), std::string::npos) << e;
  // the same in a Lees-Edwards box, periodic along every axis: the hint offers only the wider span
  GrainSystem<2> small_sheared =
      wheel_in_gas<2>(Vec2(0.015, 0.03), 10.0, Vec2(0.0075, 0.015), Vec2::Zero(), 0.1, 0.0, 1);
  small_sheared.set_fixed_motion(0, wheel_motion<2>(0.0));
  e = error_of([&] { small_sheared.set_periodic(box_of<2>(Vec2(0.015, 0.03), 10.0)); });
  EXPECT_NE(e.find("not less than half its period"), std::string::npos) << e;
  EXPECT_NE(e.find("a Lees-Edwards box is periodic along every axis"), std::string::npos) << e;
  EXPECT_EQ(e.find("not periodic along"), std::string::npos) << e;
  // the same wheel in a 30 mm box: accepted
  GrainSystem<2> wide = wheel_in_gas<2>(Vec2(0.03, 0.03), 0.0, Vec2(0.015, 0.015), Vec2::Zero(), 0.1, 0.0, 1);
  wide.set_fixed_motion(0, wheel_motion<2>(0.0));
  EXPECT_NO_THROW(wide.set_periodic(box_of<2>(Vec2(0.03, 0.03), 0.0)));
  // Lees-Edwards: a free axis y, a centre on a y face
  GrainSystem<2> sheared = wheel_in_gas<2>(Vec2(0.03, 0.03), 0.0, Vec2(0.015, 0.015), Vec2::Zero(), 0.1, 0.0, 1);
  GrainSystem<2>::FixedMotion m = wheel_motion<2>(0.0);
  m.free[1] = true;
  sheared.set_fixed_motion(0, m);
  e = error_of([&] { sheared.set_periodic(box_of<2>(Vec2(0.03, 0.03), 10.0)); });
  EXPECT_NE(e.find("free along y, the Lees-Edwards box's gradient axis"), std::string::npos) << e;
  GrainSystem<2> on_face = wheel_in_gas<2>(Vec2(0.03, 0.03), 10.0, Vec2(0.015, 0.0), Vec2::Zero(), 0.1, 0.0, 1);
  on_face.set_fixed_motion(0, wheel_motion<2>(0.0));
  e = error_of([&] { on_face.set_periodic(box_of<2>(Vec2(0.03, 0.03), 10.0)); });
  EXPECT_NE(e.find("within 1e-6 L_y of a y face"), std::string::npos) << e;
  // its y printed with every digit (a centre 1e-6 L_y = 3e-8 m off the face is told from one on it), not
  // std::to_string's six decimals: the printed y within 1e-6 L_y of a face
  const std::size_t at = e.find("at y = ");
  ASSERT_NE(at, std::string::npos) << e;
  const std::string y_text = e.substr(at + 7, e.find(" m,", at) - at - 7);
  EXPECT_FALSE(std::regex_match(y_text, std::regex(R"(-?[0-9]+\.[0-9]{6})"))) << y_text;
  const double y_printed = std::stod(y_text);
  EXPECT_LT(std::min(std::abs(y_printed), std::abs(y_printed - 0.03)), 3e-8) << y_text;
}
