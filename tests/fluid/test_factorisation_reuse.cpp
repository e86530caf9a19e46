// Reuse of the fluid's LU factorisation (Parameters::reuse_factorisation, FactorisationReuse in
// linear_solver.hpp): GMRES on the current matrix, right-preconditioned by the factorisation of an
// earlier one, against the direct solve of every step.
//
// The tolerances come from the GMRES stopping test ||b - A x|| <= tol ||b|| (tol = 1e-12, the
// default) and nothing else: for the direct solution x_d with residual r_d, A (x - x_d) = r_d - r, so
//   ||x - x_d|| <= ||A^-1|| (||r|| + ||r_d||) = (||r|| + ||r_d||) / sigma_min(A) <= 2 tol ||b|| / sigma_min(A)
// when the direct residual is below tol ||b|| too (UMFPACK's is about 1e-16 ||b||, checked below);
// sigma_min is the smallest singular value, computed by a dense SVD of the (small) matrix. Over a run
// the errors of the steps add, as long as the steps do not amplify them (backward Euler damps; these
// viscous flows change slowly): n steps agree to sum_n 2 tol ||b_n|| / sigma_min(A_n), with A_n and
// b_n the direct run's. The bound takes the worst direction of A^-1 and is far from tight, and still
// far below the error of the stale factorisation used without the Krylov correction (first test).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "../fluid_run/helpers.hpp"
#include "grainflow/coupling/coupled_stepper.hpp"
#include "grainflow/fluid/linear_solver.hpp"
#include "grainflow/fluid/solver.hpp"
#include "grainflow/io/monitors.hpp"
#include "grainflow/mesh/mesh.hpp"

using namespace grainflow;
using namespace grainflow::fluid;
using namespace grainflow::fluid_run_tests;

namespace {

constexpr double krylov_tolerance = 1e-12;  // FactorisationReuse::relative_tolerance, the default

double norm(const std::vector<double>& x) {
  double s = 0;
  for (double v : x) s += v * v;
  return std::sqrt(s);
}

std::vector<double> difference(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> d(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) d[i] = a[i] - b[i];
  return d;
}

std::vector<double> residual(const CsrMatrix& a, const std::vector<double>& b, const std::vector<double>& x) {
  std::vector<double> r = b;
  for (int i = 0; i < a.n_rows; ++i)
    for (int k = a.row_offsets[std::size_t(i)]; k < a.row_offsets[std::size_t(i) + 1]; ++k)
      r[std::size_t(i)] -= a.values[std::size_t(k)] * x[std::size_t(a.columns[std::size_t(k)])];
  return r;
}

// The singular values of a small sparse matrix, largest first.
Eigen::VectorXd singular_values(const CsrMatrix& a) {
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(a.n_rows, a.n_rows);
  for (int i = 0; i < a.n_rows; ++i)
    for (int k = a.row_offsets[std::size_t(i)]; k < a.row_offsets[std::size_t(i) + 1]; ++k)
      dense(i, a.columns[std::size_t(k)]) += a.values[std::size_t(k)];
  return Eigen::BDCSVD<Eigen::MatrixXd>(dense).singularValues();
}

// The bound of the file's comment on the error of one step's solve of s, from its last system.
template <int dim>
double solve_error_bound(const Solver<dim>& s) {
  const Eigen::VectorXd sigma = singular_values(s.system_matrix());
  return 2 * krylov_tolerance * norm(s.system_rhs()) / sigma(sigma.size() - 1);
}

// The fluid's unknowns interleaved as in its system, (u, p) per node.
template <int dim>
std::vector<double> state(const Solver<dim>& s) {
  std::vector<double> x;
  for (int i = 0; i < s.mesh().n_nodes(); ++i) {
    for (int c = 0; c < dim; ++c) x.push_back(s.velocity()[std::size_t(dim * i + c)]);
    x.push_back(s.pressure()[std::size_t(i)]);
  }
  return x;
}

// A 2D channel (viscosity 0.01, inflow 1 m/s on "left", open "right", walls) with the given reuse
// setting and linear solver.
std::unique_ptr<Solver<2>> channel(const mesh::Mesh<2>& mesh, bool reuse, std::unique_ptr<LinearSolver> lu) {
  Parameters<2> par;
  par.viscosity = 0.01;
  par.reuse_factorisation = reuse;
  auto s = std::make_unique<Solver<2>>(mesh, par, std::move(lu));
  s->set_wall("top");
  s->set_wall("bottom");
  s->set_velocity("left", Vec<2>(1.0, 0.0));
  s->set_open("right", 0.0);
  return s;
}

// The channel with the default solver and a sheared initial flow, for Navier-Stokes with porosity and
// drag that change in time (set_fields): every term of the VANS matrix moves from step to step, as in
// a coupled run.
std::unique_ptr<Solver<2>> channel(const mesh::Mesh<2>& mesh, bool reuse) {
  auto s = channel(mesh, reuse, make_default_linear_solver());
  s->set_velocity_field([](const Vec<2>& x) { return Vec<2>(1 + 0.5 * std::sin(M_PI * x[0]) * x[1], 0.0); });
  return s;
}

void set_fields(Solver<2>& s, double t) {
  s.set_porosity([t](const Vec<2>& x) { return 0.7 + 0.25 * x[0] + 0.05 * std::sin(8 * t + 3 * x[1]); });
  s.set_drag([t](const Vec<2>& x) { return 2.0 + 10 * t * (1 + x[1]); }, [](const Vec<2>&) { return Vec<2>::Zero(); });
}

}  // namespace

