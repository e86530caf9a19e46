// Fluid-only runs through the driver: output layout and contents, exact restart, bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "grainflow/fluid/linear_solver.hpp"
#include "grainflow/fluid/solver.hpp"
#include "grainflow/io/monitors.hpp"
#include "grainflow/io/render.hpp"
#include "grainflow/io/vtk_read.hpp"
#include "grainflow/mesh/mesh.hpp"
#include "grainflow/sim/commands.hpp"
#include "grainflow/sim/fluid_run.hpp"
#include "grainflow/sim/session.hpp"
#include "helpers.hpp"

using namespace grainflow;
using namespace grainflow::fluid_run_tests;

namespace {

// The scratch directories go when every test passed (kept for a look otherwise).
class RemoveScratch : public ::testing::Environment {
 public:
  void TearDown() override {
    if (!::testing::UnitTest::GetInstance()->Failed()) fs::remove_all(scratch_root());
  }
};
[[maybe_unused]] const auto* const remove_scratch = ::testing::AddGlobalTestEnvironment(new RemoveScratch);

// A transient cavity with a lid speeding up and a porous lower half: enough going on (convection,
// Picard iterations, porosity) for exactness to mean something. The mesh file is written beside.
std::string transient_case(const std::string& folder) {
  write_file(folder + "/square.geo", square_geo(1.0 / 12));
  const std::string path = folder + "/case.toml";
  write_file(path, R"(dim = 2
title = "transient cavity"
gravity = [0.0, -9.81]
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
max_iterations = 3
tolerance = 1e-4
[[fluid.regions]]
min = [0.0, 0.0]
max = [1.0, 0.5]
porosity = 0.6
drag = 2.0
[[fluid.boundaries]]
name = "lid"
type = "velocity"
velocity = [1.0, 0.0]
ramp_time = 0.3
[[fluid.boundaries]]
name = "walls"
type = "wall"
)");
  return path;
}

}  // namespace

TEST(FluidRun, WritesReadableOutput) {
  const std::string folder = scratch("layout-case"), dir = scratch("layout");
  const std::string path = transient_case(folder);
  const sim::Case c = sim::load_case(path, {"time.end=0.2"});
  const auto summary = sim::run_case(c, quiet(dir));
  EXPECT_EQ(summary.n_steps, 4);
  for (const char* f : {"case.toml", "fluid.pvd", "monitors.csv", "checkpoint.bin", "final.png", "log.txt"})
    EXPECT_TRUE(fs::exists(dir + "/" + f)) << f;
  const auto entries = io::read_pvd(dir + "/fluid.pvd");
  ASSERT_EQ(entries.size(), 3u);  // t = 0, 0.1, 0.2
  EXPECT_NEAR(entries.back().time, 0.2, 1e-12);
  const auto g = io::read_vtu(io::resolve_pvd_file(dir + "/fluid.pvd", entries.back()));
  EXPECT_GT(g.n_points(), 100u);
  EXPECT_GT(g.n_cells(), g.n_points());
  EXPECT_EQ(g.types.front(), io::VtkCellType::triangle);
  const auto& u = g.point_data.get("velocity");
  EXPECT_EQ(u.n_components, 3);
  EXPECT_EQ(u.n_tuples(), g.n_points());
  const auto& eps = g.point_data.get("porosity");
  double eps_min = 1, eps_max = 0, speed = 0;
  for (std::size_t i = 0; i < g.n_points(); ++i) {
    eps_min = std::min(eps_min, eps.float64[i]), eps_max = std::max(eps_max, eps.float64[i]);
    const double y = g.points[i].y();
    EXPECT_DOUBLE_EQ(eps.float64[i], y <= 0.5 + 1e-9 ? 0.6 : 1.0) << "node " << i;
    speed = std::max(speed, std::hypot(u.float64[3 * i], u.float64[3 * i + 1]));
  }
  EXPECT_EQ(eps_min, 0.6);
  EXPECT_EQ(eps_max, 1.0);
  EXPECT_NEAR(speed, 0.5 * (1 - std::cos(M_PI * 0.2 / 0.3)), 1e-9);  // the lid, ramped
  EXPECT_NE(g.point_data.find("pressure"), nullptr);
  EXPECT_NE(g.point_data.find("drag"), nullptr);
  const auto m = io::read_monitor_csv(dir + "/monitors.csv");
  EXPECT_EQ(m.rows.size(), 5u);  // the initial state and 4 steps
  for (const char* col :
       {"divergence_norm", "iterations", "flux_lid", "force_lid_x", "force_walls_y", "assembly_time", "solve_time"})
    EXPECT_EQ(m.column(col).size(), 5u) << col;
  // Closed cavity: no flux through the walls; the lid drags the fluid, the fluid drags the lid back.
  EXPECT_NEAR(m.column("flux_walls").back(), 0.0, 1e-12);
  EXPECT_LT(m.column("force_lid_x").back(), 0.0);
  EXPECT_GE(m.column("iterations").back(), 1.0);
  // The linear iterations of the step's solves: with the default factorisation reuse, GMRES on an
  // earlier factorisation, so more than the direct path's one per solve (FactorisationReuse.* checks
  // the counts' meaning against the direct path).
  EXPECT_GT(m.column("linear_iterations").back(), m.column("iterations").back());
  // The resolved case holds the absolute mesh path and reads back.
  const auto resolved = sim::load_case(dir + "/case.toml");
  EXPECT_TRUE(fs::path(resolved.fluid.mesh).is_absolute());
  // The picture is a real PNG, and `grainflow render` draws the fluid of the directory.
  EXPECT_GT(io::read_png(dir + "/final.png").width, 100);
  sim::RenderOptions r;
  r.directory = dir;
  r.step = 1;
  r.field = "pressure";
  r.png = dir + "/p.png";
  EXPECT_EQ(sim::render_command(r), 0);
  EXPECT_GT(io::read_png(dir + "/p.png").width, 100);
  EXPECT_NE(sim::check_case(c).find("fluid"), std::string::npos);
}

