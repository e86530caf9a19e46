// Coupled runs (grains in a fluid) through the driver: exact restart, output layout and contents,
// monitors (volume balance, counters), pictures, and bad input.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <set>
#include <sstream>
#include <utility>

#include "grainflow/core/error.hpp"
#include "grainflow/coupling/drag.hpp"
#include "grainflow/fluid/linear_solver.hpp"
#include "grainflow/fluid/solver.hpp"
#include "grainflow/grains/grain_system.hpp"
#include "grainflow/io/monitors.hpp"
#include "grainflow/io/render.hpp"
#include "grainflow/io/vtk_read.hpp"
#include "grainflow/sim/case.hpp"
#include "grainflow/sim/commands.hpp"
#include "grainflow/sim/session.hpp"
#include "grainflow/sim/simulation.hpp"
#include "run_test_support.hpp"

using namespace grainflow;
namespace fs = std::filesystem;

namespace {

using test_support::quiet;
using test_support::run_straight_and_restarted;
using test_support::scratch;
using test_support::slurp;
using test_support::write_cube_case;

// A 2 x 4 cm box of water (mesh h = 4 mm) with 40 glass beads of 1 mm diameter falling from its upper
// half onto the floor: dilute, so the grains settle at their terminal velocity, collide and stack.
const char* box_geo = R"(h = 0.004;
Point(1) = {0, 0, 0, h}; Point(2) = {0.02, 0, 0, h}; Point(3) = {0.02, 0.04, 0, h}; Point(4) = {0, 0.04, 0, h};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Physical Curve("bottom") = {1};
Physical Curve("walls") = {2, 3, 4};
Physical Surface("fluid") = {1};
)";

const char* rain_2d = R"(dim = 2
title = "beads in water"
[time]
dt = 2e-3
end = 0.12
[output]
interval = 0.02
checkpoint_interval = 0.04
[[grains]]
generator = "random"
min = [0.001, 0.02]
max = [0.019, 0.039]
count = 40
radius = 5e-4
[[boundaries]]
name = "box"
shape = "box"
min = [0.0, 0.0]
max = [0.02, 0.04]
open_top = false
[fluid]
mesh = "box.geo"
density = 1000.0
viscosity = 1e-3
[[fluid.boundaries]]
name = "bottom"
type = "wall"
[[fluid.boundaries]]
name = "walls"
type = "wall"
[coupling]
drag = "di_felice"
)";

// The case text written beside its mesh in a fresh folder; returns the case path.
std::string write_case(const std::string& name, const std::string& text = rain_2d) {
  const std::string folder = scratch(name + "-case");
  fs::create_directories(folder);
  std::ofstream(folder + "/box.geo") << box_geo;
  std::ofstream(folder + "/case.toml") << text;
  return folder + "/case.toml";
}

using test_support::error_of;

using test_support::expect_same_bytes;

// The case run straight to 0.08 s and cut at 0.04 s then restarted to 0.08 s through the driver: the end
// checkpoints byte for byte; returns both runs' monitors (straight, restarted) for the caller's columns.
std::pair<io::MonitorTable, io::MonitorTable> straight_and_restarted_to_008(const std::string& path,
                                                                            const std::string& name) {
  const std::string a = scratch(name + "-straight"), b = scratch(name + "-restarted");
  sim::run_case(sim::load_case(path, {"time.end=0.08"}), quiet(a));
  sim::run_case(sim::load_case(path, {"time.end=0.04"}), quiet(b));
  sim::restart_run(b, {"time.end=0.08"}, quiet(b));
  expect_same_bytes(a + "/checkpoint.bin", b + "/checkpoint.bin");
  return {io::read_monitor_csv(a + "/monitors.csv"), io::read_monitor_csv(b + "/monitors.csv")};
}

// A run cut at t_cut and restarted to t_end ends in the same bytes as the run straight to t_end:
// checkpoint (grains, warm-start cache, fluid state), last grain and fluid outputs, monitors.
void expect_exact_restart(const std::vector<std::string>& extra, const std::string& tag) {
  const std::string path = write_case("restart-" + tag);
  const std::string a = scratch("straight-" + tag), b = scratch("restarted-" + tag);
  std::vector<std::string> full = extra, first = extra;
  full.push_back("time.end=0.12");
  first.push_back("time.end=0.04");
  sim::run_case(sim::load_case(path, full), quiet(a));
  sim::run_case(sim::load_case(path, first), quiet(b));
  sim::restart_run(b, {"time.end=0.12"}, quiet(b));
  expect_same_bytes(a + "/checkpoint.bin", b + "/checkpoint.bin");
  for (const char* stem : {"grains", "fluid"}) {
    const std::string pa = a + "/" + stem + ".pvd", pb = b + "/" + stem + ".pvd";
    const auto ea = io::read_pvd(pa), eb = io::read_pvd(pb);
    ASSERT_EQ(ea.size(), eb.size()) << stem;
    ASSERT_EQ(ea.size(), 7u) << stem;  // t = 0, 0.02, ..., 0.12
    expect_same_bytes(io::resolve_pvd_file(pa, ea.back()), io::resolve_pvd_file(pb, eb.back()));
  }
  const auto ma = io::read_monitor_csv(a + "/monitors.csv"), mb = io::read_monitor_csv(b + "/monitors.csv");
  ASSERT_EQ(ma.rows.size(), 61u);
  ASSERT_EQ(mb.rows.size(), 61u);
  for (const char* column : {"time", "kinetic_energy", "max_fluid_speed", "fluid_force_bottom_y", "force_box_y",
                             "max_implicit_factor", "volume_error", "fluid_linear_iterations", "fluid_factorisations",
                             "fluid_backoff_solves", "fluid_backoff_solves_left"})
    EXPECT_EQ(ma.column(column), mb.column(column)) << column;
  // The grains did move and touch the fluid (not a trivial state).
  const auto ke = ma.column("kinetic_energy");
  EXPECT_GT(*std::max_element(ke.begin(), ke.end()), 0.0);
  const auto speed = ma.column("max_fluid_speed");
  EXPECT_GT(*std::max_element(speed.begin(), speed.end()), 1e-3);
}

}  // namespace

TEST(CoupledRun, RestartedRunMatchesUninterruptedRunPcm) { expect_exact_restart({}, "pcm"); }

