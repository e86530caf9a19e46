// Sub-step halving and the at-rest switch (GrainSystem::step, substep, setup_contacts).
//
// A halving subdivides a sub-step h0 that the contact solver could not converge; it must make the
// step easier, never more violent. An overlap past the allowed one, s = allowed_overlap * tol, is
// corrected at (|g| - s) / h0 over the step's nominal sub-step h0, whatever the halving (over the
// halved h the speed doubles per level: 14 halvings once threw grains out at 36 m/s). In a rigid
// chain of n contacts on a fixed floor, each asked to separate at most at that speed, grain k moves
// at most at k (|g| - s) / h0 relative to the floor (relative velocities add along the chain;
// Moreau-Jean, Jean 1999, CMAME 177), plus the |g| dt gravity gives it over the step.
//
// At rest (the resting test, plain sweeps, the acceptance of an unmet resting test): every body and
// every wall within the alert distance slower than rest_speed tol / h0. A pile that a moving wall
// touches is driven, not at rest.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "helpers.hpp"

using namespace grainflow;
using namespace grainflow::grains;

namespace {

template <class T>
class HalvingTest : public ::testing::Test {};
using Dims = ::testing::Types<std::integral_constant<int, 2>, std::integral_constant<int, 3>>;
TYPED_TEST_SUITE(HalvingTest, Dims);

double max_speed(const auto& s) {
  double v = 0.0;
  for (std::size_t b = 0; b < s.n_bodies(); ++b) v = std::max(v, s.bodies.v[b].norm());
  return v;
}

}  // namespace

// A stack of 6 grains on a floor, released at rest with every contact overlapping by 3 tol (past
// the tolerance, 2.5 tol past the slop), one step of 1 ms (one nominal sub-step, h0 = dt) with a
// budget of 1 sweep per solve, up to 14 halvings. The solve halves; the largest grain speed at the
// end of the step stays below the un-halved correction bound 6 (3 tol - s) / h0 + |g| dt
// (= 1.0e-2 m/s), and the halved sub-steps converge (their interpenetration test follows the target:
// without that, every level fails and the step ends unconverged after 16383 halvings). With the
// correction over the halved h the grains leave at up to (3 tol - s) / h of the deepest halving
// (measured with that rule, 2026-12-13: 1.15 m/s after 20 halvings, unconverged).
TYPED_TEST(HalvingTest, OverlapCorrectionSpeedIsBoundedByTheUnhalvedOne) {
  constexpr int dim = TypeParam::value;
  const double r = 0.01, dt = 1e-3, g = 9.81;
  const int n = 6;
  GrainSystem<dim> s;
  s.gravity = test::up<dim>(-g);
  test::add_floor(s);
  s.set_friction(0, 0, 0.5);
  const double tol = s.parameters.tolerance_relative * r;
  const double overlap = 3 * tol;
  for (int i = 0; i < n; ++i) s.add_grain(test::up<dim>(r - overlap + i * (2 * r - overlap)), r, 2500, 0);
  s.parameters.max_iterations = 1;
  s.parameters.max_halvings = 14;
  const StepReport rep = s.step(dt);
  ASSERT_EQ(rep.n_substeps, rep.n_halvings + 1) << "one nominal sub-step, halved";
  EXPECT_GE(rep.n_halvings, 3) << "the solve must halve for the test to reach the rule";
  EXPECT_TRUE(rep.converged);
  const double slop = s.parameters.allowed_overlap * tol;
  const double bound = n * (overlap - slop) / dt + g * dt;
  const double speed = max_speed(s);
  EXPECT_LT(speed, bound);
  std::printf(
      "%dD: %d halvings, %d sub-steps, converged %d, largest speed %.3g m/s (bound %.3g m/s), overlap %.3g tol\n", dim,
      rep.n_halvings, rep.n_substeps, int(rep.converged), speed, bound, rep.max_overlap / tol);
}