// The run cut at t = 0.3 (a checkpoint between two others) and restarted to 0.6 reproduces the
// uninterrupted run bit for bit: checkpoint, last field file, monitors (timings aside), .pvd. Also
// with BDF2 and fields that are expressions of t (set again at the checkpoint's time on restart).
TEST(FluidRun, RestartContinuesBitForBit) {
  const std::vector<std::vector<std::string>> variants = {
      {},
      {"fluid.time_scheme=bdf2", "fluid.porosity=\"0.8 + 0.1*sin(3*t)*x\"", "fluid.drag=\"t*y\"",
       "fluid.solid_velocity=[\"0.1*t\", 0]", "fluid.body_force=[0, \"-2*cos(t)\"]"}};
  for (std::size_t v = 0; v < variants.size(); ++v) {
    SCOPED_TRACE("variant " + std::to_string(v));
    const std::string folder = scratch("restart-case-" + std::to_string(v));
    const std::string path = transient_case(folder);
    const std::string a = scratch("straight-" + std::to_string(v)), b = scratch("restarted-" + std::to_string(v));
    std::vector<std::string> first = variants[v];
    first.push_back("time.end=0.3");
    sim::run_case(sim::load_case(path, variants[v]), quiet(a));
    sim::run_case(sim::load_case(path, first), quiet(b));
    sim::restart_run(b, {"time.end=0.6"}, quiet(b));
    const std::string ca = slurp(a + "/checkpoint.bin"), cb = slurp(b + "/checkpoint.bin");
    ASSERT_EQ(ca.size(), cb.size());
    EXPECT_TRUE(ca == cb) << "checkpoints differ";
    const auto ea = io::read_pvd(a + "/fluid.pvd"), eb = io::read_pvd(b + "/fluid.pvd");
    ASSERT_EQ(ea.size(), eb.size());
    ASSERT_EQ(ea.size(), 7u);
    for (std::size_t k = 0; k < ea.size(); ++k) {
      EXPECT_EQ(ea[k].time, eb[k].time);
      EXPECT_TRUE(slurp(io::resolve_pvd_file(a + "/fluid.pvd", ea[k])) ==
                  slurp(io::resolve_pvd_file(b + "/fluid.pvd", eb[k])))
          << "output " << k << " differs";
    }
    const auto ma = io::read_monitor_csv(a + "/monitors.csv"), mb = io::read_monitor_csv(b + "/monitors.csv");
    ASSERT_EQ(ma.rows.size(), 13u);
    ASSERT_EQ(mb.rows.size(), 13u);
    for (const auto& col : ma.columns)
      if (col.find("time") == std::string::npos || col == "time") {
        EXPECT_EQ(ma.column(col), mb.column(col)) << col;
      }
  }
}