TEST(CoupledRun, RestartedRunMatchesUninterruptedRunOcmPredictorCorrector) {
  expect_exact_restart({"coupling.porosity=ocm", "coupling.scheme=predictor_corrector"}, "ocm");
}

TEST(CoupledRun, WritesTheDocumentedOutput) {
  const std::string path = write_case("layout"), dir = scratch("layout");
  const auto summary = sim::run_case(sim::load_case(path, {"time.end=0.06"}), quiet(dir));
  for (const char* f : {"case.toml", "grains.pvd", "contacts.pvd", "boundaries.pvd", "fluid.pvd", "monitors.csv",
                        "checkpoint.bin", "final.png", "log.txt"})
    EXPECT_TRUE(fs::exists(dir + "/" + f)) << f;
  EXPECT_EQ(summary.n_particles, 40u);
  const auto grains = io::read_pvd(dir + "/grains.pvd"), fluid = io::read_pvd(dir + "/fluid.pvd");
  ASSERT_EQ(grains.size(), 4u);  // t = 0, 0.02, 0.04, 0.06
  ASSERT_EQ(fluid.size(), 4u);
  const auto g = io::read_vtp(io::resolve_pvd_file(dir + "/grains.pvd", grains.back()));
  EXPECT_EQ(g.n_points(), 40u);
  for (const char* a : {"velocity", "radius", "fluid_force"}) ASSERT_NE(g.point_data.find(a), nullptr) << a;
  // The fluid force on a falling bead points up (drag against the fall plus buoyancy).
  const auto& force = g.point_data.get("fluid_force").float64;
  double up = 0;
  for (std::size_t i = 0; i < 40; ++i) up += force[3 * i + 1];
  EXPECT_GT(up, 0.0);
  const auto f = io::read_vtu(io::resolve_pvd_file(dir + "/fluid.pvd", fluid.back()));
  for (const char* a : {"velocity", "pressure", "porosity", "solid_flux", "drag_coefficient"})
    ASSERT_NE(f.point_data.find(a), nullptr) << a;
  // The grains show in the fluid's fields: porosity below 1 and a drag coefficient somewhere.
  const auto& eps = f.point_data.get("porosity").float64;
  const auto& gamma = f.point_data.get("drag_coefficient").float64;
  EXPECT_LT(*std::min_element(eps.begin(), eps.end()), 1.0);
  EXPECT_GT(*std::max_element(gamma.begin(), gamma.end()), 0.0);
  // The initial state too (computed before the first step).
  const auto f0 = io::read_vtu(io::resolve_pvd_file(dir + "/fluid.pvd", fluid.front()));
  const auto& eps0 = f0.point_data.get("porosity").float64;
  EXPECT_LT(*std::min_element(eps0.begin(), eps0.end()), 1.0);

  // Monitors: the grain and fluid columns and the coupling counters, one row per step and the
  // initial state. Volume balance: sum_i eps_i V_i + sum_g V_g = |box| to round-off (PCM with every
  // centre in the mesh and no clamp is exact: docs/coupling.md), 1e-12 relative.
  const auto m = io::read_monitor_csv(dir + "/monitors.csv");
  EXPECT_EQ(m.rows.size(), 31u);
  for (const char* c :
       {"kinetic_energy", "n_contacts", "force_box_y", "fluid_iterations", "divergence_norm", "flux_bottom",
        "fluid_force_bottom_y", "fluid_torque_bottom_z", "porosity_clamps", "grains_outside_mesh",
        "outside_drag_validity", "max_implicit_factor", "max_divergence", "volume_error"})
    EXPECT_EQ(m.column(c).size(), 31u) << c;
  const double grain_volume = 40 * std::numbers::pi * 5e-4 * 5e-4;
  for (double v : m.column("grain_volume")) EXPECT_NEAR(v, grain_volume, 1e-15);
  for (double e : m.column("volume_error")) EXPECT_LT(std::abs(e), 1e-12);
  for (double n : m.column("porosity_clamps")) EXPECT_EQ(n, 0.0);
  for (double n : m.column("grains_outside_mesh")) EXPECT_EQ(n, 0.0);

  // The final picture is drawn from the fluid and the grains, and `grainflow render` draws any state.
  const io::RgbaImage final_png = io::read_png(dir + "/final.png");
  EXPECT_GT(final_png.width, 100);
  sim::RenderOptions r;
  r.directory = dir;
  r.step = 1;
  r.field = "porosity";
  r.png = dir + "/porosity_1.png";
  EXPECT_EQ(sim::render_command(r), 0);
  EXPECT_GT(io::read_png(r.png).width, 100);
  // A grain-only field (material) colours the grains without the fluid: a categorical picture with a
  // handful of colours, where the porosity picture has the colour map's many.
  auto colours = [](const io::RgbaImage& im) {
    std::set<std::array<std::uint8_t, 4>> c;
    for (int y = 0; y < im.height; ++y)
      for (int x = 0; x < im.width; ++x) c.insert(im.pixel(x, y));
    return c.size();
  };
  const std::size_t porosity_colours = colours(io::read_png(r.png));
  r.field = "material";
  r.png = dir + "/material_1.png";
  EXPECT_EQ(sim::render_command(r), 0);
  const std::size_t material_colours = colours(io::read_png(r.png));
  std::printf("  colours: porosity picture %zu, material picture %zu\n", porosity_colours, material_colours);
  EXPECT_GT(porosity_colours, 4 * material_colours);
  r.field = "no_such_field";
  EXPECT_NE(error_of([&] { sim::render_command(r); }).find("no_such_field"), std::string::npos);
}

