// The extrapolated warm start (SolverParameters::warm_start_extrapolation, setup_contacts): a contact
// present in the last two accepted sub-steps starts from F_n + c r (F_n - F_{n-1}) instead of F_n.
// Where the reactions change linearly in time (a stack under a load that grows at a constant rate) the
// prediction with c = 1 is the next sub-step's solution, so the solve has nearly nothing left to do;
// the converged state is the same within the tolerance. Off (c = 0) nothing changes, and checkpoints
// are the version 9 ones; on, the older reactions are in the checkpoint (version 11) and a restart is
// exact. Breakages tried (each made a test below fail, then reverted): the extrapolation's sign
// reversed (F_n - s (F_n - F_{n-1}): the stack's sweeps no fewer), the older cache not written to
// checkpoints (the restart differing).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <sstream>
#include <string>

#include "grainflow/core/error.hpp"
#include "helpers.hpp"

using namespace grainflow;
using namespace grainflow::grains;

template <class T>
class WarmStartTest : public ::testing::Test {};
using Dims = ::testing::Types<std::integral_constant<int, 2>, std::integral_constant<int, 3>>;
TYPED_TEST_SUITE(WarmStartTest, Dims);

namespace {

// A frictionless vertical stack of n grains on the floor, a downward force on the top grain growing
// by the same amount every step (one sub-step per step: the grains are at rest): the reaction below
// grain i over a step is ((n - i) m g + F_k) h, exactly linear in k. Returns the sweeps of steps
// [warm_up, steps) and checks every step's reactions against that within n (n + 1) / 2 m tol / h (as
// NetworkCorrectionTest.FrictionlessStackIsSolvedByTheCorrection: each contact's relative normal
// velocity within tol / h).
template <int dim>
long loaded_stack_sweeps(double extrapolation) {
  const int n = 10, steps = 60, warm_up = 5;
  const double r = 0.01, rho = 2500, g = 9.81, h = 1e-3, tol = 1e-10;
  GrainSystem<dim> s;
  s.gravity = test::up<dim>(-g);
  test::add_floor(s);
  for (int i = 0; i < n; ++i) s.add_grain(test::up<dim>(r + 2 * r * i), r, rho, 0);
  s.parameters.tolerance_absolute = tol;
  s.parameters.warm_start_extrapolation = extrapolation;
  const double m = s.mass(0);
  const double rate = 0.05 * n * m * g;  // the load's growth per step: the weight doubled in 20 steps
  long sweeps = 0;
  for (int k = 0; k < steps; ++k) {
    const double load = rate * k;
    s.bodies.force[n - 1] = test::up<dim>(-load);
    const StepReport rep = s.step(h);
    EXPECT_TRUE(rep.converged) << "step " << k;
    EXPECT_EQ(rep.n_substeps, 1) << "step " << k;
    if (k >= warm_up) sweeps += rep.n_iterations;
    const auto& cs = s.contacts();
    int checked = 0;
    for (std::size_t c = 0; c < cs.size(); ++c) {
      int i = -1;  // the contact below grain i: the floor's for i = 0, else the one with grain i - 1
      if (cs.body_b[c] < 0)
        i = 0;
      else if (cs.body_b[c] == cs.body_a[c] + 1 || cs.body_a[c] == cs.body_b[c] + 1)
        i = std::max(cs.body_a[c], cs.body_b[c]);
      if (i < 0) continue;
      EXPECT_NEAR(cs.impulse[c][0], ((n - i) * m * g + load) * h, n * (n + 1) / 2 * m * tol / h)
          << "step " << k << ", contact below grain " << i << ", extrapolation " << extrapolation;
      ++checked;
    }
    EXPECT_EQ(checked, n) << "step " << k;
  }
  std::printf("%dD stack of %d under a growing load, extrapolation %g: %ld sweeps over steps %d-%d\n", dim, n,
              extrapolation, sweeps, warm_up, steps - 1);
  return sweeps;
}

}  // namespace

