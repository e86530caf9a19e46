// Refusals thrown during a run name the grain as the initial ones do (session 26; docs/grains.md, "Periodic
// boxes", docs/coupling.md, "Free sets in a fluid"): a grains::GrainError from a step, the grains' or the
// coupling's, reaches the user through sim::run_refusal, a grains::GrainDivergenceError through
// sim::run_divergence, with the [[grains]] entry, the grain, its body and a CSV grain's file:line, the step and
// time, what happened and what to do; the run ends with the error, and the output written before it stays
// readable. Before, the where was "grain 2", "grains" or the coupling's stage alone ("fixed set with free axes
// in a fluid"), and a coupled run called the grains' divergence the fluid's.
#include <gtest/gtest.h>

#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "case_text.hpp"
#include "grainflow/core/error.hpp"
#include "grainflow/core/log.hpp"
#include "grainflow/grains/grain_system.hpp"
#include "grainflow/io/monitors.hpp"
#include "grainflow/io/vtk_read.hpp"
#include "grainflow/sim/build.hpp"
#include "grainflow/sim/case.hpp"
#include "grainflow/sim/session.hpp"
#include "grainflow/sim/simulation.hpp"
#include "run_test_support.hpp"

using namespace grainflow;

namespace {

using test_support::error_of;
using test_support::expect_parts;
using test_support::quiet;
using test_support::scratch;

// A 2 x 4 cm box of water (mesh h = 4 mm) with two beads falling in it
constexpr const char* box_geo = R"(h = 0.004;
Point(1) = {0, 0, 0, h}; Point(2) = {0.02, 0, 0, h}; Point(3) = {0.02, 0.04, 0, h}; Point(4) = {0, 0.04, 0, h};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Physical Curve("bottom") = {1};
Physical Curve("walls") = {2, 3, 4};
Physical Surface("fluid") = {1};
)";

constexpr const char* water_box = R"(dim = 2
[time]
dt = 2e-3
end = 0.01
[output]
interval = 0.002
[[grains]]
generator = "single"
position = [0.005, 0.03]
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
porosity = "ocm"
)";

// The message of the DivergenceError that ends the run of case_file (output in dir); a failure if none does.
std::string divergence_of_run(const std::string& case_file, const std::string& dir) {
  try {
    sim::run_case(sim::load_case(case_file), quiet(dir));
    ADD_FAILURE() << "the run did not diverge";
  } catch (const DivergenceError& d) {
    return d.what();
  } catch (const std::exception& other) {
    ADD_FAILURE() << "not a DivergenceError: " << other.what();
  }
  return {};
}

// The same with --set overrides.
std::string divergence_of_run_with(const std::string& case_file, const std::vector<std::string>& sets,
                                   const std::string& dir) {
  try {
    sim::run_case(sim::load_case(case_file, sets), quiet(dir));
    ADD_FAILURE() << "the run did not diverge";
  } catch (const DivergenceError& d) {
    return d.what();
  } catch (const std::exception& other) {
    ADD_FAILURE() << "not a DivergenceError: " << other.what();
  }
  return {};
}

// The message of the DivergenceError that ends a restarted run, its output folder written as `as_dir` (an
// uninterrupted run's, to compare the texts): case_file run to time.end = end in dir, then restarted to
// time.end = restart_end (`remove`: a file removed before the restart); a failure if it does not diverge.
std::string restarted_divergence(const std::string& case_file, const std::string& dir, const std::string& as_dir,
                                 const std::string& end, const std::string& restart_end,
                                 const std::string& remove = "") {
  sim::run_case(sim::load_case(case_file, {"time.end=" + end}), quiet(dir));
  if (!remove.empty()) std::filesystem::remove(remove);
  const std::string case_before = test_support::slurp(dir + "/case.toml");
  try {
    sim::restart_run(dir, {"time.end=" + restart_end}, quiet(dir));
    ADD_FAILURE() << "the restarted run did not diverge";
  } catch (const DivergenceError& d) {
    // diverged before its first checkpoint: case.toml is still the checkpoint's case (without the --set)
    EXPECT_EQ(test_support::slurp(dir + "/case.toml"), case_before);
    std::string text = d.what();
    for (std::size_t at = text.find(dir); at != std::string::npos; at = text.find(dir, at + as_dir.size()))
      text.replace(at, dir.size(), as_dir);
    return text;
  } catch (const std::exception& other) {
    ADD_FAILURE() << "not a DivergenceError: " << other.what();
  }
  return {};
}

// A divergence's text up to the new run its hint names (the run loop's "; a smaller time.dt needs a new run" and,
// with a checkpoint, "; the checkpoint holds time.dt ..." before it).
std::string without_new_run(const std::string& text) {
  for (const char* from : {"; the checkpoint holds time.dt", "; a smaller time.dt needs a new run"}) {
    const std::size_t at = text.find(from);
    if (at != std::string::npos) return text.substr(0, at);
  }
  ADD_FAILURE() << "no new run named in: " << text;
  return text;
}

// What the restart hint adds when the refusal comes before the restarted run's first checkpoint and its --set
// changed the case: case.toml (in dir) is still the last checkpoint's case.
std::string unsaved_set_note(const std::string& dir) {
  return " with the case it was written with (" + dir +
         "/case.toml: this restart's --set is saved with its first checkpoint, and it wrote none)";
}

}  // namespace