// The warning for grains outside the drag law's validity names the bound the first of them crosses (session 24:
// `grainflow demo` opened with "3186 grains ... are outside the validity range" and no reason). The rain's beads
// start at rest in still water, so at the first step their Reynolds number is 0. Since session 25 that is inside
// Di Felice's range (the creeping flow, where the law has reached its Stokes limit; coupling/drag.hpp, DiFelice):
// the monitors count none, and no warning is written. Thrown at 1 m/s into a liquid of 10^-6 Pa s (Re_s about
// 9 10^5, above Di Felice's 10^4) all 40 are counted, and log.txt names the first one's Re and the range it is not
// in; with Rong's law (fitted for eps <= 0.9) the dilute rain (eps about 0.91-1 at the beads) is outside by its
// porosity, which the line names instead. Since session 26 the first grain is named by its [[grains]] entry
// (sim::grain_name; before "the first: particle 17").
TEST(CoupledRun, DragValidityWarningNamesTheBoundCrossed) {
  {
    const std::string path = write_case("validity-rest"), dir = scratch("validity-rest");
    sim::run_case(sim::load_case(path, {"time.end=0.004"}), quiet(dir));
    const auto m = io::read_monitor_csv(dir + "/monitors.csv");
    ASSERT_GE(m.rows.size(), 2u);
    EXPECT_EQ(m.column("outside_drag_validity")[1], 0.0);
    EXPECT_EQ(slurp(dir + "/log.txt").find("outside the validity range"), std::string::npos);
  }
  auto warning_line = [](const std::string& dir, const std::string& law) {
    const std::string log = slurp(dir + "/log.txt");
    const auto at = log.find("outside the validity range of coupling.drag = \"" + law + "\"");
    if (at == std::string::npos) return "(no warning) " + log;
    return log.substr(log.rfind('\n', at) + 1, log.find('\n', at) - log.rfind('\n', at) - 1);
  };
  {
    std::string text = rain_2d;
    text.replace(text.find("radius = 5e-4\n"), 14, "radius = 5e-4\nvelocity = [0.0, -1.0]\n");
    text.replace(text.find("viscosity = 1e-3\n"), 17, "viscosity = 1e-6\n");
    const std::string path = write_case("validity-thrown", text), dir = scratch("validity-thrown");
    sim::run_case(sim::load_case(path, {"time.end=0.004"}), quiet(dir));
    const auto m = io::read_monitor_csv(dir + "/monitors.csv");
    ASSERT_GE(m.rows.size(), 2u);
    EXPECT_EQ(m.column("outside_drag_validity")[1], 40.0);
    const std::string line = warning_line(dir, "di_felice");
    EXPECT_NE(line.find("40 grains (the first: grains[0], grain "), std::string::npos) << line;  // (session 26)
    EXPECT_NE(line.find(", Reynolds number "), std::string::npos) << line;
    EXPECT_NE(line.find(" not in [0, 10000])"), std::string::npos) << line;
  }
  {
    const std::string path = write_case("validity-rong"), dir = scratch("validity-rong");
    sim::run_case(sim::load_case(path, {"time.end=0.004", "coupling.drag=\"rong\""}), quiet(dir));
    const auto m = io::read_monitor_csv(dir + "/monitors.csv");
    ASSERT_GE(m.rows.size(), 2u);
    EXPECT_EQ(m.column("outside_drag_validity")[1], 40.0);
    const std::string line = warning_line(dir, "rong");
    EXPECT_NE(line.find("40 grains (the first: grains[0], grain "), std::string::npos) << line;  // (session 26)
    EXPECT_NE(line.find(", porosity "), std::string::npos) << line;
    EXPECT_NE(line.find(" not in [0.4, 0.9])"), std::string::npos) << line;
  }
}

// The fluid's factorisation reuse counted in monitors.csv (fluid_factorisations, fluid_linear_iterations,
// fluid_backoff_solves, fluid_backoff_solves_left): a resolved steel disk (d = 6 h, the
// penalisation alone) thrown down at 0.3 m/s (0.6 mm = 0.6 h per step) falls through the box, so the penalised nodes move every step and the kept
// factorisation's GMRES gives up (the case of examples/sedimentation-2d, coarse). Each row is the fluid
// solver's own step report, the sums are the linear solver's totals, and the solver does back off.
// Then the run cut at its checkpoint of t = 0.04 and restarted gives the same columns (all but the
// timings) and checkpoint to the bit.
TEST(CoupledRun, MonitorsCountTheFactorisationReuse) {
  std::string text = rain_2d;
  const std::string beads = text.substr(text.find("[[grains]]"), text.find("[[boundaries]]") - text.find("[[grains]]"));
  text.replace(text.find(beads), beads.size(),
               "[[materials]]\nname = \"steel\"\ndensity = 7800.0\n[[grains]]\ngenerator = \"single\"\n"
               "position = [0.01, 0.028]\nradius = 3e-3\nmaterial = \"steel\"\nvelocity = [0.0, -0.3]\n");
  text.replace(text.find("viscosity = 1e-3\n"), 17, "viscosity = 1e-3\nsymmetric_stress = true\n");
  text.replace(text.find("[coupling]"), 10, "[coupling]\nporosity = \"ocm\"");
  const std::string path = write_case("reuse-monitors", text), dir = scratch("reuse-monitors");
  std::string geo = box_geo;
  geo.replace(0, geo.find(';'), "h = 0.001");  // d = 6 h
  std::ofstream(fs::path(path).parent_path() / "box.geo") << geo;
  std::vector<double> factorisations, linear, backoff, left;
  long total_factorisations = 0, total_backoff = 0, n_backoffs = 0;
  {
    sim::Session session(sim::load_case(path), quiet(dir));
    while (!session.finished()) {
      session.step();
      const fluid::StepReport& r = session.state().fluid_2d->last_report();
      factorisations.push_back(r.n_factorisations);
      linear.push_back(r.n_linear_iterations);
      backoff.push_back(r.n_backoff_solves);
      left.push_back(r.backoff_solves_left);
    }
    const fluid::LinearSolver& ls = session.state().fluid_2d->linear_solver();
    total_factorisations = ls.n_factorisations();
    total_backoff = ls.n_backoff_solves();
    n_backoffs = ls.n_backoffs();
    session.close();
  }
  const auto m = io::read_monitor_csv(dir + "/monitors.csv");
  ASSERT_EQ(m.rows.size(), 61u);
  auto steps = [&](const char* c) {
    const auto v = m.column(c);
    return std::vector<double>(v.begin() + 1, v.end());
  };
  EXPECT_EQ(steps("fluid_factorisations"), factorisations);
  EXPECT_EQ(steps("fluid_linear_iterations"), linear);
  EXPECT_EQ(steps("fluid_backoff_solves"), backoff);
  EXPECT_EQ(steps("fluid_backoff_solves_left"), left);
  double sum_f = 0, sum_b = 0, sum_l = 0;
  for (std::size_t n = 0; n < factorisations.size(); ++n) sum_f += factorisations[n], sum_b += backoff[n], sum_l += linear[n];
  EXPECT_EQ(sum_f, double(total_factorisations));
  EXPECT_EQ(sum_b, double(total_backoff));
  std::printf("[coupled reuse monitors] 60 steps: %g factorisations, %g linear iterations, %ld back-offs, %g back-off "
              "solves\n",
              sum_f, sum_l, n_backoffs, sum_b);
  EXPECT_GE(n_backoffs, 1) << "the moving penalisation should make the fluid solver back off";
  EXPECT_GT(*std::max_element(left.begin(), left.end()), 0.0);

  const std::string a = scratch("reuse-monitors-straight"), b = scratch("reuse-monitors-restarted");
  sim::run_case(sim::load_case(path), quiet(a));
  sim::run_case(sim::load_case(path, {"time.end=0.04"}), quiet(b));
  sim::restart_run(b, {"time.end=0.12"}, quiet(b));
  expect_same_bytes(a + "/checkpoint.bin", b + "/checkpoint.bin");
  const auto ma = io::read_monitor_csv(a + "/monitors.csv"), mb = io::read_monitor_csv(b + "/monitors.csv");
  ASSERT_EQ(mb.rows.size(), 61u);
  for (const auto& col : ma.columns)
    if (col.find("time") == std::string::npos || col == "time") {
      EXPECT_EQ(ma.column(col), mb.column(col)) << col;
    }
}