// Measured: 21984 sweeps plain against 1464 with c = 1 (2D), 21984 against 1397 (3D).
TYPED_TEST(WarmStartTest, LinearlyGrowingLoadOnAStackIsPredicted) {
  constexpr int dim = TypeParam::value;
  const long plain = loaded_stack_sweeps<dim>(0.0);
  const long extrapolated = loaded_stack_sweeps<dim>(1.0);
  EXPECT_LT(extrapolated, plain / 4);
}

// Exact restart with the extrapolation on: k steps, save, load into a fresh system, N - k steps == N
// steps uninterrupted, bit for bit (the factor, the older reactions and the two sub-steps' lengths are
// in the checkpoint). A settling frictional pile (mu = 0.3), whose reactions change from step to
// step. A checkpoint without the extrapolation is version 9 (unchanged), with it version 11.
TYPED_TEST(WarmStartTest, RestartedRunMatchesUninterruptedBitForBit) {
  constexpr int dim = TypeParam::value;
  const double r = 1e-3, g = 9.81, dt = 1e-3;
  const int N = 30, k = 13;
  auto build = [&](GrainSystem<dim>& s) {
    test::build_walled_pile(s, r, g);
    s.parameters.tolerance_relative = 1e-3;
    s.parameters.warm_start_extrapolation = 0.5;
  };
  GrainSystem<dim> full;
  build(full);
  for (int i = 0; i < N; ++i) ASSERT_TRUE(full.step(dt).converged);
  GrainSystem<dim> first;
  build(first);
  for (int i = 0; i < k; ++i) first.step(dt);
  std::stringstream checkpoint;
  first.save(checkpoint);
  GrainSystem<dim> resumed;
  resumed.load(checkpoint);
  EXPECT_EQ(resumed.parameters.warm_start_extrapolation, 0.5);
  for (int i = k; i < N; ++i) resumed.step(dt);
  ASSERT_EQ(full.n_bodies(), resumed.n_bodies());
  for (std::size_t i = 0; i < full.n_bodies(); ++i) {
    for (int d = 0; d < dim; ++d) {
      EXPECT_EQ(full.bodies.x[i][d], resumed.bodies.x[i][d]) << "body " << i;
      EXPECT_EQ(full.bodies.v[i][d], resumed.bodies.v[i][d]) << "body " << i;
    }
    for (int d = 0; d < Dim<dim>::n_spin; ++d) EXPECT_EQ(full.bodies.omega[i][d], resumed.bodies.omega[i][d]);
  }
  std::stringstream a, b;
  full.save(a);
  resumed.save(b);
  EXPECT_TRUE(a.str() == b.str()) << "the end checkpoints differ";

  for (const double c : {0.0, 0.5}) {
    GrainSystem<dim> s;
    test::build_walled_pile(s, r, g);
    s.parameters.warm_start_extrapolation = c;
    s.step(dt);
    std::stringstream out;
    s.save(out);
    const std::string bytes = out.str();
    ASSERT_GT(bytes.size(), 12u);
    std::uint32_t version = 0;
    std::memcpy(&version, bytes.data() + 8, sizeof version);  // after the 8-byte magic number
    EXPECT_EQ(version, c > 0 ? 11u : 9u);
  }
}

// contact.warm_start_extrapolation accepts [0, 1] (case.cpp); the API refuses the same values with an
// error naming the key, before any state changes.
TYPED_TEST(WarmStartTest, OutOfRangeFactorIsAnErrorNamingIt) {
  constexpr int dim = TypeParam::value;
  for (const double c : {-0.1, 1.5, std::numeric_limits<double>::quiet_NaN()}) {
    GrainSystem<dim> s;
    s.gravity = test::up<dim>(-9.81);
    test::add_floor(s);
    s.add_grain(test::up<dim>(0.011), 0.01, 2500, 0);
    s.parameters.warm_start_extrapolation = c;
    try {
      s.step(1e-3);
      ADD_FAILURE() << "warm_start_extrapolation " << c << " accepted";
    } catch (const Error& err) {
      EXPECT_NE(std::string(err.what()).find("contact.warm_start_extrapolation"), std::string::npos) << err.what();
    }
    EXPECT_EQ(s.time, 0.0);
  }
}