// The factorisation reuse's counts in monitors.csv. Stripes of a strong drag (1000 mu / h^2, as
// FactorisationReuse.BacksOffWhileThePenalisationMovesAndReleases) sweep through a lid-driven cavity
// at 0.6 h per step, so the kept factorisation's GMRES gives up at most steps and the solver backs
// off; from t = 0.5 (step 25) they rest and the factorisation is reused. Stepped through a Session: each row equals the solver's own step report and the linear
// solver's counters (their sums are its totals since construction); a step the back-off held
// is direct and leaves one solve fewer (but where a checkpoint reset the back-off); reuse_backoff_first / _max reach the solver (2 and 2: never
// more than 2 left); reuse_backoff_after = 0 never backs off. Then a run cut at a checkpoint and
// restarted gives these columns (and every other but the timings) and the checkpoint to the bit,
// with the back-off engaged after the restart.
namespace {
std::string stripes_case(const std::string& folder) {
  write_file(folder + "/square.geo", square_geo(0.1));
  const std::string path = folder + "/case.toml";
  write_file(path, R"(dim = 2
[time]
dt = 0.02
end = 0.8
[output]
interval = 0.1
checkpoint_interval = 0.3
[fluid]
mesh = "square.geo"
density = 1.0
viscosity = 0.01
drag = "sin(2*pi*(x - 3*min(t, 0.5))/0.4) > 0.5 ? 1000 : 0"
solid_velocity = [3.0, 0.0]
[[fluid.boundaries]]
name = "lid"
type = "velocity"
velocity = [1.0, 0.0]
[[fluid.boundaries]]
name = "walls"
type = "wall"
)");
  return path;
}

// The checkpoints (every 0.3 s = 15 steps, and the last of the 40) reset the back-off after the
// step's row is written (FactorisationReuse): the row keeps what the step's solves left.
bool checkpointed_after(std::size_t step) { return step % 15 == 0 || step == 40; }

struct ReuseCounts {
  std::vector<double> factorisations, linear, backoff, left;
  long total_factorisations = 0, total_backoff_solves = 0, n_backoffs = 0;
};

ReuseCounts run_stripes(const std::string& path, const std::string& dir, const std::vector<std::string>& set) {
  sim::Session session(sim::load_case(path, set), quiet(dir));
  ReuseCounts c;
  while (!session.finished()) {
    session.step();
    const fluid::Solver<2>& s = *session.state().fluid_2d;
    const fluid::StepReport& r = s.last_report();
    c.factorisations.push_back(r.n_factorisations);
    c.linear.push_back(r.n_linear_iterations);
    c.backoff.push_back(r.n_backoff_solves);
    c.left.push_back(r.backoff_solves_left);
    if (!checkpointed_after(c.left.size())) {
      EXPECT_EQ(r.backoff_solves_left, s.linear_solver().backoff_solves_left()) << "step " << c.left.size();
    }
  }
  const fluid::LinearSolver& ls = session.state().fluid_2d->linear_solver();
  c.total_factorisations = ls.n_factorisations();
  c.total_backoff_solves = ls.n_backoff_solves();
  c.n_backoffs = ls.n_backoffs();
  session.close();
  return c;
}

double sum(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s;
}

std::vector<double> after_first(const std::vector<double>& v) { return {v.begin() + 1, v.end()}; }
}  // namespace