// The solid fraction above coupling.max_solid_fraction is clamped and counted, not an error.
TEST(CoupledRun, PorosityClampsAreCounted) {
  const std::string path = write_case("clamps"), dir = scratch("clamps");
  sim::run_case(sim::load_case(path, {"time.end=0.01", "coupling.max_solid_fraction=0.01"}), quiet(dir));
  const auto m = io::read_monitor_csv(dir + "/monitors.csv");
  const auto clamps = m.column("porosity_clamps"), largest = m.column("max_solid_fraction");
  ASSERT_EQ(clamps.size(), 6u);
  for (std::size_t i = 1; i < clamps.size(); ++i) {
    EXPECT_GT(clamps[i], 0.0) << "row " << i;
    EXPECT_GT(largest[i], 0.01) << "row " << i;
  }
}

TEST(CoupledRun, BadInputNamesWhatAndWhere) {
  const std::string path = write_case("bad");
  auto check = [&](const std::vector<std::string>& overrides) {
    return error_of([&] { sim::check_case(sim::load_case(path, overrides)); });
  };
  // A drag law that does not exist: the known ones, and the nearest.
  const std::string drag = check({"coupling.drag=difelice"});
  EXPECT_NE(drag.find("coupling.drag"), std::string::npos) << drag;
  EXPECT_NE(drag.find("did you mean \"di_felice\""), std::string::npos) << drag;
  EXPECT_NE(drag.find("schiller_naumann"), std::string::npos) << drag;
  // A grain outside the fluid mesh: which grain, where, and which keys.
  const std::string outside = check({"grains[0].generator=single", "grains[0].position=[0.01, 0.05]"});
  EXPECT_NE(outside.find("outside"), std::string::npos) << outside;
  EXPECT_NE(outside.find("fluid.mesh"), std::string::npos) << outside;
  // A grain larger than the domain (the grains' box moved out of its way: inside the fluid's box it would
  // start inside a wall, refused first).
  const std::string large =
      check({"grains[0].generator=single", "grains[0].position=[0.01, 0.02]", "grains[0].radius=0.015",
             "boundaries[0].min=[-0.01, -0.01]", "boundaries[0].max=[0.03, 0.05]"});
  EXPECT_NE(large.find("larger than the fluid domain"), std::string::npos) << large;
  // named by its [[grains]] entry (session 26; before "keys grains, fluid.mesh" only)
  EXPECT_NE(large.find(": grains[0], grain 0 (body 0) (keys grains, fluid.mesh): grain 0 (radius"), std::string::npos)
      << large;
  // The fluid's own porosity, drag or steady mode make no sense with grains.
  EXPECT_NE(check({"fluid.steady=true"}).find("fluid.steady"), std::string::npos);
  EXPECT_NE(check({"fluid.porosity=0.5"}).find("fluid.porosity"), std::string::npos);
  EXPECT_NE(check({"fluid.drag=3"}).find("fluid.drag"), std::string::npos);
  // A sound case checks.
  EXPECT_NE(sim::check_case(sim::load_case(path)).find("40 disks in a fluid"), std::string::npos);
}

// A fluid step that cannot succeed (rho / dt = 1e300 / 1e-30 overflows in the mass matrix) ends the
// run with a DivergenceError saying where, and what was written before it stays readable.
TEST(CoupledRun, DivergenceKeepsTheOutput) {
  const std::string path = write_case("diverge"), dir = scratch("diverge");
  try {
    sim::run_case(sim::load_case(path, {"fluid.density=1e300", "time.dt=1e-30", "time.end=1e-29"}), quiet(dir));
    FAIL() << "no DivergenceError";
  } catch (const DivergenceError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("diverged in step 1"), std::string::npos) << m;
    EXPECT_NE(m.find(dir), std::string::npos) << m;
  }
  EXPECT_EQ(io::read_pvd(dir + "/grains.pvd").size(), 1u);
  EXPECT_EQ(io::read_pvd(dir + "/fluid.pvd").size(), 1u);
  EXPECT_EQ(io::read_monitor_csv(dir + "/monitors.csv").rows.size(), 1u);
}