// A free set's grains must be unresolved (the coupling's hold_driven_sets, at the first step): a piston of
// three beads 6 mm wide, from a CSV file (a comment and a blank line before its rows), in the mesh of h = 4 mm.
// The refusal names the piston's entry, grains[1], and its first resolved grain with its row, pistons.csv:4,
// in step 1; the run ends with the error, whose hint says where the output is; monitors.csv (the row of t = 0)
// and the .pvd series written before it are readable. Without the change the where is the coupling's stage
// ("fixed set with free axes in a fluid: ...") and no row.
TEST(RunRefusals, ResolvedGrainOfAFreeSetInAFluidIsNamedByItsEntryAndRow) {
  const std::string folder = scratch("run-refusal-free-set"), dir = scratch("run-refusal-free-set-out");
  std::filesystem::create_directories(folder);
  std::ofstream(folder + "/box.geo") << box_geo;
  std::ofstream(folder + "/pistons.csv") << "# a piston of three beads\nx,y,radius\n\n0.004,0.015,3e-3\n"
                                            "0.010,0.015,3e-3\n0.016,0.015,3e-3\n";
  std::ofstream(folder + "/case.toml") << std::string(water_box) +
                                              "[[grains]]\ngenerator = \"csv\"\nfile = \"pistons.csv\"\n"
                                              "fixed = true\nfree = [\"y\"]\ntag = \"piston\"\n";
  const std::string e = error_of([&] { sim::run_case(sim::load_case(folder + "/case.toml"), quiet(dir)); });
  expect_parts(e, {"case.toml: grains[1], grain 1 (body 1, pistons.csv:4): in step 1 (t = 0 s to 0.002 s): ",
                   "grains[1] (tag \"piston\"), a fixed set with free axes, has grains wider than the fluid's elements",
                   "at its grain 1 (the first)", "elements at least as wide as its grains",
                   "the output written so far is in " + dir});
  EXPECT_EQ(io::read_monitor_csv(dir + "/monitors.csv").rows.size(), 1u);
  EXPECT_EQ(io::read_pvd(dir + "/grains.pvd").size(), 1u);
  EXPECT_EQ(io::read_pvd(dir + "/fluid.pvd").size(), 1u);
}

// A grain meeting a wall through two periodic images at once (the narrow phase's refusal, contact_setup.cpp):
// a case's CSV grain on a ramp as long as the period, at its foot near x = 0, 0.05 r above it, so that it
// overlaps the image of the ramp's top end. A case's build refuses that start (validate_wall_images), so the
// grains are built without [periodic] and the box set as a checkpoint's load sets it (initial_overlaps
// false); the step's GrainError is named by run_refusal with the case's names: grains[1], the grain and
// its row ramp.csv:3, the step and time, the boundary and what to do. Without the change the step throws a
// plain Error ("grain 1: meets segment 0 ...").
TEST(RunRefusals, WallMetThroughTwoImagesIsNamedByItsEntryAndRow) {
  const double r = 0.01, L = 0.1, H = 2 * r;
  const Vec2 ab(L, H), n = Vec2(-H, L).normalized();
  const Vec2 x = 0.03 * ab + (r + 0.05 * r) * n;  // the foot at t = 0.03, 0.05 r above
  const std::string folder = scratch("run-refusal-ramp");
  std::filesystem::create_directories(folder);
  char row[128];
  std::snprintf(row, sizeof row, "%.17g,%.17g,%.17g\n", x[0], x[1], r);
  std::ofstream(folder + "/ramp.csv") << "x,y,radius\n# the grain at the ramp's foot\n" << row;
  std::ofstream(folder + "/case.toml") << test_support::periodic_case_head(2, "", L) +
                                              test_support::single_text({0.05, 0.5}, r) +
                                              "[[grains]]\ngenerator = \"csv\"\nfile = \"ramp.csv\"\n" +
                                              test_support::boundary_text("ramp", "polyline", {0.0, 0.0, L, H});
  const sim::Case c = sim::load_case(folder + "/case.toml");
  grains::GrainSystem<2> system;
  const sim::Names names = sim::build_system(c, system);
  grains::PeriodicBox<2> box;
  box.axis[0] = true;
  box.hi[0] = L;
  system.set_periodic(box, {}, false);
  std::string e;
  try {
    system.step(1e-4);
    ADD_FAILURE() << "the step was not refused";
  } catch (const grains::GrainError& g) {
    e = sim::run_refusal(c, names, system, g, 0, 0.0, 1e-4).what();
  } catch (const Error& other) {
    ADD_FAILURE() << "not a GrainError: " << other.what();
  }
  expect_parts(e, {"case.toml: grains[1], grain 1 (body 1, ramp.csv:3): in step 1 (t = 0 s to 0.0001 s): ",
                   "meets segment 0 of boundary ramp through two periodic images at once",
                   "split it, or make the period longer"});
}