TEST(FluidRun, MonitorsCountTheFactorisationReuse) {
  const std::string folder = scratch("reuse-monitors-case");
  const std::string path = stripes_case(folder);
  const std::string dir = scratch("reuse-monitors");
  const ReuseCounts c = run_stripes(path, dir, {});
  const auto m = io::read_monitor_csv(dir + "/monitors.csv");
  ASSERT_EQ(m.rows.size(), 41u);  // the initial state and 40 steps
  // The initial row has no solve; then each row is the step's report.
  EXPECT_EQ(m.column("factorisations").front(), 0.0);
  EXPECT_EQ(m.column("backoff_solves_left").front(), 0.0);
  EXPECT_EQ(after_first(m.column("factorisations")), c.factorisations);
  EXPECT_EQ(after_first(m.column("linear_iterations")), c.linear);
  EXPECT_EQ(after_first(m.column("backoff_solves")), c.backoff);
  EXPECT_EQ(after_first(m.column("backoff_solves_left")), c.left);
  EXPECT_EQ(sum(c.factorisations), double(c.total_factorisations));
  EXPECT_EQ(sum(c.backoff), double(c.total_backoff_solves));
  // One solve per step (max_iterations = 1): a step the back-off held is direct and uses one up.
  for (std::size_t n = 0; n + 1 < c.left.size(); ++n)
    if (c.left[n] > 0 && !checkpointed_after(n + 1)) {
      EXPECT_EQ(c.backoff[n + 1], 1.0) << "step " << n + 2;
      EXPECT_EQ(c.factorisations[n + 1], 1.0) << "step " << n + 2;
      EXPECT_EQ(c.linear[n + 1], 1.0) << "step " << n + 2;
      EXPECT_EQ(c.left[n + 1], c.left[n] - 1) << "step " << n + 2;
    }
  EXPECT_GE(c.n_backoffs, 2) << "the stripes should make the solver back off";
  EXPECT_GE(sum(c.factorisations), 20.0);
  EXPECT_EQ(*std::min_element(c.factorisations.begin() + 25, c.factorisations.end()), 0.0) << "no reuse at rest";
  EXPECT_LT(sum(c.factorisations), sum(c.linear)) << "the counts of factorisations and iterations should differ";
  EXPECT_GE(*std::max_element(c.left.begin(), c.left.end()), 8.0) << "the back-off should double after a failed probe";
  std::printf("[reuse monitors] 40 steps: %g factorisations, %g linear iterations, %ld back-offs, %g back-off solves\n",
              sum(c.factorisations), sum(c.linear), c.n_backoffs, sum(c.backoff));

  // The back-off's keys reach the solver.
  const ReuseCounts capped =
      run_stripes(path, scratch("reuse-monitors-capped"), {"fluid.reuse_backoff_first=2", "fluid.reuse_backoff_max=2"});
  EXPECT_EQ(*std::max_element(capped.left.begin(), capped.left.end()), 2.0);
  EXPECT_GE(capped.n_backoffs, 3);
  const ReuseCounts never = run_stripes(path, scratch("reuse-monitors-never"), {"fluid.reuse_backoff_after=0"});
  EXPECT_EQ(sum(never.backoff) + sum(never.left) + double(never.n_backoffs), 0.0);
  EXPECT_GT(sum(never.linear), sum(c.linear)) << "without the back-off GMRES should waste iterations";
  const std::string e = error_of([&] { sim::load_case(path, {"fluid.reuse_backoff_max=3"}); });
  EXPECT_NE(e.find("fluid.reuse_backoff_max must be at least fluid.reuse_backoff_first"), std::string::npos) << e;

  // Restart at the checkpoint of t = 0.3 (mid-run): the same counts to the bit.
  const std::string a = scratch("reuse-monitors-straight"), b = scratch("reuse-monitors-restarted");
  sim::run_case(sim::load_case(path), quiet(a));
  sim::run_case(sim::load_case(path, {"time.end=0.3"}), quiet(b));
  sim::restart_run(b, {"time.end=0.8"}, quiet(b));
  EXPECT_TRUE(slurp(a + "/checkpoint.bin") == slurp(b + "/checkpoint.bin")) << "checkpoints differ";
  const auto ma = io::read_monitor_csv(a + "/monitors.csv"), mb = io::read_monitor_csv(b + "/monitors.csv");
  ASSERT_EQ(mb.rows.size(), 41u);
  for (const auto& col : ma.columns)
    if (col.find("time") == std::string::npos || col == "time") {
      EXPECT_EQ(ma.column(col), mb.column(col)) << col;
    }
  const auto left = mb.column("backoff_solves_left");
  EXPECT_GT(*std::max_element(left.begin() + 16, left.end()), 0.0) << "no back-off after the restart";
}