// 3D: spheres falling in a cube of viscous liquid (OCM: sphere-tetrahedron overlaps), cut and restarted
// bit for bit, the volume balance kept (OCM is exact for spheres inside the mesh: 1e-12), and the 3D
// picture of the grains.
TEST(CoupledRun, RestartedRunMatchesUninterruptedRun3D) {
  const char* cube = R"(dim = 3
title = "spheres in a cube"
[time]
dt = 0.01
end = 0.1
[output]
interval = 0.05
checkpoint_interval = 0.05
[[grains]]
generator = "random"
min = [0.3, 0.3, 0.5]
max = [0.7, 0.7, 0.9]
count = 12
radius = 0.04
[[boundaries]]
name = "cup"
shape = "box"
min = [0.0, 0.0, 0.0]
max = [1.0, 1.0, 1.0]
open_top = false
[fluid]
mesh = "cube.geo"
density = 1000.0
viscosity = 1.0
[coupling]
drag = "schiller_naumann"
porosity = "ocm"
)";
  const std::string path = write_cube_case("cube-case", cube, "0.25"), a = scratch("cube-straight"),
                    b = scratch("cube-restarted");
  run_straight_and_restarted(path, a, b, "0.05", "0.1");
  expect_same_bytes(a + "/checkpoint.bin", b + "/checkpoint.bin");
  const auto m = io::read_monitor_csv(a + "/monitors.csv");
  ASSERT_EQ(m.rows.size(), 11u);
  for (double e : m.column("volume_error")) EXPECT_LT(std::abs(e), 1e-12);
  const auto ke = m.column("kinetic_energy");
  EXPECT_GT(ke.back(), 0.0);
  EXPECT_GT(io::read_png(a + "/final.png").width, 100);
}

// A coupled restart's --set of a key the checkpoint holds (grains, gravity: in the grain state, the
// fluid mesh) is an error naming it, and the output directory stays as it was; gravity written out
// for its default is accepted (the restart then continues bit for bit, as a plain one; the cut is
// at a checkpoint of the straight run: a checkpoint refreshes the fluid factorisation).
TEST(CoupledRun, RestartRefusesAChangeOfWhatTheCheckpointHolds) {
  const std::string path = write_case("held");
  const std::string a = scratch("held-straight"), b = scratch("held-restarted");
  sim::run_case(sim::load_case(path, {"time.end=0.04", "output.checkpoint_interval=0.02"}), quiet(a));
  sim::run_case(sim::load_case(path, {"time.end=0.02", "output.checkpoint_interval=0.02"}), quiet(b));
  auto bytes = [&] {
    std::map<std::string, std::string> files;
    for (const auto& e : fs::directory_iterator(b)) files[e.path().filename().string()] = slurp(e.path().string());
    return files;
  };
  const auto before = bytes();
  for (const std::string set :
       {"grains[0].count=30", "gravity=[0.0, -5.0]", "fluid.mesh_size_factor=0.5", "boundaries[0].open_top=true"}) {
    const std::string key = set.substr(0, set.find('='));
    const std::string e = error_of([&] { sim::restart_run(b, {"time.end=0.04", set}, quiet(b)); });
    EXPECT_NE(e.find("--set " + key + ": key " + key + " is held by the checkpoint: a restart cannot change it"),
              std::string::npos)
        << set << ": " << e;
    EXPECT_TRUE(bytes() == before) << "the refused restart with " << set << " wrote to " << b;
  }
  sim::restart_run(b, {"time.end=0.04", "gravity=[0.0, -9.81]"}, quiet(b));
  expect_same_bytes(a + "/checkpoint.bin", b + "/checkpoint.bin");
}

// A motion_start inside a coupled step (t = 3 ms in the step from 2 to 4 ms): the wall rests before it
// and moves from it on, exactly, under both schemes. The predictor-corrector steps the grains twice
// from a snapshot of the step's start; that snapshot must keep the start still to come (a checkpoint
// refuses it, and one loaded as begun would move the wall from 2 ms). Exact reference: a translation
// at V from t0 is at x0 + V (t - t0) (sub-step sums: 1e-15 m here, 1e-12 m allowed); the wall stays
// clear of the grains, which start above y = 0.02 m.
TEST(CoupledRun, MotionStartInsideAStepIsExactUnderBothSchemes) {
  std::string text = rain_2d;
  text.replace(text.find("[fluid]"), 7,
               "[[boundaries]]\nname = \"gate\"\nshape = \"polyline\"\npoints = [0.005, 0.005, 0.006, 0.005]\n"
               "velocity = [0.0, 0.1]\nmotion_start = 0.003\n[fluid]");
  const std::string path = write_case("motion-start-pc", text);
  const double t0 = 0.003, speed = 0.1, y0 = 0.005;
  for (const char* scheme : {"staggered", "predictor_corrector"}) {
    SCOPED_TRACE(scheme);
    const std::string dir = scratch(std::string("motion-start-") + scheme);
    sim::Session session(sim::load_case(path, {std::string("coupling.scheme=") + scheme, "time.end=0.008"}),
                         quiet(dir));
    const grains::Boundaries<2>& walls = session.state().grains_2d->boundaries;
    const int gate = walls.tag("gate");
    auto gate_y = [&] {
      double y = 0.0;
      int n = 0;
      for (std::size_t i = 0; i < walls.n_points(); ++i)
        if (walls.point_tag[i] == gate) y += walls.points[i].y(), ++n;
      EXPECT_EQ(n, 2);
      return y / n;
    };
    int steps = 0;
    while (!session.finished()) {
      session.step();
      ++steps;
      const double t = session.time();
      EXPECT_NEAR(gate_y(), y0 + speed * std::max(t - t0, 0.0), 1e-12) << "t = " << t;
    }
    EXPECT_EQ(steps, 4);
    session.close();
    // Once begun, the motion is in the checkpoint like any other (written at the run's end).
    EXPECT_TRUE(fs::exists(dir + "/checkpoint.bin"));
  }
}