// A grain step that diverges (GrainSystem::step's DivergenceError): a free set of two beads from a CSV file
// (a comment before its rows) pushed by a load of 1e308 N, whose velocity overflows in step 1, is named by its
// first body that is not finite, grains[1], grain 1 (body 1, sled.csv:3), with how many are; the run ends with
// the DivergenceError, the output of t = 0 readable. Without the change the where is "grains" alone.
TEST(RunRefusals, DivergedGrainIsNamedByItsEntryAndRow) {
  const std::string folder = scratch("run-refusal-nan"), dir = scratch("run-refusal-nan-out");
  std::filesystem::create_directories(folder);
  std::ofstream(folder + "/sled.csv") << "x,y,radius\n# the sled\n0.05,0.011,1e-3\n0.052,0.011,1e-3\n";
  std::ofstream(folder + "/case.toml") << test_support::periodic_case_head(2, "", 0.0) +
                                              test_support::single_text({0.02, 0.05}, 1e-3) +
                                              "[[grains]]\ngenerator = \"csv\"\nfile = \"sled.csv\"\nfixed = true\n"
                                              "free = [\"x\"]\nload = [1e308, 0.0]\ntag = \"sled\"\n";
  const std::string e = divergence_of_run(folder + "/case.toml", dir);
  expect_parts(e, {"case.toml: grains[1], grain 1 (body 1, sled.csv:3): in step 1 (t = 0 s to 0.001 s): ",
                   "grain velocities became NaN or infinite", "in 2 of 3 bodies (the first named)",
                   "check the external forces and the time step", "the output written so far is in " + dir});
  EXPECT_EQ(io::read_monitor_csv(dir + "/monitors.csv").rows.size(), 1u);
  EXPECT_EQ(io::read_pvd(dir + "/grains.pvd").size(), 1u);
}

// A body flung to a huge but finite position (a free set of two beads, mass 1 kg/m, pushed by 6e307 N with dt =
// 1 s: x = 6e307 m after step 1, its velocity still finite) is refused at the next neighbour-grid build as a
// divergence (neighbours.cpp, refuse_grains_beyond_grid: beyond 2^52 cells of the origin a cell count
// overflows a long and a double no longer resolves a grain), named like the others: grains[1], grain 1 (body 1,
// sled.csv:3) in step 2, both of the sled's bodies counted; the output of t = 0 and t = 1 s readable. Both grid
// builds: without and with a periodic axis (y, across the flight). Without the change the run ended with
// "internal error: cannot create std::vector larger than max_size()" (exit code 2; a std::length_error).
TEST(RunRefusals, GrainFlungBeyondTheGridIsADivergenceNamedByItsEntryAndRow) {
  for (const std::string axes : {"", "y"}) {
    SCOPED_TRACE("periodic axes \"" + axes + "\"");
    const std::string folder = scratch("run-refusal-flung" + axes), dir = scratch("run-refusal-flung-out" + axes);
    std::filesystem::create_directories(folder);
    std::ofstream(folder + "/sled.csv") << "x,y,radius\n# the sled\n0.05,0.011,1e-3\n0.052,0.011,1e-3\n";
    std::ofstream(folder + "/case.toml") << "dim = 2\n[time]\ndt = 1.0\nend = 10.0\n[output]\ninterval = 1.0\n" +
                                                std::string(axes.empty() ? "" : "[periodic]\ny = [0.0, 0.1]\n") +
                                                test_support::single_text({0.02, 0.05}, 1e-3) +
                                                "[[grains]]\ngenerator = \"csv\"\nfile = \"sled.csv\"\nfixed = true\n"
                                                "free = [\"x\"]\nload = [6e307, 0.0]\nmass = 1.0\ntag = \"sled\"\n";
    const std::string e = divergence_of_run(folder + "/case.toml", dir);
    expect_parts(e, {"case.toml: grains[1], grain 1 (body 1, sled.csv:3): in step 2 (t = 1 s to 2 s): ",
                     "the grains diverged at t = 1.000000: a grain reached (6e+307, 0.011) m, beyond 2^52 contact "
                     "cells",
                     "in 2 of 3 bodies (the first named)", "try a smaller time.dt, or check the loads",
                     "the output written so far is in " + dir});
    EXPECT_EQ(io::read_monitor_csv(dir + "/monitors.csv").rows.size(), 2u);
    EXPECT_EQ(io::read_pvd(dir + "/grains.pvd").size(), 2u);
  }
}