TEST(FluidRun, BadInputIsAClearError) {
  const std::string folder = scratch("bad-case");
  const std::string path = transient_case(folder);
  // A missing mesh names the file and the key.
  std::string e = error_of([&] { sim::check_case(sim::load_case(path, {"fluid.mesh=nowhere.msh"})); });
  EXPECT_NE(e.find("nowhere.msh"), std::string::npos) << e;
  EXPECT_NE(e.find("fluid.mesh"), std::string::npos) << e;
  // A condition on a group the mesh lacks names the key and the groups it has.
  e = error_of([&] { sim::check_case(sim::load_case(path, {"fluid.boundaries[1].name=inlet"})); });
  EXPECT_NE(e.find("fluid.boundaries[1].name"), std::string::npos) << e;
  EXPECT_NE(e.find("inlet"), std::string::npos) << e;
  EXPECT_NE(e.find("walls"), std::string::npos) << e;
  // A periodic pair without matching nodes.
  e = error_of([&] {
    sim::check_case(sim::load_case(path, {"fluid.boundaries[1].type=periodic", "fluid.boundaries[1].image=lid",
                                          "fluid.boundaries[1].offset=[0.3, 0.0]"}));
  });
  EXPECT_NE(e.find("fluid.boundaries"), std::string::npos) << e;
  EXPECT_NE(e.find("partner"), std::string::npos) << e;
  // Restarting a directory without a checkpoint.
  const std::string dir = scratch("no-checkpoint");
  fs::create_directories(dir);
  write_file(dir + "/case.toml", slurp(path));
  std::filesystem::copy_file(folder + "/square.geo", dir + "/square.geo");
  e = error_of([&] { sim::restart_run(dir, {}, quiet(dir)); });
  EXPECT_NE(e.find("no checkpoint"), std::string::npos) << e;
}

// A mesh group left out of [[fluid.boundaries]] is a no-slip wall (docs/case-files.md), so a `Curve{:}` group over the
// whole boundary, with only the lid listed, puts a wall on the lid's facets: refused, naming the case file, the key,
// both groups and that an unlisted group is a no-slip wall. Before 2026-12-16 the wall won at every lid node, silently
// (RH8: cylinder-2d with such a group over its inlet ran on main 8162320 with the fluid at rest, max_speed 0). Without
// the extra group the case checks. (Solver level: SharedFacets.AVelocityAndAWall* in tests/fluid.)
TEST(FluidRun, AGroupWithoutAConditionOverTheLidIsRefused) {
  const std::string folder = scratch("unlisted-all");
  const std::string path = transient_case(folder);
  EXPECT_EQ(error_of([&] { sim::check_case(sim::load_case(path, {})); }), "");
  write_file(folder + "/square.geo", square_geo(1.0 / 12) + "Physical Curve(\"all\") = Curve{:};\n");
  const std::string e = error_of([&] { sim::check_case(sim::load_case(path, {})); });
  for (const char* part : {"case.toml", "fluid.boundaries", "velocity boundary \"lid\"", "wall boundary \"all\"",
                           "share 12 facets", "a group without a condition in [[fluid.boundaries]] is a no-slip wall"})
    EXPECT_NE(e.find(part), std::string::npos) << part << " in: " << e;
}