// Fixed grain sets in a coupled run (docs/grains.md, "Fixed and kinematic grains"): a bed of fixed beads
// (a lattice row, tag "bed") on the floor under the falling beads. The bed counts in the porosity (the
// fluid's porosity at the floor is below 1 at t = 0, before any free bead is near it), it does not move
// by the drag or the contacts (every output has it at its place, bit for bit), the monitors have its
// force_bed_* columns after the boundaries', and the run restarts bit for bit.
TEST(CoupledRun, FixedBedCountsInThePorosityStaysAndRestartsExactly) {
  const std::string text = std::string(rain_2d) + R"(
[[grains]]
generator = "lattice"
min = [0.0005, 0.0001]
max = [0.0195, 0.0012]
radius = 5e-4
fixed = true
tag = "bed"
)";
  const std::string path = write_case("fixed-bed", text);
  const std::string a = scratch("fixed-bed-straight"), b = scratch("fixed-bed-restarted");
  sim::run_case(sim::load_case(path, {"time.end=0.08"}), quiet(a));
  sim::run_case(sim::load_case(path, {"time.end=0.04"}), quiet(b));
  sim::restart_run(b, {"time.end=0.08"}, quiet(b));
  expect_same_bytes(a + "/checkpoint.bin", b + "/checkpoint.bin");
  const auto m = io::read_monitor_csv(a + "/monitors.csv");
  for (const char* c : {"force_bed_x", "force_bed_y", "torque_bed_z", "force_box_y", "fluid_force_bottom_y"}) {
    EXPECT_EQ(m.column(c).size(), 41u) << c;
  }
  const auto ke = m.column("kinetic_energy");
  EXPECT_GT(ke.back(), 0.0) << "the free beads fall";
  // the bed in the porosity at t = 0: the floor's nodes (y = 0) below 1
  const auto fluid = io::read_pvd(a + "/fluid.pvd");
  const auto f0 = io::read_vtu(io::resolve_pvd_file(a + "/fluid.pvd", fluid.front()));
  const auto& eps = f0.point_data.get("porosity").float64;
  // (the free beads start above y = 0.02, beyond the reach of the floor nodes' elements, h = 4 mm)
  double floor_min = 1.0;
  for (std::size_t i = 0; i < f0.points.size(); ++i) {
    if (f0.points[i].y() < 1e-9) floor_min = std::min(floor_min, eps[i]);
  }
  EXPECT_LT(floor_min, 0.99) << "the fixed bed is solid for the fluid";
  // the bed's beads at their place in every output, the free ones moved
  const auto grains = io::read_pvd(a + "/grains.pvd");
  const auto g0 = io::read_vtp(io::resolve_pvd_file(a + "/grains.pvd", grains.front()));
  const auto& fixed = io::select_field(g0.point_data, "fixed");
  int n_fixed = 0;
  for (double f : fixed) n_fixed += f != 0;
  EXPECT_EQ(n_fixed, 18);  // 18 lattice sites of 1.01 mm in [0.5, 19.5] mm
  for (const auto& e : grains) {
    const auto g = io::read_vtp(io::resolve_pvd_file(a + "/grains.pvd", e));
    ASSERT_EQ(g.points.size(), g0.points.size());
    for (std::size_t p = 0; p < g.points.size(); ++p) {
      if (fixed[p] != 0) {
        EXPECT_EQ(g.points[p], g0.points[p]) << "fixed bead " << p << " at t = " << e.time;
      }
    }
  }
}

// The fluid's force on fixed sets in monitors.csv (coupling::CoupledStepper::fixed_fluid_force;
// docs/coupling.md, "The fluid's force on fixed sets"): the fixed bed of the test above (tag "bed") and
// one fixed bead towed across the box at 10 cm/s (tag "probe"). Columns fluid_force_<tag>_x, _y and
// fluid_torque_<tag>_z after the fluid boundaries' fluid_force_<name>_*; zero in the row of t = 0 (no step
// yet, as the contacts' force_<tag>_*). A run cut at 0.04 s and restarted to 0.08 s gives the same bytes
// in checkpoint.bin and every row of the new columns bit for bit (the force is recomputed every step from
// the state: nothing new in the checkpoint). Physics, loosely (the verification is
// tests/coupling/test_fixed_sets.cpp): in the first step the beads above are still far and the water at
// rest in its hydrostatic pressure, so the bed's fluid force is Archimedes' 18 pi r^2 rho_f g upward
// (the P1 pressure holds the hydrostatic field exactly; but the beads start to fall in that step, their drag
// handing part of their weight to the pressure, and the probe towed 1 cm above the bed pushes the water
// (rho V^2 / 2 = 5 Pa): 1e-3 relative, measured 3.3e-4, 2.5e-5 with the probe towed at 1 cm/s), and the towed
// probe's drag opposes its motion in every step (the free beads falling past it stir the water at a few
// cm/s: checked at a tow speed of 10 cm/s).
TEST(CoupledRun, FixedSetsFluidForceIsReportedAndRestartsExactly) {
  const std::string text = std::string(rain_2d) + R"(
[[grains]]
generator = "lattice"
min = [0.0005, 0.0001]
max = [0.0195, 0.0012]
radius = 5e-4
fixed = true
tag = "bed"
[[grains]]
generator = "single"
position = [0.004, 0.012]
radius = 5e-4
fixed = true
velocity = [0.1, 0.0]
tag = "probe"
)";
  const auto [ma, mb] = straight_and_restarted_to_008(write_case("fixed-fluid-force", text), "fixed-fluid-force");
  ASSERT_EQ(ma.rows.size(), 41u);
  ASSERT_EQ(mb.rows.size(), 41u);
  const std::vector<std::string> columns = {"fluid_force_bed_x",   "fluid_force_bed_y",   "fluid_torque_bed_z",
                                            "fluid_force_probe_x", "fluid_force_probe_y", "fluid_torque_probe_z"};
  for (const auto& c : columns) {
    EXPECT_EQ(ma.column(c), mb.column(c)) << c;
    EXPECT_EQ(ma.column(c).front(), 0.0) << c << " at t = 0";
  }
  // after the fluid boundaries' columns, in the order of the sets
  const auto at = [&](const std::string& c) {
    return std::find(ma.columns.begin(), ma.columns.end(), c) - ma.columns.begin();
  };
  EXPECT_LT(at("fluid_force_walls_y"), at("fluid_force_bed_x"));
  EXPECT_EQ(at("fluid_force_bed_x") + 3, at("fluid_force_probe_x"));
  const double r = 5e-4, rho = 1000.0, mu = 1e-3, g = 9.81, V = 0.1;
  const double archimedes = 18 * std::numbers::pi * r * r * rho * g;
  const double bed_first = ma.column("fluid_force_bed_y")[1];
  std::printf("[coupled fixed sets] bed's fluid force in step 1 / Archimedes = %.8f; probe's drag / law at V:",
              bed_first / archimedes);
  EXPECT_NEAR(bed_first / archimedes, 1.0, 1e-3);
  // Di Felice's drag (the case's coupling.drag) at the tow speed in clear water, per unit depth in 2D
  // (beta_p times 1.5 / d, coupled_stepper.hpp), printed for scale: the probe's own volume in the porosity
  // (eps^(1 - chi) at its nodes) and its pressure-gradient force move it from there.
  const double law =
      coupling::exchange_coefficient(coupling::DragLaw::di_felice, 2 * r, 1.0, V, rho, mu) * 1.5 / (2 * r) * V;
  const auto probe = ma.column("fluid_force_probe_x");
  for (std::size_t k = 1; k < probe.size(); ++k) {
    if (k % 10 == 0) std::printf(" %.3f", -probe[k] / law);
    EXPECT_LT(probe[k], 0.0) << "row " << k << ": the towed probe's drag opposes its motion";
  }
  std::printf("\n");
}