// After a restart (restart_run: the checkpoint holds no names) a refusal names the grain as the uninterrupted
// run does: the flung sled (above, no periodic axis) run to t = 1 s, its checkpoint, then restarted to t = 10 s,
// is refused in step 2 with grains[1], grain 1 (body 1, sled.csv:3), the text from the where's CSV row on equal
// to the uninterrupted run's (the output folder aside); the restart's case.toml names the CSV file by its absolute
// path (with_absolute_grain_paths), and so does the where. With sled.csv gone before the restart the names cannot
// be built again: the grain is named by its index and body, and the refusal is still the divergence. Without the
// change the restarted run's where was "grain 1 (body 1)", with no entry and no row.
TEST(RunRefusals, DivergedGrainAfterARestartIsNamedAsInTheUninterruptedRun) {
  const std::string folder = scratch("run-refusal-restart");
  std::filesystem::create_directories(folder);
  std::ofstream(folder + "/sled.csv") << "x,y,radius\n# the sled\n0.05,0.011,1e-3\n0.052,0.011,1e-3\n";
  std::ofstream(folder + "/case.toml") << "dim = 2\n[time]\ndt = 1.0\nend = 10.0\n[output]\ninterval = 1.0\n" +
                                              test_support::single_text({0.02, 0.05}, 1e-3) +
                                              "[[grains]]\ngenerator = \"csv\"\nfile = \"sled.csv\"\nfixed = true\n"
                                              "free = [\"x\"]\nload = [6e307, 0.0]\nmass = 1.0\ntag = \"sled\"\n";
  const std::string whole = scratch("run-refusal-restart-whole");
  const std::string e = divergence_of_run(folder + "/case.toml", whole);
  const std::string row = "grains[1], grain 1 (body 1, sled.csv:3): in step 2 (t = 1 s to 2 s): ";
  ASSERT_NE(e.find(row), std::string::npos) << e;

  const std::string csv = std::filesystem::absolute(folder + "/sled.csv").string();
  const std::string r =
      restarted_divergence(folder + "/case.toml", scratch("run-refusal-restart-out"), whole, "1.0", "10.0");
  const std::string named = "grains[1], grain 1 (body 1, " + csv + ":3): in step 2 (t = 1 s to 2 s): ";
  ASSERT_NE(r.find(named), std::string::npos) << r;
  // (the two differ in the new run their hints name: the case file, and "CASE" after a restart; and the restart has a
  // checkpoint, which diverges again)
  EXPECT_EQ(without_new_run(r.substr(r.find(named) + named.size())),
            without_new_run(e.substr(e.find(row) + row.size())));

  const std::string gone = restarted_divergence(folder + "/case.toml", scratch("run-refusal-restart-gone"), whole,
                                                "1.0", "10.0", folder + "/sled.csv");
  expect_parts(gone, {": grain 1 (body 1): in step 2 (t = 1 s to 2 s): the grains diverged at t = 1.000000",
                      "in 2 of 3 bodies (the first named)"});
  EXPECT_EQ(gone.find("grains[1]"), std::string::npos) << gone;

  // sled.csv edited after the run with its row count kept (its two rows, of radii 1 and 0.9 mm, swapped): row 3
  // is now the other grain, so the rebuilt names would name grain 1 by a row that is not its own; its radii
  // differ from the checkpoint's grains: the index naming (review RH7; only the count was compared before)
  const std::string edited_dir = scratch("run-refusal-restart-edited");
  std::ofstream(folder + "/sled.csv") << "x,y,radius\n# the sled\n0.05,0.011,1e-3\n0.052,0.011,0.9e-3\n";
  sim::run_case(sim::load_case(folder + "/case.toml", {"time.end=1.0"}), quiet(edited_dir));
  std::ofstream(folder + "/sled.csv") << "x,y,radius\n# the sled\n0.052,0.011,0.9e-3\n0.05,0.011,1e-3\n";
  try {
    sim::restart_run(edited_dir, {"time.end=10.0"}, quiet(edited_dir));
    ADD_FAILURE() << "the restarted run did not diverge";
  } catch (const DivergenceError& d) {
    const std::string edited = d.what();
    EXPECT_NE(edited.find(": grain 1 (body 1): in step 2 (t = 1 s to 2 s): "), std::string::npos) << edited;
    EXPECT_EQ(edited.find("grains[1]"), std::string::npos) << edited;
  }
}

// The same in a coupled run (CoupledRun's names after a restart): the sled of the test below in the water box,
// mass 1 kg/m, pushed by 1e300 N, flung to 4e294 m in step 1 and refused in step 2; run to t = 2 ms and
// restarted to 10 ms, the refusal names grains[1], grain 1 (body 1, sled.csv:3) and reads on as the
// uninterrupted run's. Without the change the restarted run's where was "grain 1 (body 1)".
TEST(RunRefusals, DivergedGrainInAFluidAfterARestartIsNamedAsInTheUninterruptedRun) {
  const std::string folder = scratch("run-refusal-restart-fluid");
  std::filesystem::create_directories(folder);
  std::ofstream(folder + "/box.geo") << box_geo;
  std::ofstream(folder + "/sled.csv") << "x,y,radius\n# the sled\n0.005,0.011,5e-4\n0.007,0.011,5e-4\n";
  std::ofstream(folder + "/case.toml") << std::string(water_box) +
                                              "[[grains]]\ngenerator = \"csv\"\nfile = \"sled.csv\"\nfixed = true\n"
                                              "free = [\"x\"]\nload = [1e300, 0.0]\nmass = 1.0\ntag = \"sled\"\n";
  const std::string whole = scratch("run-refusal-restart-fluid-whole");
  const std::string e = divergence_of_run(folder + "/case.toml", whole);
  const std::string row = "grains[1], grain 1 (body 1, sled.csv:3): in step 2 (t = 0.002 s to 0.004 s): ";
  ASSERT_NE(e.find(row), std::string::npos) << e;
  const std::string r =
      restarted_divergence(folder + "/case.toml", scratch("run-refusal-restart-fluid-out"), whole, "0.002", "0.01");
  const std::string csv = std::filesystem::absolute(folder + "/sled.csv").string();
  const std::string named = "grains[1], grain 1 (body 1, " + csv + ":3): in step 2 (t = 0.002 s to 0.004 s): ";
  ASSERT_NE(r.find(named), std::string::npos) << r;
  // (the uninterrupted run wrote no checkpoint before step 2, the restarted one has its first, which a plain restart
  // would diverge from again: the restarted run's hint says so, and names the new run as "CASE")
  const std::string hint = "; the checkpoint holds time.dt (`grainflow restart " + whole +
                           "` diverges again): a smaller time.dt needs a new run, `grainflow run CASE --set "
                           "time.dt=0.001`)";
  const std::string tail = r.substr(r.find(named) + named.size());
  EXPECT_TRUE(tail.ends_with(hint)) << r;
  EXPECT_EQ(without_new_run(tail), without_new_run(e.substr(e.find(row) + row.size())));
}