// One solve with a factorisation of an earlier matrix (porosity and drag changed by 10-50%): the GMRES
// answer meets its residual test and the solution bound against the direct solve, while the stale
// factorisation alone (no Krylov correction) misses that bound by far.
TEST(FactorisationReuse, SolveMatchesDirectWithinTheResidualBound) {
  const auto mesh = mesh::structured_box<2>(Vec<2>(0, 0), Vec<2>(1, 1), {8, 8});
  auto fluid = channel(mesh, false);
  set_fields(*fluid, 0.0);
  fluid->assemble(0.05);
  const CsrMatrix old_matrix = fluid->system_matrix();
  set_fields(*fluid, 0.5);
  fluid->assemble(0.05);
  const CsrMatrix new_matrix = fluid->system_matrix();
  std::vector<double> b(std::size_t(new_matrix.n_rows));
  for (std::size_t i = 0; i < b.size(); ++i) b[i] = std::cos(0.37 * double(i)) + (i % 3 == 2 ? 0.0 : 1.0);

  CsrMatrix matrix = old_matrix;  // the solver keeps a pointer: one matrix whose values change
  UmfpackSolver reuse;
  reuse.set_factorisation_reuse({.enabled = true, .relative_tolerance = krylov_tolerance, .max_iterations = 20});
  std::vector<double> x, x_stale, x_direct;
  reuse.factorise(matrix);
  reuse.solve(b, x_stale);  // the old matrix's solution: what a reuse without GMRES would return
  EXPECT_EQ(reuse.n_factorisations(), 1);
  matrix.values = new_matrix.values;
  reuse.factorise(matrix);
  reuse.solve(b, x);
  EXPECT_EQ(reuse.n_factorisations(), 1) << "the factorisation was not reused";
  EXPECT_GT(reuse.n_iterations(), 1);

  UmfpackSolver direct;
  direct.factorise(new_matrix);
  direct.solve(b, x_direct);

  const double r = norm(residual(new_matrix, b, x)), r_direct = norm(residual(new_matrix, b, x_direct));
  EXPECT_LE(r, krylov_tolerance * norm(b));
  EXPECT_LE(r_direct, krylov_tolerance * norm(b));
  const Eigen::VectorXd sigma = singular_values(new_matrix);
  const double bound = (r + r_direct) / sigma(sigma.size() - 1);  // sharper than 2 tol ||b|| / sigma_min
  const double error = norm(difference(x, x_direct)), stale_error = norm(difference(x_stale, x_direct));
  EXPECT_LE(error, bound) << "relative to the solution: " << error / norm(x_direct);
  EXPECT_GT(stale_error, 100 * bound) << "the matrices differ too little for this test to see a stale solve";
}