// A fixed set with free axes in a coupled case ([[grains]] free, load; docs/coupling.md, "Free sets in a
// fluid"): a porous piston of 19 glued beads (free = ["y"], load 0) under the rain of beads in the water
// box sinks (its velocity_piston_y negative from the first step on: its buoyant weight drives it, the
// water's drag opposes it, fluid_force_piston_y > 0), and the run restarts bit for bit through the
// driver (0.04 s -> 0.08 s against the straight run: checkpoint byte for byte, its monitors' columns
// equal).
TEST(CoupledRun, FreeFixedSetInAFluidSinksAndRestartsExactly) {
  const std::string text = std::string(rain_2d) + R"(
[[grains]]
generator = "lattice"
min = [0.0, 0.012]
max = [0.02, 0.0131]
radius = 5e-4
fixed = true
free = ["y"]
tag = "piston"
)";
  const auto [ma, mb] = straight_and_restarted_to_008(write_case("free-fixed-set", text), "free-fixed-set");
  ASSERT_EQ(ma.rows.size(), 41u);
  ASSERT_EQ(mb.rows.size(), 41u);
  for (const std::string c : {"velocity_piston_y", "position_piston_y", "fluid_force_piston_y", "force_piston_y"})
    EXPECT_EQ(ma.column(c), mb.column(c)) << c;
  const auto v = ma.column("velocity_piston_y"), f = ma.column("fluid_force_piston_y");
  for (std::size_t k = 1; k < v.size(); ++k) {
    EXPECT_LT(v[k], 0.0) << "row " << k;
    EXPECT_GT(f[k], 0.0) << "row " << k;
  }
  std::printf("[coupled free set] piston velocity at 0.08 s %.4e m/s, fluid force %.4e N/m\n", v.back(), f.back());
}

// A free set's grains must be unresolved (hold_driven_sets): a piston of three beads 6 mm wide in the
// box's mesh of h = 4 mm (d / h = 1.5-1.7, the overlap porosity) is refused at the first step with an
// error that names the [[grains]] entry and its tag as written in the case, the d / h, and what to do.
TEST(CoupledRun, ResolvedGrainsInAFreeSetAreRefusedNamingTheirEntry) {
  const std::string text = std::string(rain_2d) + R"(
[[grains]]
generator = "lattice"
min = [0.0, 0.012]
max = [0.02, 0.0181]
radius = 3e-3
fixed = true
free = ["y"]
tag = "piston"
)";
  const std::string path = write_case("free-fixed-set-resolved", text);
  const std::string what = error_of([&] {
    sim::run_case(sim::load_case(path, {"coupling.porosity=\"ocm\""}), quiet(scratch("free-fixed-set-resolved")));
  });
  for (const char* part : {"grains[1] (tag \"piston\")", "wider than the fluid's elements", "d / h = 1.",
                           "elements at least as wide as its grains", "leave out its `free`"}) {
    EXPECT_NE(what.find(part), std::string::npos) << part << " not in: " << what;
  }
}

// A fixed set both free along x and y and freely rotating in a coupled case, a free wheel in the water
// (docs/coupling.md, "Free sets in a fluid"): a porous vane of glued beads (one lattice row, 1.2 cm) among the
// rain of beads; beads from the rain land on it and the water drags it, its translation and rotation coupled
// through the drag and solved together. It sinks (velocity_vane_y < 0 from the first step on, the water
// opposing: fluid_force_vane_y > 0) and turns (angle_vane not 0 at 0.08 s), and the run restarts bit for bit
// through the driver (0.04 s -> 0.08 s against the straight run: checkpoint byte for byte, its monitors'
// columns equal).
TEST(CoupledRun, FreeWheelInAFluidSinksTurnsAndRestartsExactly) {
  const std::string text = std::string(rain_2d) + R"(
[[grains]]
generator = "lattice"
min = [0.004, 0.012]
max = [0.016, 0.0131]
radius = 5e-4
fixed = true
free_rotation = true
free = ["x", "y"]
tag = "vane"
)";
  const auto [ma, mb] = straight_and_restarted_to_008(write_case("free-wheel", text), "free-wheel");
  ASSERT_EQ(ma.rows.size(), 41u);
  ASSERT_EQ(mb.rows.size(), 41u);
  for (const std::string c : {"angle_vane", "angular_velocity_vane", "velocity_vane_x", "velocity_vane_y",
                              "position_vane_y", "fluid_force_vane_y", "fluid_torque_vane_z", "torque_vane_z"}) {
    EXPECT_EQ(ma.column(c), mb.column(c)) << c;
  }
  const auto v = ma.column("velocity_vane_y"), f = ma.column("fluid_force_vane_y"), a = ma.column("angle_vane");
  for (std::size_t k = 1; k < v.size(); ++k) {
    EXPECT_LT(v[k], 0.0) << "row " << k;
    EXPECT_GT(f[k], 0.0) << "row " << k;
  }
  EXPECT_NE(a.back(), 0.0);
  std::printf("[coupled free wheel] vane at 0.08 s: velocity (%.4e, %.4e) m/s, angle %.4e rad, angular velocity "
              "%.4e rad/s, fluid torque %.4e N m/m\n",
              ma.column("velocity_vane_x").back(), v.back(), a.back(), ma.column("angular_velocity_vane").back(),
              ma.column("fluid_torque_vane_z").back());
}