// A fluid step that diverges (issue 2: its hint told what does not work): the water box run to t = 4 ms (its last
// checkpoint), restarted with --set fluid.density=1e308 (rho / dt overflows the mass matrix: a solution not finite,
// in the restart's first step). The plain restart is deterministic and diverges again in that step, and the
// checkpoint holds time.dt (`--set time.dt=...` at restart is refused): the hint must not say that `grainflow
// restart DIR` continues, nor offer more fluid.max_iterations (running out of iterations warns, it never diverges:
// fluid::Solver::step), but name the new run from the case with half the step. That run from the case file is
// accepted and runs (to 4 ms, dt = 1 ms); the restart with time.dt is refused, as the hint says. A fresh run that
// diverges in step 1 names its case file. On main the hint ended "`grainflow restart DIR` continues from the last
// checkpoint" and said "try a smaller time.dt, more fluid.max_iterations".
TEST(RunRefusals, DivergedFluidStepNamesTheNewRunWithASmallerDtNotThePlainRestart) {
  const std::string folder = scratch("run-refusal-fluid-diverges"), dir = scratch("run-refusal-fluid-diverges-out");
  std::filesystem::create_directories(folder);
  std::ofstream(folder + "/box.geo") << box_geo;
  std::ofstream(folder + "/case.toml") << water_box;
  const std::string case_file = folder + "/case.toml";
  sim::run_case(sim::load_case(case_file, {"time.end=0.004"}), quiet(dir));
  std::string text;
  try {
    sim::restart_run(dir, {"time.end=0.01", "fluid.density=1e308"}, quiet(dir));
    ADD_FAILURE() << "the restarted run did not diverge";
  } catch (const DivergenceError& d) {
    text = d.what();
  }
  expect_parts(text, {"the fluid solve diverged in step 3", "the output written so far is in " + dir,
                      "; the checkpoint holds time.dt (`grainflow restart " + dir +
                          "` diverges again): a smaller time.dt needs a new run, `grainflow run CASE --set "
                          "time.dt=0.001`"});
  EXPECT_EQ(text.find("continues from the last checkpoint"), std::string::npos) << text;
  EXPECT_EQ(text.find("max_iterations"), std::string::npos) << text;
  // as the hint says: the restart cannot take a smaller dt; the new run from the case can
  try {
    sim::restart_run(dir, {"time.dt=0.001"}, quiet(dir));
    ADD_FAILURE() << "a restart took a new time.dt";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("key time.dt is held by the checkpoint"), std::string::npos) << e.what();
  }
  sim::run_case(sim::load_case(case_file, {"time.dt=0.001", "time.end=0.004"}), quiet(dir + "-dt"));
  EXPECT_EQ(io::read_monitor_csv(dir + "-dt/monitors.csv").rows.size(), 5u);  // t = 0 and 4 steps

  // a fresh run that diverges in step 1, before any checkpoint: no restart, the case file named
  const std::string fresh = divergence_of_run_with(case_file, {"fluid.density=1e308"}, dir + "-fresh");
  expect_parts(fresh, {"the fluid solve diverged in step 1",
                       "; a smaller time.dt needs a new run, `grainflow run " + case_file + " --set time.dt=0.001`"});
  EXPECT_EQ(fresh.find("grainflow restart"), std::string::npos) << fresh;
}

namespace {
// Every file of an output folder (log.txt too) by name, with its bytes.
std::map<std::string, std::string> folder_files(const std::string& dir) {
  std::map<std::string, std::string> files;
  for (const auto& f : std::filesystem::directory_iterator(dir))
    files[f.path().filename().string()] = test_support::slurp(f.path().string());
  return files;
}

// The files of `before` (folder_files) missing from dir, changed or new there, by name ("" if none).
std::string changed_files(const std::map<std::string, std::string>& before, const std::string& dir) {
  const std::map<std::string, std::string> now = folder_files(dir);
  std::string changed;
  for (const auto& [name, bytes] : before)
    if (!now.count(name) || now.at(name) != bytes) changed += name + " ";
  for (const auto& f : now)
    if (!before.count(f.first)) changed += f.first + " (new) ";
  return changed;
}
}  // namespace