// A transient channel of 30 steps whose matrix changes every step: with reuse it needs a fraction of
// the factorisations and ends within sum_n 2 tol ||b_n|| / sigma_min(A_n) of the direct run.
TEST(FactorisationReuse, TransientRunMatchesDirect) {
  const auto mesh = mesh::structured_box<2>(Vec<2>(0, 0), Vec<2>(1, 1), {8, 8});
  auto direct = channel(mesh, false), reuse = channel(mesh, true);
  const int n_steps = 30;
  const double dt = 0.02;
  double bound = 0;
  long factorisations = 0, iterations = 0;
  for (int n = 0; n < n_steps; ++n) {
    const double t = (n + 1) * dt;
    set_fields(*direct, t);
    set_fields(*reuse, t);
    direct->step(dt);
    const StepReport r = reuse->step(dt);
    factorisations += r.n_factorisations;
    iterations += r.n_linear_iterations;
    EXPECT_LE(r.n_linear_iterations, 21) << "step " << n;
    bound += solve_error_bound(*direct);
  }
  EXPECT_LE(factorisations, n_steps / 3) << "the factorisation is hardly reused";
  EXPECT_GT(iterations, n_steps) << "no GMRES iterations";
  const double error = norm(difference(state(*reuse), state(*direct)));
  EXPECT_LE(error, bound);
  EXPECT_GT(error, 0.0) << "reuse gave the direct result to the bit: was GMRES run at all?";
}

// The matrix jumps (the time step from 1 ms to 10 s: the mass term goes from 1000 times the viscous
// one to a hundredth of it): GMRES with the old factorisation gives up within its limit, the step
// refactorises, and its answer is the direct one within the one-solve bound.
TEST(FactorisationReuse, RefactorisesWhenTheMatrixJumps) {
  const auto mesh = mesh::structured_box<2>(Vec<2>(0, 0), Vec<2>(1, 1), {8, 8});
  auto direct = channel(mesh, false), reuse = channel(mesh, true);
  set_fields(*direct, 0.0);
  set_fields(*reuse, 0.0);
  double bound = 0;
  for (double dt : {1e-3, 1e-3, 1e-3, 10.0}) {
    direct->step(dt);
    const StepReport r = reuse->step(dt);
    bound += solve_error_bound(*direct);
    EXPECT_LE(r.n_linear_iterations, 21) << "dt " << dt;
    if (dt == 10.0) {
      EXPECT_EQ(r.n_factorisations, 1) << "no fresh factorisation after the jump";
      EXPECT_GT(r.n_linear_iterations, 1) << "the jump should have been tried with the old factorisation first";
    } else {
      EXPECT_EQ(r.n_factorisations, dt == 1e-3 && reuse->step_index() == 1 ? 1 : 0);
    }
  }
  EXPECT_LE(norm(difference(state(*reuse), state(*direct))), bound);
}

// A coupled run (a dilute suspension settling in a closed box: no contacts, so the grains follow the
// fluid smoothly) agrees with the direct run: the fluid velocity within the bound of its solves (the
// pressure of the closed box is shifted to zero mean after each solve, which the bound does not
// cover), and each grain's velocity within the same bound, as the semi-implicit drag moves a grain
// towards the fluid velocity around it and no further.
TEST(FactorisationReuse, CoupledRunMatchesDirect) {
  const double d = 2e-4, h = 3.5 * d, side = 10 * h;
  const auto mesh = mesh::structured_box<2>(Vec<2>(0, 0), Vec<2>(side, side), {10, 10});
  struct Run {
    std::unique_ptr<Solver<2>> fluid;
    grains::GrainSystem<2> grains;
    std::unique_ptr<coupling::CoupledStepper<2>> stepper;
  };
  auto make = [&](bool reuse) {
    auto run = std::make_unique<Run>();
    Parameters<2> par;
    par.density = 1000;
    par.viscosity = 1e-3;
    par.gravity = Vec<2>(0, -9.81);
    par.reuse_factorisation = reuse;
    run->fluid = std::make_unique<Solver<2>>(mesh, par);
    for (const char* name : {"left", "right", "bottom", "top"}) run->fluid->set_wall(name);
    run->grains.gravity = Vec<2>(0, -9.81);
    run->grains.boundaries.add_box(Vec<2>(0, 0), Vec<2>(side, side), run->grains.boundaries.add_tag("box"));
    for (int i = 0; i < 5; ++i)  // 6 d apart, 6 d or more from the walls
      for (int j = 0; j < 4; ++j)
        run->grains.add_grain(Vec<2>((i + 1) * 6 * d, (j + 2) * 6 * d + 0.3 * d * (i % 2)), d / 2, 2500, 0);
    coupling::CoupledParameters cp;
    cp.drag = coupling::DragLaw::di_felice;
    run->stepper = std::make_unique<coupling::CoupledStepper<2>>(run->grains, *run->fluid, mesh, cp);
    return run;
  };
  auto direct = make(false), reuse = make(true);
  double bound = 0;
  long factorisations = 0, contacts = 0;
  const int n_steps = 15;
  for (int n = 0; n < n_steps; ++n) {
    direct->stepper->step(2e-3);
    const auto r = reuse->stepper->step(2e-3);
    factorisations += r.fluid.n_factorisations;
    contacts += r.grains.n_contacts;
    bound += solve_error_bound(*direct->fluid);
  }
  EXPECT_EQ(contacts, 0) << "the grains touched: the comparison would see the contact solve's tolerance";
  EXPECT_LE(factorisations, n_steps / 3);
  EXPECT_LE(norm(difference(reuse->fluid->velocity(), direct->fluid->velocity())), bound);
  double dv = 0, v = 0;
  for (std::size_t i = 0; i < direct->grains.bodies.v.size(); ++i) {
    dv = std::max(dv, (reuse->grains.bodies.v[i] - direct->grains.bodies.v[i]).norm());
    v = std::max(v, direct->grains.bodies.v[i].norm());
  }
  EXPECT_GT(v, 1e-4) << "the grains hardly moved";
  EXPECT_LE(dv, bound);
}