// A freely rotating fixed set in a coupled case (docs/coupling.md, "Free sets in a fluid"): a porous vane
// of glued beads hinged at its left end (pivot) under the rain of beads in the water box turns down
// under its buoyant weight's moment (angular_velocity_vane negative from the first step on), the water's
// torque about the pivot opposing it (fluid_torque_vane_z > 0 once it moves), and the run restarts bit
// for bit through the driver mid-rotation (0.04 s -> 0.08 s against the straight run: checkpoint byte for
// byte, its monitors' columns equal).
TEST(CoupledRun, FreelyRotatingFixedSetInAFluidTurnsAndRestartsExactly) {
  const std::string text = std::string(rain_2d) + R"(
[[grains]]
generator = "lattice"
min = [0.004, 0.012]
max = [0.016, 0.0131]
radius = 5e-4
fixed = true
free_rotation = true
pivot = [0.0035, 0.0125]
tag = "vane"
)";
  const auto [ma, mb] = straight_and_restarted_to_008(write_case("rotating-fixed-set", text), "rotating-fixed-set");
  ASSERT_EQ(ma.rows.size(), 41u);
  ASSERT_EQ(mb.rows.size(), 41u);
  for (const std::string c : {"angle_vane", "angular_velocity_vane", "fluid_torque_vane_z", "torque_vane_z"}) {
    EXPECT_EQ(ma.column(c), mb.column(c)) << c;
  }
  const auto w = ma.column("angular_velocity_vane"), t = ma.column("fluid_torque_vane_z");
  for (std::size_t k = 1; k < w.size(); ++k) {
    EXPECT_LT(w[k], 0.0) << "row " << k;
    EXPECT_GT(t[k], 0.0) << "row " << k;
  }
  std::printf("[coupled rotating set] vane angle at 0.08 s %.4e rad, angular velocity %.4e rad/s, fluid torque "
              "%.4e N m/m\n",
              ma.column("angle_vane").back(), w.back(), t.back());
}

namespace {

// drag_linearisation = `name` (newton or auto, coupled_stepper.hpp "Drag linearisation"): the rain of beads and a
// light hinged vane (its set's Picard step rings) cut at 0.04 s restart bit for bit; the vane's `differs` column is
// not picard's (the linearisation acts on it).
void expect_light_vane_restarts_exactly(const std::string& name, const std::string& differs,
                                        const std::string& scheme = "staggered") {
  const std::string tag = scheme == "staggered" ? name : name + "-" + scheme;
  expect_exact_restart({"coupling.drag_linearisation=" + name, "coupling.scheme=" + scheme}, tag);
  const std::string text = std::string(rain_2d) + "drag_linearisation = \"" + name + "\"\nscheme = \"" + scheme +
                           "\"\n" + R"([[materials]]
name = "light"
density = 50.0
[[grains]]
generator = "lattice"
min = [0.004, 0.012]
max = [0.018, 0.0131]
radius = 5e-4
material = "light"
fixed = true
free_rotation = true
pivot = [0.0035, 0.0125]
tag = "vane"
)";
  const auto [ma, mb] = straight_and_restarted_to_008(write_case(tag + "-vane", text), tag + "-vane");
  ASSERT_EQ(ma.rows.size(), 41u);
  for (const std::string c : {"angle_vane", "angular_velocity_vane", "fluid_torque_vane_z", "kinetic_energy"}) {
    EXPECT_EQ(ma.column(c), mb.column(c)) << c;
  }
  EXPECT_NE(ma.column("angle_vane").back(), 0.0);  // the vane turns
  const std::string picard = scratch(tag + "-vane-picard");
  sim::run_case(
      sim::load_case(write_case(tag + "-vane-picard", text), {"time.end=0.08", "coupling.drag_linearisation=picard"}),
      quiet(picard));
  EXPECT_NE(io::read_monitor_csv(picard + "/monitors.csv").column(differs), ma.column(differs));
  std::printf("[coupled %s] vane angle at 0.08 s %.6e rad (picard %.6e)\n", tag.c_str(),
              ma.column("angle_vane").back(),
              io::read_monitor_csv(picard + "/monitors.csv").column("angle_vane").back());
}

}  // namespace

// coupling.drag_linearisation = "newton" (coupled_stepper.hpp, "Drag linearisation"): k is recomputed from the
// state every step, so the checkpoint holds nothing new and a run cut at 0.04 s restarts bit for bit (the rain of
// beads, and a light hinged vane of 14 beads at rho_s = 50 kg/m^3, whose set takes the tangent too); the key does
// act (the straight run's kinetic energy differs from Picard's).
TEST(CoupledRun, NewtonDragLinearisationRestartsExactly) {
  expect_light_vane_restarts_exactly("newton", "kinetic_energy");
}

// auto: the choice per body and set is made from the step's start state (k, beta, the masses, dt), so the checkpoint
// holds nothing new; the vane takes the tangent, so its path differs from picard's.
TEST(CoupledRun, AutomaticDragLinearisationRestartsExactly) {
  expect_light_vane_restarts_exactly("auto", "angle_vane");
}

// newton with the predictor-corrector (session 24; docs/coupling.md "Newton in the predictor-corrector"): both of its
// drag steps take the tangent from the state (the predictor's start, the corrector's mid-step slip), so the checkpoint
// holds nothing new and the rain and the light vane restart bit for bit; the vane's path is not picard's. Fails
// without the change (newton refused with the predictor-corrector).
TEST(CoupledRun, NewtonDragLinearisationRestartsExactlyWithThePredictorCorrector) {
  expect_light_vane_restarts_exactly("newton", "kinetic_energy", "predictor_corrector");
}

// A fixed set's tag that is also a fluid boundary's name would give two fluid_force_<name>_* columns of
// one name in monitors.csv: refused at load, naming the key.
TEST(CoupledRun, FixedSetTaggedAsAFluidBoundaryIsRefused) {
  const std::string text = std::string(rain_2d) + R"(
[[grains]]
generator = "single"
position = [0.01, 0.01]
radius = 5e-4
fixed = true
tag = "bottom"
)";
  const std::string path = write_case("fixed-tag-fluid-boundary", text);
  const std::string e = error_of([&] { sim::load_case(path); });
  EXPECT_NE(e.find("grains[1].tag"), std::string::npos) << e;
  EXPECT_NE(e.find("fluid boundary's name"), std::string::npos) << e;
}