// A solve that cannot succeed (rho / dt = 1e300 / 1e-30 overflows to infinity in the mass matrix:
// a non-finite system) ends with a DivergenceError that says where and what to do, and the output
// written before it (the initial state) stays readable.
TEST(FluidRun, DivergenceKeepsTheOutput) {
  const std::string folder = scratch("diverge-case"), dir = scratch("diverge");
  const std::string path = transient_case(folder);
  const sim::Case c = sim::load_case(path, {"fluid.density=1e300", "time.dt=1e-30", "time.end=1e-29"});
  try {
    sim::run_case(c, quiet(dir));
    FAIL() << "no DivergenceError";
  } catch (const DivergenceError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("diverged"), std::string::npos) << m;
    EXPECT_NE(m.find(dir), std::string::npos) << m;
  }
  EXPECT_GE(io::read_pvd(dir + "/fluid.pvd").size(), 1u);
  EXPECT_GE(io::read_monitor_csv(dir + "/monitors.csv").rows.size(), 1u);
}

// Periodic pairs and slip/velocity walls through the case file: plane Couette flow in a channel
// periodic in x (bottom wall at rest, top moving at U), steady Stokes: u = U y / H, which P1 holds
// exactly (tolerance 1e-9 of U: the linear solve's round-off).
TEST(FluidRun, PeriodicCouetteThroughTheCaseFile) {
  const std::string folder = scratch("couette-case"), dir = scratch("couette");
  write_file(folder + "/square.geo",
             "h = 0.1;\nPoint(1) = {0, 0, 0, h}; Point(2) = {1, 0, 0, h}; Point(3) = {1, 1, 0, h}; Point(4) = {0, 1, "
             "0, h};\nLine(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};\n"
             "Periodic Curve{2} = {-4} Translate{1, 0, 0};\nCurve Loop(1) = {1, 2, 3, 4};\nPlane Surface(1) = {1};\n"
             "Physical Curve(\"bottom\") = {1};\nPhysical Curve(\"right\") = {2};\nPhysical Curve(\"top\") = {3};\n"
             "Physical Curve(\"left\") = {4};\nPhysical Surface(\"fluid\") = {1};\n");
  write_file(folder + "/case.toml", R"(dim = 2
gravity = [0.0, 0.0]
[fluid]
mesh = "square.geo"
density = 1.0
viscosity = 0.1
mode = "stokes"
steady = true
[[fluid.boundaries]]
name = "left"
type = "periodic"
image = "right"
offset = [1.0, 0.0]
[[fluid.boundaries]]
name = "top"
type = "velocity"
velocity = [2.0, 0.0]
[[fluid.boundaries]]
name = "bottom"
type = "wall"
)");
  sim::run_case(sim::load_case(folder + "/case.toml"), quiet(dir));
  const auto entries = io::read_pvd(dir + "/fluid.pvd");
  ASSERT_EQ(entries.size(), 1u);  // a steady run writes its solution
  const auto g = io::read_vtu(io::resolve_pvd_file(dir + "/fluid.pvd", entries.back()));
  const auto& u = g.point_data.get("velocity").float64;
  double err = 0;
  for (std::size_t i = 0; i < g.n_points(); ++i)
    err = std::max({err, std::abs(u[3 * i] - 2.0 * g.points[i].y()), std::abs(u[3 * i + 1])});
  EXPECT_LT(err, 2e-9);
  const auto m = io::read_monitor_csv(dir + "/monitors.csv");
  // The shear stress mu U / H on the moving wall, per unit depth over a length of 1: -0.2 N.
  EXPECT_NEAR(m.column("force_top_x").back(), -0.2, 1e-6);
  EXPECT_NEAR(m.column("force_bottom_x").back(), 0.2, 1e-6);
  // Their moments about the origin (torque_NAME_z, session 28): the lid's shear at y = H = 1, -H F_x = 0.2 N m/m (the
  // pressure is uniform: no normal force); the floor's at y = 0, none.
  EXPECT_NEAR(m.column("torque_top_z").back(), 0.2, 1e-6);
  EXPECT_NEAR(m.column("torque_bottom_z").back(), 0.0, 1e-6);
}