// A restart that switches to PCM or the predictor-corrector with grains wider than their elements at the
// checkpoint is refused at load, before anything is written or stepped (issue 2), with the refusal `grainflow
// check` gives the case at t = 0 (CoupledStepper::check_resolved_grains at the checkpoint's positions, named
// by sim::setup_refusal): the water box with a fixed bead 6 mm wide in h = 4 mm (OCM takes it) run with
// checkpoints every 4 ms and stopped at t = 4 ms, its last checkpoint; restarted with --set coupling.porosity=pcm,
// through restart_run (the CLI's `grainflow restart`) and Session::restart (Python's Simulation.restart), and with
// --set coupling.scheme=predictor_corrector. Each refusal is check's text of that --set (the bead is where it was
// at t = 0: the same count, d / h, d and h), at "t = 0.004 s (the restart's checkpoint, before step 3)" where
// check says "t = 0 s (before step 1)", the where the output's case.toml, the hint check's with that nothing
// was written and that the restart without the --set continues; every file of the folder (log.txt, case.toml,
// monitors.csv, the .pvd, checkpoint.bin) is byte for byte as before. The plain restart (OCM all along: no
// refusal) then runs to time.end = 10 ms, its checkpoint and case.toml byte for byte those of the run straight
// to 10 ms. Without the change the restart was refused in step 3 ("in step 3 (t = 0.004 s to 0.006 s)"),
// after log.txt had been written to.
TEST(RunRefusals, RestartSwitchingToPcmOrThePredictorCorrectorWithWideGrainsIsRefusedAtLoadAsCheckRefusesIt) {
  const std::string folder = scratch("run-refusal-restart-pcm");
  std::filesystem::create_directories(folder);
  std::ofstream(folder + "/box.geo") << box_geo;
  std::ofstream(folder + "/case.toml") << std::string(water_box) +
                                              "[[grains]]\ngenerator = \"single\"\nposition = [0.012, 0.02]\n"
                                              "radius = 3e-3\nfixed = true\n";
  const std::string whole = scratch("run-refusal-restart-pcm-whole"), dir = scratch("run-refusal-restart-pcm-out");
  const std::vector<std::string> every_4ms = {"output.checkpoint_interval=0.004"};
  sim::run_case(sim::load_case(folder + "/case.toml", every_4ms), quiet(whole));
  {
    sim::Session cut(sim::load_case(folder + "/case.toml", every_4ms), quiet(dir));
    cut.advance_to(0.004);  // the cadence's checkpoint of step 2; then stopped
  }
  log::close_file();  // as in a new process (the CLI's): dir/log.txt is no longer the open log
  const std::map<std::string, std::string> before = folder_files(dir);
  ASSERT_EQ(before.count("log.txt"), 1u);
  ASSERT_EQ(before.count("checkpoint.bin"), 1u);
  const std::string restarted_as = "at t = 0.004 s (the restart's checkpoint, before step 3): ";
  const std::string not_written = "; the restart wrote nothing in " + dir + ": `grainflow restart " + dir +
                                  "` without this --set continues with the case of its checkpoint (" + dir +
                                  "/case.toml))";
  for (const std::string set : {"coupling.porosity=pcm", "coupling.scheme=predictor_corrector"}) {
    SCOPED_TRACE(set);
    // check's refusal of the case with that --set, as the restart gives it
    std::string expected = error_of([&] { sim::check_case(sim::load_case(folder + "/case.toml", {set})); });
    const std::string at_start = "at t = 0 s (before step 1): ";
    ASSERT_NE(expected.find(at_start), std::string::npos) << expected;
    ASSERT_EQ(expected.substr(0, folder.size() + 11), folder + "/case.toml:") << expected;
    expected.replace(expected.find(at_start), at_start.size(), restarted_as);
    expected.replace(0, folder.size(), dir);
    ASSERT_EQ(expected.back(), ')');
    expected.replace(expected.size() - 1, 1, not_written);
    expect_parts(expected, {"grains[1], grain 1 (body 1): ", "1 grain(s)", "d = 0.006 m in elements of h = "});

    EXPECT_EQ(error_of([&] { sim::restart_run(dir, {set}, quiet(dir)); }), expected);
    EXPECT_EQ(changed_files(before, dir), "");
    EXPECT_EQ(error_of([&] { sim::Session::restart(dir, {set}, quiet(dir)); }), expected);
    EXPECT_EQ(changed_files(before, dir), "");
  }

  const sim::RunSummary s = sim::restart_run(dir, {}, quiet(dir));  // OCM all along: not refused
  EXPECT_NEAR(s.t_end, 0.01, 1e-12);
  test_support::expect_same_bytes(whole + "/checkpoint.bin", dir + "/checkpoint.bin");
  test_support::expect_same_bytes(whole + "/case.toml", dir + "/case.toml");
}

namespace {
// The --set's of the last "`grainflow restart DIR --set K=V ...`" that an error's text names, its DIR dir (a
// failure, and none, if it names none or another folder).
std::vector<std::string> restart_sets_named(const std::string& text, const std::string& dir) {
  const std::string command = "`grainflow restart ";
  const auto at = text.rfind(command);
  const auto end = at == std::string::npos ? at : text.find('`', at + command.size());
  if (end == std::string::npos) {
    ADD_FAILURE() << "no restart named: " << text;
    return {};
  }
  std::istringstream line(text.substr(at + command.size(), end - at - command.size()));
  std::string named;
  line >> named;
  EXPECT_EQ(named, dir) << text;
  std::vector<std::string> sets;
  for (std::string set, value; line >> set >> value;) {
    EXPECT_EQ(set, "--set") << text;
    sets.push_back(value);
  }
  return sets;
}
}  // namespace