// Restarts with reuse on, through the run driver: a fluid-only run and a coupled example (the jig),
// each stopped at a checkpoint of the uninterrupted run's cadence and restarted, end with the same
// checkpoint to the bit (the kept factorisation is dropped at every checkpoint write and load).
TEST(FactorisationReuse, RestartsAreBitForBit) {
  const std::string folder = scratch("reuse-restart-case");
  write_file(folder + "/square.geo", square_geo(1.0 / 12));
  write_file(folder + "/case.toml", R"(dim = 2
title = "transient porous cavity"
[time]
dt = 0.05
end = 0.6
[output]
interval = 0.1
checkpoint_interval = 0.15
[fluid]
mesh = "square.geo"
density = 1.0
viscosity = 0.01
reuse_factorisation = true
porosity = "0.8 + 0.1*sin(3*t)*x"
drag = "2*t*y"
[[fluid.boundaries]]
name = "lid"
type = "velocity"
velocity = [1.0, 0.0]
ramp_time = 0.3
[[fluid.boundaries]]
name = "walls"
type = "wall"
)");
  const std::string jig = source_dir() + "/examples/jigging-2d/case.toml";
  struct Variant {
    std::string path, first_end, end;
    std::vector<std::string> set;
  };
  const std::vector<Variant> variants = {
      {folder + "/case.toml", "time.end=0.3", "time.end=0.6", {}},
      {jig,
       "time.end=0.04",
       "time.end=0.08",
       {"fluid.reuse_factorisation=true", "output.interval=0.02", "output.checkpoint_interval=0.02"}}};
  for (std::size_t k = 0; k < variants.size(); ++k) {
    const Variant& v = variants[k];
    SCOPED_TRACE(v.path);
    const std::string a = scratch("reuse-straight-" + std::to_string(k)),
                      b = scratch("reuse-restarted-" + std::to_string(k));
    std::vector<std::string> straight = v.set, first = v.set;
    straight.push_back(v.end);
    first.push_back(v.first_end);
    sim::run_case(sim::load_case(v.path, straight), quiet(a));
    sim::run_case(sim::load_case(v.path, first), quiet(b));
    sim::restart_run(b, {v.end}, quiet(b));
    const std::string ca = slurp(a + "/checkpoint.bin"), cb = slurp(b + "/checkpoint.bin");
    ASSERT_FALSE(ca.empty());
    EXPECT_TRUE(ca == cb) << "checkpoints differ";
    if (k == 1) {  // the coupled run reports its solves: GMRES did run after the restart
      const auto m = io::read_monitor_csv(b + "/monitors.csv");
      const auto its = m.column("fluid_linear_iterations");
      ASSERT_FALSE(its.empty());
      EXPECT_GT(*std::max_element(its.begin(), its.end()), 1.0);
    }
  }
}