// A 3D run: tetrahedra out, a rectangular parabolic inlet, the flux through the outlet equal to the
// inlet's (1e-10 relative), and restart from the end state.
TEST(FluidRun, Duct3D) {
  const std::string folder = scratch("duct-case"), dir = scratch("duct");
  write_file(folder + "/duct.geo", R"(h = 0.25;
Point(1) = {0, 0, 0, h}; Point(2) = {2, 0, 0, h}; Point(3) = {2, 1, 0, h}; Point(4) = {0, 1, 0, h};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4}; Plane Surface(1) = {1};
out[] = Extrude {0, 0, 1} { Surface{1}; };
Physical Surface("inlet") = {out[5]};
Physical Surface("outlet") = {out[3]};
Physical Surface("walls") = {1, out[0], out[2], out[4]};
Physical Volume("fluid") = {out[1]};
)");
  write_file(folder + "/case.toml", R"(dim = 3
gravity = [0.0, 0.0, 0.0]
[time]
dt = 0.1
end = 0.2
[output]
interval = 0.1
[fluid]
mesh = "duct.geo"
density = 1.0
viscosity = 0.1
[[fluid.boundaries]]
name = "inlet"
type = "velocity"
velocity = [1.0, 0.0, 0.0]
profile = "parabolic"
[[fluid.boundaries]]
name = "outlet"
type = "open"
)");
  sim::run_case(sim::load_case(folder + "/case.toml"), quiet(dir));
  const auto g = io::read_vtu(dir + "/fluid_000002.vtu");
  EXPECT_EQ(g.types.front(), io::VtkCellType::tetra);
  const auto m = io::read_monitor_csv(dir + "/monitors.csv");
  const double q_in = m.column("flux_inlet").back(), q_out = m.column("flux_outlet").back();
  EXPECT_LT(q_in, -0.3);  // 16 s (1 - s) r (1 - r) over the unit square: 4/9, less on this coarse mesh
  EXPECT_NEAR(q_in + q_out, 0.0, 1e-10 * std::abs(q_in));
  sim::restart_run(dir, {"time.end=0.3"}, quiet(dir));
  EXPECT_EQ(io::read_pvd(dir + "/fluid.pvd").size(), 4u);
  // The final picture and `grainflow render` of a 3D run: the mid-plane slice.
  EXPECT_GT(io::read_png(dir + "/final.png").width, 100);
  sim::RenderOptions r;
  r.directory = dir;
  r.field = "pressure";
  r.png = dir + "/p.png";
  EXPECT_EQ(sim::render_command(r), 0);
  EXPECT_GT(io::read_png(dir + "/p.png").width, 100);
}