// A case PCM all along whose grain came into finer elements in the step that wrote the checkpoint (the rod of
// GrainNames.GrainComingIntoFinerElementsIsRefusedInItsStep..., thrown down into a mesh graded from h = 8 mm to
// 1.5 mm, with a checkpoint every step): the run is refused in its step n, and the plain restart from the
// checkpoint of step n - 1 is refused at load with that refusal (the same grain, position, count and figures: step
// n's criterion at the same positions), "at t = (n - 1) dt s (the restart's checkpoint, before step n)" for "in step
// n (t = ... s to ... s)", every file of the folder as before, the hint naming the restart that continues: `grainflow
// restart DIR --set coupling.porosity=ocm`, which then runs (review RH2, session 28). Without the change the restart
// was refused in step n again, after log.txt had been written to. The run's own refusal (through run_case, the
// CLI's `grainflow run`, and sim::Session, Python's Simulation, alike) names that restart in the same words, "...
// continues from the last checkpoint (...)", and the restart its hint gives, parsed from the text, runs (session 28,
// H5); without that change the run's hint named the plain `grainflow restart DIR`, refused here at load.
TEST(RunRefusals, RestartOfAPcmCaseWithAGrainComeIntoFinerElementsIsRefusedAtLoadNamingTheRestartThatContinues) {
  const std::string folder = scratch("run-refusal-restart-finer"), dir = scratch("run-refusal-restart-finer-out");
  std::filesystem::create_directories(folder);
  std::ofstream(folder + "/graded.geo") << R"(Point(1) = {0, 0, 0, 0.0015}; Point(2) = {0.02, 0, 0, 0.0015};
Point(3) = {0.02, 0.04, 0, 0.008}; Point(4) = {0, 0.04, 0, 0.008};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Physical Curve("bottom") = {1};
Physical Curve("walls") = {2, 3, 4};
Physical Surface("fluid") = {1};
)";
  std::string text = std::string(water_box) +
                     "[[materials]]\nname = \"steel\"\ndensity = 8000.0\n[[grains]]\ngenerator = \"single\"\n"
                     "shape = \"rod\"\nrod_spheres = 2\nmaterial = \"steel\"\nposition = [0.01, 0.03]\n"
                     "radius = 1.5e-3\nvelocity = [0.0, -2.0]\n";
  text.replace(text.find("box.geo"), 7, "graded.geo");
  text.replace(text.find("porosity = \"ocm\""), 16, "porosity = \"pcm\"");
  std::ofstream(folder + "/case.toml") << text;
  const std::vector<std::string> every_step = {"time.dt=1e-3", "time.end=0.02", "output.interval=1e-3",
                                               "output.checkpoint_interval=1e-3"};
  const std::string run =
      error_of([&] { sim::run_case(sim::load_case(folder + "/case.toml", every_step), quiet(dir)); });
  log::close_file();  // as in a new process (the CLI's): dir/log.txt is no longer the open log
  const std::string in_step = ": in step ", hint = " (use coupling.porosity = \"ocm\"";
  const auto at_step = run.find(in_step), at_colon = run.find("): ", at_step), at_hint = run.find(hint);
  ASSERT_NE(at_step, std::string::npos) << run;
  ASSERT_NE(at_colon, std::string::npos) << run;
  ASSERT_NE(at_hint, std::string::npos) << run;
  const long n = std::stol(run.substr(at_step + in_step.size()));
  ASSERT_GT(n, 1) << run;  // (at t = 0 the rod is in the coarse elements: check accepts the case)
  // the run's refusal names the restart that continues (the load refusal's words, with "from the last checkpoint")
  const std::string continues =
      "; the output written so far is in " + dir + "; `grainflow restart " + dir +
      " --set coupling.porosity=ocm` continues from the last checkpoint (OCM with the staggered scheme takes grains "
      "wider than their elements))";
  ASSERT_GE(run.size(), continues.size()) << run;
  EXPECT_EQ(run.substr(run.size() - continues.size()), continues) << run;
  {  // Python's Simulation (sim::Session) gives the run's text, its own folder named
    const std::string session_dir = scratch("run-refusal-restart-finer-session");
    std::string from_session = error_of([&] {
      sim::Session s(sim::load_case(folder + "/case.toml", every_step), quiet(session_dir));
      s.run();
    });
    log::close_file();
    for (auto at = from_session.find(session_dir); at != std::string::npos;
         at = from_session.find(session_dir, at + dir.size()))
      from_session.replace(at, session_dir.size(), dir);
    EXPECT_EQ(from_session, run);
  }
  char when[128];
  std::snprintf(when, sizeof when,
                ": at t = %.6g s (the restart's checkpoint, before step %ld): ", double(n - 1) * 1e-3, n);
  ASSERT_EQ(run.substr(0, folder.size()), folder) << run;
  const std::string expected =
      dir + run.substr(folder.size(), at_step - folder.size()) + when +
      run.substr(at_colon + 3, at_hint - at_colon - 3) + hint +
      " for grains wider than the mesh size (or a coarser mesh); the restart wrote nothing in " + dir +
      ": `grainflow restart " + dir +
      " --set coupling.porosity=ocm` continues (OCM with the staggered scheme takes grains "
      "wider than their elements))";
  const std::map<std::string, std::string> before = folder_files(dir);
  ASSERT_EQ(before.count("checkpoint.bin"), 1u);
  EXPECT_EQ(error_of([&] { sim::restart_run(dir, {}, quiet(dir)); }), expected);
  EXPECT_EQ(changed_files(before, dir), "");
  EXPECT_EQ(error_of([&] { sim::Session::restart(dir, {}, quiet(dir)); }), expected);
  EXPECT_EQ(changed_files(before, dir), "");

  // the restart the run's hint names, read from its text, runs
  std::vector<std::string> sets = restart_sets_named(run, dir);
  ASSERT_EQ(sets, std::vector<std::string>{"coupling.porosity=ocm"}) << run;
  sets.push_back("time.end=0.015");
  const sim::RunSummary s = sim::restart_run(dir, sets, quiet(dir));
  EXPECT_NEAR(s.t_end, 0.015, 1e-12);

  // The rod with OCM and the predictor-corrector, refused alike in a step: the run names `grainflow restart DIR
  // --set coupling.scheme=staggered`, which runs (session 28, H5).
  const std::string pc_dir = scratch("run-refusal-restart-finer-pc-out");
  std::vector<std::string> pc = every_step;
  pc.insert(pc.end(), {"coupling.porosity=ocm", "coupling.scheme=predictor_corrector"});
  const std::string pc_run = error_of([&] { sim::run_case(sim::load_case(folder + "/case.toml", pc), quiet(pc_dir)); });
  log::close_file();
  const std::string pc_continues =
      "; the output written so far is in " + pc_dir + "; `grainflow restart " + pc_dir +
      " --set coupling.scheme=staggered` continues from the last checkpoint (OCM with the staggered scheme takes "
      "grains wider than their elements))";
  expect_parts(pc_run, {": in step ", "the predictor-corrector scheme"});
  ASSERT_GE(pc_run.size(), pc_continues.size()) << pc_run;
  EXPECT_EQ(pc_run.substr(pc_run.size() - pc_continues.size()), pc_continues) << pc_run;
  std::vector<std::string> pc_sets = restart_sets_named(pc_run, pc_dir);
  ASSERT_EQ(pc_sets, std::vector<std::string>{"coupling.scheme=staggered"}) << pc_run;
  pc_sets.push_back("time.end=0.015");
  EXPECT_NEAR(sim::restart_run(pc_dir, pc_sets, quiet(pc_dir)).t_end, 0.015, 1e-12);

  // Where the last checkpoint's case takes the grains (run with OCM to 5 ms; restarted with --set
  // coupling.porosity=pcm and no checkpoint before the rod's refusal: case.toml is still OCM), the plain restart
  // continues and the hint names it, as before (a guard of the branch kept: it passes without the change too).
  const std::string ocm_dir = scratch("run-refusal-restart-finer-ocm-out");
  std::vector<std::string> ocm = every_step;
  ocm.insert(ocm.end(), {"coupling.porosity=ocm", "time.end=0.005"});
  sim::run_case(sim::load_case(folder + "/case.toml", ocm), quiet(ocm_dir));
  log::close_file();
  const std::string pcm_restart = error_of([&] {
    sim::restart_run(ocm_dir, {"coupling.porosity=pcm", "time.end=0.02", "output.checkpoint_interval=0.02"},
                     quiet(ocm_dir));
  });
  log::close_file();
  expect_parts(pcm_restart, {": in step ", "with the centroid porosity"});
  const std::string plain = "; the output written so far is in " + ocm_dir + "; `grainflow restart " + ocm_dir +
                            "` continues from the last checkpoint" + unsaved_set_note(ocm_dir) + ")";
  ASSERT_GE(pcm_restart.size(), plain.size()) << pcm_restart;
  EXPECT_EQ(pcm_restart.substr(pcm_restart.size() - plain.size()), plain) << pcm_restart;
  EXPECT_TRUE(restart_sets_named(pcm_restart, ocm_dir).empty()) << pcm_restart;
  EXPECT_NEAR(sim::restart_run(ocm_dir, {"time.end=0.015"}, quiet(ocm_dir)).t_end, 0.015, 1e-12);
}