// Reuse is on by default (case file and Parameters) and means nothing to a linear solver that keeps
// no factorisation (PETSc's iterative ones): there it is inactive, never an error. A PETSc case with
// the key set passes the checks (a build without PETSc refuses it for the missing solver only).
// Through the API, a solver without reuse (a direct solve that factorises every matrix, standing in
// for PETSc in builds without it) runs with the default parameters and gives the reuse-off run to
// the bit, which it would not if reuse were applied to it (set_factorisation_reuse throws for such a
// solver), and the default run with UMFPACK differs from both.
namespace {

class FactorisingEverySolve : public LinearSolver {
 public:
  void analyse(const CsrMatrix& a) override { lu_.analyse(a); }
  void factorise(const CsrMatrix& a) override { lu_.factorise(a); }
  void solve(const std::vector<double>& b, std::vector<double>& x) override { lu_.solve(b, x); }
  std::string name() const override { return "factorising-every-solve"; }

 private:
  UmfpackSolver lu_;
};

}  // namespace

TEST(FactorisationReuse, InactiveWithoutAFactorisation) {
  const std::string folder = scratch("reuse-petsc-case");
  write_file(folder + "/square.geo", square_geo(0.25));
  write_file(folder + "/case.toml", R"(dim = 2
[time]
dt = 0.1
end = 0.1
[fluid]
mesh = "square.geo"
linear_solver = "petsc"
reuse_factorisation = true
[[fluid.boundaries]]
name = "walls"
type = "wall"
)");
  if (petsc_available()) {
    EXPECT_NO_THROW(sim::check_case(sim::load_case(folder + "/case.toml")));
  } else {  // the case is refused for the missing solver, and for nothing else
    const std::string e = error_of([&] { sim::check_case(sim::load_case(folder + "/case.toml")); });
    EXPECT_NE(e.find("fluid.linear_solver"), std::string::npos) << e;
    EXPECT_EQ(e.find("reuse_factorisation"), std::string::npos) << e;
  }

  const auto mesh = mesh::structured_box<2>(Vec<2>(0, 0), Vec<2>(1, 1), {8, 8});
  ASSERT_TRUE(Parameters<2>{}.reuse_factorisation) << "reuse is no longer the default: update this test";
  auto inactive = channel(mesh, true, std::make_unique<FactorisingEverySolve>());
  auto off = channel(mesh, false, make_default_linear_solver()), on = channel(mesh, true, make_default_linear_solver());
  for (int n = 0; n < 10; ++n) {
    const double t = (n + 1) * 0.02;
    for (Solver<2>* s : {inactive.get(), off.get(), on.get()}) {
      set_fields(*s, t);
      s->step(0.02);
    }
  }
  EXPECT_TRUE(state(*inactive) == state(*off)) << "the solver without reuse did not factorise every matrix";
  EXPECT_FALSE(state(*on) == state(*off)) << "the default run did not reuse its factorisation";
  if (petsc_available()) {  // and PETSc itself
    LinearSolverOptions o;
    o.solver = "petsc";
    auto petsc = channel(mesh, true, make_linear_solver(o, 2));
    EXPECT_NO_THROW(petsc->step(0.02));
  }
}

// A new pattern (the fluid's set-up run again, e.g. after new boundaries through the API) is
// analysed and factorised afresh, never solved with the factorisation of the old one: here a 2 x 2
// system, then a 3 x 3 one with reuse on. Without the pattern check the second solve runs GMRES with
// the old 2 x 2 factors on vectors of 3 (undefined behaviour), then refactorises on the old analysis
// (UMFPACK's error: checked, the test fails so).
TEST(FactorisationReuse, NewPatternIsFactorisedAfresh) {
  UmfpackSolver solver;
  solver.set_factorisation_reuse({.enabled = true, .relative_tolerance = 1e-12, .max_iterations = 20});
  CsrMatrix small;
  small.n_rows = 2;
  small.row_offsets = {0, 2, 4};
  small.columns = {0, 1, 0, 1};
  small.values = {4.0, 1.0, 1.0, 3.0};
  std::vector<double> x;
  solver.factorise(small);
  solver.solve({1.0, 2.0}, x);
  ASSERT_EQ(x.size(), 2u);
  EXPECT_NEAR(x[0], 1.0 / 11.0, 1e-14);  // (3 - 2) / 11
  EXPECT_NEAR(x[1], 7.0 / 11.0, 1e-14);  // (8 - 1) / 11
  CsrMatrix large;  // tridiagonal (2, -1): x = (1, 1, 1) for b = (1, 0, 1)
  large.n_rows = 3;
  large.row_offsets = {0, 2, 5, 7};
  large.columns = {0, 1, 0, 1, 2, 1, 2};
  large.values = {2.0, -1.0, -1.0, 2.0, -1.0, -1.0, 2.0};
  const long before = solver.n_factorisations();
  solver.factorise(large);
  solver.solve({1.0, 0.0, 1.0}, x);
  EXPECT_EQ(solver.n_factorisations(), before + 1) << "the new pattern was not factorised";
  ASSERT_EQ(x.size(), 3u);
  for (double v : x) EXPECT_NEAR(v, 1.0, 1e-13);
}