// A lattice pile (4 columns of 5 disks / 4 x 4 columns of 5 spheres, mu = 0.5 between grains) at
// rest in a box on a belt floor that does not touch the box's own floor (frictionless against the
// grains, so the pile stays put). After 300 steps at rest the gravity grows by 0.1 % and the
// resting test asks 1e-9 tol in a budget of 3 sweeps, which it cannot meet: at rest, such a solve is
// accepted on the ordinary test (StepReport::n_rest_accepted; the control with the belt still
// checks that the set-up reaches that rule). With the belt sliding at 1 mm/s (50 times rest_speed
// tol / h) the pile touches a moving wall: it is not at rest, no solve gets the resting treatment,
// and every step converges on the ordinary test alone (some by halving, as any moving pile's solve
// that 3 sweeps do not converge).
TYPED_TEST(HalvingTest, PileTouchingAMovingWallIsNotAtRest) {
  constexpr int dim = TypeParam::value;
  using Vec = typename Dim<dim>::Vec;
  const double r = 0.01, dt = 1e-3;
  const int nx = 4, nz = 5, ny = dim == 3 ? nx : 1;
  auto accepted_at_rest = [&](double belt_speed, double worklist) {
    GrainSystem<dim> s;
    s.parameters.worklist = worklist;
    s.gravity = test::up<dim>(-9.81);
    s.set_n_materials(2);
    s.set_friction(0, 0, 0.5);
    s.set_friction(0, 1, 0.0);
    Vec lo = Vec::Zero(), hi = Vec::Constant(2 * r * nx);
    lo[dim - 1] = -0.05;  // the box's floor out of reach (alert distance r / 2)
    hi[dim - 1] = 1.0;
    s.boundaries.add_box(lo, hi, s.boundaries.add_tag("box"));
    const int belt = s.boundaries.add_tag("floor", 1);
    test::add_floor(s);
    for (int k = 0; k < nz; ++k)
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
          Vec x = Vec::Constant(r + 2 * r * j);
          x[0] = r + 2 * r * i;
          x[dim - 1] = r + 2 * r * k;
          s.add_grain(x, r, 2500, 0);
        }
    for (int k = 0; k < 300; ++k) EXPECT_TRUE(s.step(dt).converged);
    Vec belt_velocity = Vec::Zero();
    belt_velocity[0] = belt_speed;
    s.boundaries.set_motion(belt, belt_velocity, Dim<dim>::Spin::Zero(), Vec::Zero());
    s.gravity *= 1.001;
    s.parameters.rest_tolerance = 1e-9;
    s.parameters.max_iterations = 3;
    int accepted = 0;
    for (int k = 0; k < 50; ++k) {
      const StepReport rep = s.step(dt);
      EXPECT_TRUE(rep.converged) << "belt at " << belt_speed << " m/s, step " << k;
      accepted += rep.n_rest_accepted;
    }
    return accepted;
  };
  // the same with worklist sweeps (their budget ends on a full sweep, which the rule needs)
  for (const double worklist : {0.0, 0.5}) {
    SCOPED_TRACE("worklist " + std::to_string(worklist));
    const int still = accepted_at_rest(0.0, worklist);
    const int moving = accepted_at_rest(1e-3, worklist);
    EXPECT_GT(still, 0) << "the resting test was always met: the set-up does not reach the rule";
    EXPECT_EQ(moving, 0);
    std::printf("%dD, worklist %.1f: solves accepted at rest in 50 steps: %d with the belt still, %d with it moving\n",
                dim, worklist, still, moving);
  }
}

// Open gaps keep the halved sub-step's kinematics (g + h u_n >= 0 over the h actually taken): a disk
// falling at 20 m/s onto the floor, 4 mm above it, in steps that halve (a stack beside it, every
// contact 3 tol deep, 1 sweep per solve, 171 halvings) never passes into the floor and ends on it
// (its centre within tol of r, at rest: perfectly inelastic, |v| below the tolerance's tol / h0 and
// the g dt of a step). A guard, not a discriminating test: a gap law over h0 would stop the disk
// short in each halved sub-step, but the unhalved ones close that gap within the 3 steps (measured:
// 1e-3 tol from r).
TEST(Halving, FallingGrainLandsOnTheFloorInHalvedSubSteps) {
  const double r = 0.01, dt = 1e-3, g = 9.81;
  GrainSystem<2> s;
  s.gravity = Vec2(0, -g);
  test::add_floor(s);
  s.set_friction(0, 0, 0.5);
  const double tol = s.parameters.tolerance_relative * r;
  const double overlap = 3 * tol;
  for (int i = 0; i < 6; ++i) s.add_grain(Vec2(0, r - overlap + i * (2 * r - overlap)), r, 2500, 0);
  const int disk = static_cast<int>(s.n_bodies());
  s.add_grain(Vec2(0.5, r + 4e-3), r, 2500, 0, Vec2(0, -20.0));
  s.parameters.max_iterations = 1;
  s.parameters.max_halvings = 14;
  int halvings = 0;
  for (int k = 0; k < 3; ++k) {
    const StepReport rep = s.step(dt);
    halvings += rep.n_halvings;
    EXPECT_GT(s.bodies.x[disk].y(), r - tol) << "step " << k << ": the disk passed into the floor";
  }
  EXPECT_GT(halvings, 0) << "the steps must halve for the test to reach the rule";
  EXPECT_NEAR(s.bodies.x[disk].y(), r, tol);
  const double h0 = dt / std::ceil(8 * (20.0 + g * dt) * dt / r);
  EXPECT_LT(s.bodies.v[disk].norm(), tol / h0 + g * dt);
  std::printf("falling disk: %d halvings in 3 steps, centre %.3g tol from r, speed %.3g m/s\n", halvings,
              (s.bodies.x[disk].y() - r) / tol, s.bodies.v[disk].norm());
}