// The same sled in a coupled run (the water box; beads 1 mm wide in h = 4 mm): the grains' divergence is
// told from the fluid's and named likewise, the grains kept at t = 0 (the coupled step's), the output of t = 0
// readable. Without the change it read "grains: the fluid solve diverged in step 1 ...: grain velocities
// became NaN ..." with the fluid's hints.
TEST(RunRefusals, DivergedGrainInAFluidIsNamedNotTheFluid) {
  const std::string folder = scratch("run-refusal-nan-fluid"), dir = scratch("run-refusal-nan-fluid-out");
  std::filesystem::create_directories(folder);
  std::ofstream(folder + "/box.geo") << box_geo;
  std::ofstream(folder + "/sled.csv") << "x,y,radius\n# the sled\n0.005,0.011,5e-4\n0.007,0.011,5e-4\n";
  std::ofstream(folder + "/case.toml") << std::string(water_box) +
                                              "[[grains]]\ngenerator = \"csv\"\nfile = \"sled.csv\"\nfixed = true\n"
                                              "free = [\"x\"]\nload = [1e308, 0.0]\ntag = \"sled\"\n";
  const std::string e = divergence_of_run(folder + "/case.toml", dir);
  expect_parts(e, {"case.toml: grains[1], grain 1 (body 1, sled.csv:3): in step 1 (t = 0 s to 0.002 s): ",
                   "grain velocities became NaN or infinite", "in 2 of 3 bodies (the first named)",
                   "check the external forces and the time step", "the output written so far is in " + dir});
  EXPECT_EQ(e.find("fluid solve diverged"), std::string::npos) << e;
  EXPECT_EQ(io::read_monitor_csv(dir + "/monitors.csv").rows.size(), 1u);
  EXPECT_EQ(io::read_pvd(dir + "/grains.pvd").size(), 1u);
  EXPECT_EQ(io::read_pvd(dir + "/fluid.pvd").size(), 1u);
}