// The back-off (FactorisationReuse::backoff_*): a penalisation that moves every step, as a resolved
// grain's Brinkman term does (examples/sedimentation-2d), here stripes of gamma = 1000 mu / h^2 (the
// example's resolved_penalty), 0.13 wide every 0.4 (1.3 h and 4 h on the 10 x 10 mesh), moving with
// their solid velocity by 0.6 h per step (the example's cylinder at its terminal velocity): the matrix
// changes at nodes all over the channel every step, which GMRES on the last factorisation cannot
// correct within its 20 iterations (it gives up at 39 of 40 steps).
namespace {

constexpr double stripe_speed = 3.0, stripe_dt = 0.02;  // 0.06 per step: 0.6 h on the 10 x 10 mesh

void set_stripes(Solver<2>& s, double shift) {
  const double gamma = 1000 * 0.01 / (0.1 * 0.1);  // 1000 mu / h^2
  s.set_drag([=](const Vec<2>& x) { return std::sin(2 * M_PI * (x[0] - shift) / 0.4) > 0.5 ? gamma : 0.0; },
             [](const Vec<2>&) { return Vec<2>(stripe_speed, 0.0); });
}

// UMFPACK with reuse whose back-off can be switched off (fluid::Parameters leaves it at its defaults).
class ReuseWithBackoff : public LinearSolver {
 public:
  explicit ReuseWithBackoff(bool backoff) : backoff_(backoff) {}
  void analyse(const CsrMatrix& a) override { lu_.analyse(a); }
  void factorise(const CsrMatrix& a) override { lu_.factorise(a); }
  void solve(const std::vector<double>& b, std::vector<double>& x) override { lu_.solve(b, x); }
  std::string name() const override { return lu_.name(); }
  int n_iterations() const override { return lu_.n_iterations(); }
  bool reuses_factorisations() const override { return true; }
  void set_factorisation_reuse(const FactorisationReuse& reuse) override {
    FactorisationReuse r = reuse;
    if (!backoff_) r.backoff_after = 0;
    lu_.set_factorisation_reuse(r);
  }
  void refresh_factorisation() override { lu_.refresh_factorisation(); }
  long n_factorisations() const override { return lu_.n_factorisations(); }
  long n_backoffs() const override { return lu_.n_backoffs(); }
  long n_backoff_solves() const override { return lu_.n_backoff_solves(); }

 private:
  bool backoff_;
  UmfpackSolver lu_;
};

}  // namespace