// The 3D picture is the slice z = 0.25 through a 2 x 1 x 0.5 box (its shortest axis), x to the right:
// a field u_x = x shows as the colour map from left to right (viridis: green rises monotonically), and
// at x = 1 (mid-range) as the map's middle colour, to 8 levels per channel.
TEST(FluidRun, Picture3DIsTheMidPlaneSlice) {
  const std::string dir = scratch("slice");
  fs::create_directories(dir);
  const auto box = mesh::structured_box<3>(Vec3(0, 0, 0), Vec3(2, 1, 0.5), {8, 4, 3});
  io::VtkUnstructuredGrid g;
  g.set_points(std::span<const Vec3>(box.nodes()));
  std::vector<std::int32_t> cells;
  for (const auto& t : box.simplices()) cells.insert(cells.end(), t.begin(), t.end());
  g.add_cells(io::VtkCellType::tetra, cells);
  std::vector<double> u, z;
  for (const auto& x : box.nodes()) {
    u.push_back(x.x()), u.push_back(0.0), u.push_back(0.0);
    z.push_back(x.z());
  }
  g.point_data.add_vector("velocity", u, 3);
  g.point_data.add_scalar("height", z);
  io::write_vtu(dir + "/f.vtu", g);
  sim::render_fluid_picture(dir + "/u.png", dir + "/f.vtu", "slice", "velocity", 800);
  const auto png = io::read_png(dir + "/u.png");
  // Where world points land: the frame of a scene with the slice's bounds and the same options.
  io::Scene2D bounds;
  bounds.nodes = {Vec2(0, 0), Vec2(2, 1)};
  bounds.node_values = {0.0, 2.0};
  bounds.triangles = {{0, 1, 0}};
  io::RenderOptions o;
  o.width_px = 800;
  o.title = "slice   (slice z = 0.25 m)";
  o.field_name = "velocity magnitude [m/s]";
  o.margin = 0.02;
  const io::PlotFrame frame = io::plot_frame(bounds, o);
  auto green = [&](double x) {
    const Vec2 p = frame.to_pixel(Vec2(x, 0.5));
    return int(png.pixel(int(p.x()), int(p.y()))[1]);
  };
  int previous = -1;
  for (double x : {0.2, 0.6, 1.0, 1.4, 1.8}) {
    EXPECT_GT(green(x), previous) << "x = " << x;
    previous = green(x);
  }
  const Vec2 mid = frame.to_pixel(Vec2(1.0, 0.5));
  const auto c = png.pixel(int(mid.x()), int(mid.y()));
  const io::Rgb expected = io::colormap_color(io::Colormap::viridis, 0.5);
  EXPECT_NEAR(c[0], 255 * expected.r, 8);
  EXPECT_NEAR(c[1], 255 * expected.g, 8);
  EXPECT_NEAR(c[2], 255 * expected.b, 8);
  // A field constant on the slice (z = 0.25 everywhere on it) is one colour across it.
  sim::render_fluid_picture(dir + "/z.png", dir + "/f.vtu", "slice", "height", 800);
  const auto flat = io::read_png(dir + "/z.png");
  const Vec2 a = frame.to_pixel(Vec2(0.2, 0.2)), b = frame.to_pixel(Vec2(1.8, 0.8));
  EXPECT_EQ(flat.pixel(int(a.x()), int(a.y())), flat.pixel(int(b.x()), int(b.y())));
}

// A fluid restart's --set of a key the checkpoint holds or the state was built from (the mesh, its
// size factor, the initial velocity, time.dt, steady, the time scheme: BDF2's history is in the
// checkpoint) is an error naming it, and the output directory stays
// as it was; the same mesh spelled otherwise is accepted, and a property the restart applies
// (fluid.viscosity) changes the continued run.
TEST(FluidRun, RestartRefusesAChangeOfWhatTheCheckpointHolds) {
  const std::string folder = scratch("held-case"), dir = scratch("held");
  const std::string path = transient_case(folder);
  sim::run_case(sim::load_case(path, {"time.end=0.1"}), quiet(dir));
  auto bytes = [&] {
    std::map<std::string, std::string> files;
    for (const auto& e : fs::directory_iterator(dir)) files[e.path().filename().string()] = slurp(e.path().string());
    return files;
  };
  const auto before = bytes();
  for (const std::string& set :
       std::vector<std::string>{"time.dt=0.025", "fluid.mesh_size_factor=0.5", "fluid.initial_velocity=[1, 0]",
                                "fluid.mesh=\"" + folder + "/other.geo\"", "fluid.steady=true",
                                "fluid.time_scheme=\"bdf2\""}) {
    const std::string key = set.substr(0, set.find('='));
    const std::string e = error_of([&] { sim::restart_run(dir, {"time.end=0.2", set}, quiet(dir)); });
    EXPECT_NE(e.find("--set " + key + ": key " + key + " is held by the checkpoint: a restart cannot change it"),
              std::string::npos)
        << set << ": " << e;
    EXPECT_TRUE(bytes() == before) << "the refused restart with " << set << " wrote to " << dir;
  }
  const std::string plain = scratch("held-plain"), applied = scratch("held-applied");
  fs::copy(dir, plain);
  fs::copy(dir, applied);
  sim::restart_run(plain, {"time.end=0.2"}, quiet(plain));
  sim::restart_run(applied, {"time.end=0.2", "fluid.viscosity=0.02", "fluid.mesh=\"" + folder + "/./square.geo\""},
                   quiet(applied));
  const std::string cp = slurp(plain + "/checkpoint.bin"), ca = slurp(applied + "/checkpoint.bin");
  EXPECT_EQ(cp.size(), ca.size());
  EXPECT_FALSE(cp == ca) << "fluid.viscosity was not applied on restart";
}