// 40 steps with the stripes moving, then 50 with them at rest. Moving: without the back-off GMRES
// gives up at most solves (each then redone directly); with it, the solver backs off and makes most
// solves direct, spending fewer linear iterations (a direct solve counts 1). Both runs end within
// the summed bound of the file's comment of the direct run. At rest: the back-off releases within its
// longest length (32 solves) and the last 15 steps reuse the factorisation without backing off.
TEST(FactorisationReuse, BacksOffWhileThePenalisationMovesAndReleases) {
  const auto mesh = mesh::structured_box<2>(Vec<2>(0, 0), Vec<2>(1, 1), {10, 10});
  auto direct = channel(mesh, false, make_default_linear_solver());
  auto backoff = channel(mesh, true, std::make_unique<ReuseWithBackoff>(true));
  auto plain = channel(mesh, true, std::make_unique<ReuseWithBackoff>(false));
  const int moving = 40, resting = 50, last = 15;
  double bound = 0, shift = 0;
  long gave_up = 0, iterations_backoff = 0, iterations_plain = 0;
  long backoff_solves_moving = 0, backoff_solves_at_last = 0, backoffs_at_last = 0, factorisations_last = 0;
  for (int n = 0; n < moving + resting; ++n) {
    if (n < moving) shift += stripe_speed * stripe_dt;
    for (Solver<2>* s : {direct.get(), backoff.get(), plain.get()}) set_stripes(*s, shift);
    direct->step(stripe_dt);
    const StepReport rb = backoff->step(stripe_dt), rp = plain->step(stripe_dt);
    bound += solve_error_bound(*direct);
    if (n < moving) {
      iterations_backoff += rb.n_linear_iterations;
      iterations_plain += rp.n_linear_iterations;
      if (rp.n_factorisations == 1 && rp.n_linear_iterations > 1) ++gave_up;
    }
    if (n == moving - 1) {
      SCOPED_TRACE("while moving");
      EXPECT_GE(gave_up, 3 * moving / 4) << "the matrix changes too little for this test";
      EXPECT_GE(backoff->linear_solver().n_backoffs(), 2);
      backoff_solves_moving = backoff->linear_solver().n_backoff_solves();
      EXPECT_GE(backoff_solves_moving, moving / 2);
      EXPECT_EQ(plain->linear_solver().n_backoff_solves(), 0);
      EXPECT_LT(iterations_backoff, iterations_plain);
      EXPECT_LE(norm(difference(state(*backoff), state(*direct))), bound);
      EXPECT_LE(norm(difference(state(*plain), state(*direct))), bound);
    }
    if (n == moving + resting - last - 1) {
      backoff_solves_at_last = backoff->linear_solver().n_backoff_solves();
      backoffs_at_last = backoff->linear_solver().n_backoffs();
    }
    if (n >= moving + resting - last) factorisations_last += rb.n_factorisations;
  }
  std::printf(
      "[back-off] moving, 40 steps: without back-off GMRES gave up at %ld, %ld linear iterations; with it "
      "%ld direct solves, %ld linear iterations; at rest: released after %ld more direct solves (%ld back-offs "
      "in all), %ld factorisations in the last 15 steps\n",
      gave_up, iterations_plain, backoff_solves_moving, iterations_backoff,
      backoff_solves_at_last - backoff_solves_moving, backoffs_at_last, factorisations_last);
  EXPECT_EQ(backoff->linear_solver().n_backoff_solves(), backoff_solves_at_last) << "the back-off did not release";
  EXPECT_EQ(backoff->linear_solver().n_backoffs(), backoffs_at_last);
  EXPECT_LE(factorisations_last, last / 3) << "the factorisation is not reused at rest";
  EXPECT_LE(norm(difference(state(*backoff), state(*direct))), bound);
}

// A restart while the solver is backing off: a run saved at step 17 and continued, and a new solver
// loaded from that state, take the same decisions after it (the back-off is reset by save and load
// alike: FactorisationReuse) and end with the same state to the bit; the back-off engages again in
// both. Without the reset in save the saved run would keep backing off while the loaded one tries the
// factorisation again: their iteration counts would differ.
TEST(FactorisationReuse, RestartWhileBackingOffIsBitForBit) {
  const auto mesh = mesh::structured_box<2>(Vec<2>(0, 0), Vec<2>(1, 1), {10, 10});
  auto straight = channel(mesh, true, make_default_linear_solver());
  auto restarted = channel(mesh, true, make_default_linear_solver());
  const int saved_at = 17, n_steps = 40;
  std::stringstream checkpoint;
  std::vector<int> iterations_straight, iterations_restarted;
  long backoff_solves_saved = 0;
  for (int n = 0; n < n_steps; ++n) {
    set_stripes(*straight, (n + 1) * stripe_speed * stripe_dt);
    const StepReport r = straight->step(stripe_dt);
    if (n >= saved_at) iterations_straight.push_back(r.n_linear_iterations);
    if (n + 1 == saved_at) {
      EXPECT_GE(straight->linear_solver().n_backoff_solves(), 4) << "no back-off solves before the save";
      straight->save(checkpoint);
      backoff_solves_saved = straight->linear_solver().n_backoff_solves();
    }
  }
  restarted->load(checkpoint);
  for (int n = saved_at; n < n_steps; ++n) {
    set_stripes(*restarted, (n + 1) * stripe_speed * stripe_dt);
    iterations_restarted.push_back(restarted->step(stripe_dt).n_linear_iterations);
  }
  EXPECT_EQ(iterations_restarted, iterations_straight);
  EXPECT_GT(restarted->linear_solver().n_backoff_solves(), 4) << "no back-off after the restart";
  EXPECT_EQ(restarted->linear_solver().n_backoff_solves(),
            straight->linear_solver().n_backoff_solves() - backoff_solves_saved);
  EXPECT_TRUE(state(*restarted) == state(*straight)) << "the restart is not the uninterrupted run to the bit";
}
