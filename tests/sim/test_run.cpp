// End-to-end runs through the driver: exact restart, output layout, bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "grainflow/core/error.hpp"
#include "grainflow/io/monitors.hpp"
#include "grainflow/io/vtk_read.hpp"
#include "grainflow/sim/case.hpp"
#include "grainflow/sim/simulation.hpp"
#include "run_test_support.hpp"

using namespace grainflow;
namespace fs = std::filesystem;

namespace {
using test_support::scratch;
using test_support::scratch_root;
using test_support::slurp;

sim::RunSettings quiet(const std::string& dir) {
  fs::remove_all(dir);
  return test_support::quiet(dir);
}

// A small polydisperse pour with friction: enough contacts for the warm start and the sub-stepping
// to matter for exactness.
const char* pour_2d = R"(dim = 2
[time]
dt = 2e-3
end = 0.2
[output]
interval = 0.02
checkpoint_interval = 0.05
[[grains]]
generator = "random"
min = [0.0, 0.0]
max = [0.1, 0.15]
count = 150
radius = 2e-3
radius_max = 3e-3
[[grains]]
generator = "lattice"
shape = "tetromino"
min = [0.0, 0.16]
max = [0.1, 0.22]
radius = 2e-3
[[boundaries]]
shape = "box"
min = [0.0, 0.0]
max = [0.1, 0.3]
)";

const char* pour_3d = R"(dim = 3
[time]
dt = 2e-3
end = 0.1
[output]
interval = 0.02
checkpoint_interval = 0.04
[[grains]]
generator = "random"
min = [0.0, 0.0, 0.0]
max = [0.03, 0.03, 0.05]
count = 150
radius = 1.5e-3
radius_max = 2e-3
[[grains]]
generator = "single"
shape = "rod"
position = [0.015, 0.015, 0.06]
radius = 2e-3
[[boundaries]]
name = "cup"
shape = "box"
min = [0.0, 0.0, 0.0]
max = [0.03, 0.03, 0.1]
[[boundaries]]
name = "paddle"
shape = "triangles"
points = [0.005, 0.015, 0.002,  0.025, 0.015, 0.002,  0.015, 0.015, 0.02]
angular_velocity = [0.0, 0.0, 3.0]
centre = [0.015, 0.015, 0.0]
)";

void expect_exact_restart(const char* text, const std::string& name, double t_end, double t_cut) {
  const std::string a = scratch(name + "_straight");
  const std::string b = scratch(name + "_restarted");
  const sim::Case full = sim::load_case_text(text, name + ".toml", {"time.end=" + std::to_string(t_end)});
  sim::run_case(full, quiet(a));
  const sim::Case first = sim::load_case_text(text, name + ".toml", {"time.end=" + std::to_string(t_cut)});
  sim::run_case(first, quiet(b));
  sim::RunSettings s;
  s.output_dir = b;
  s.quiet = true;
  sim::restart_run(b, {"time.end=" + std::to_string(t_end)}, s);
  // The whole grain state, boundaries and warm-start cache included, bit for bit.
  const std::string ca = slurp(a + "/checkpoint.bin"), cb = slurp(b + "/checkpoint.bin");
  ASSERT_EQ(ca.size(), cb.size());
  std::size_t first_difference = 0;
  while (first_difference < ca.size() && ca[first_difference] == cb[first_difference]) ++first_difference;
  EXPECT_EQ(first_difference, ca.size()) << "checkpoints differ from byte " << first_difference;
  const auto last = io::read_pvd(a + "/grains.pvd");
  const auto last_b = io::read_pvd(b + "/grains.pvd");
  ASSERT_EQ(last.size(), last_b.size());
  EXPECT_TRUE(slurp(io::resolve_pvd_file(a + "/grains.pvd", last.back())) ==
              slurp(io::resolve_pvd_file(b + "/grains.pvd", last_b.back())))
      << "final grain outputs differ";
  // monitors: same rows (the wall_time column aside)
  const auto ma = io::read_monitor_csv(a + "/monitors.csv"), mb = io::read_monitor_csv(b + "/monitors.csv");
  EXPECT_EQ(ma.rows.size(), mb.rows.size());
  EXPECT_EQ(ma.column("kinetic_energy"), mb.column("kinetic_energy"));
  EXPECT_EQ(ma.column("time"), mb.column("time"));
}
}  // namespace

TEST(Run, RestartedRunMatchesUninterruptedRun2D) { expect_exact_restart(pour_2d, "pour2d", 0.2, 0.1); }

TEST(Run, RestartedRunMatchesUninterruptedRun3DWithMovingWall) {
  expect_exact_restart(pour_3d, "pour3d", 0.1, 0.04);
}

// The opt-in whole-network contact solver from a case file (contact.solver = "apgd"): the key reaches
// the solver (the run differs from the Gauss-Seidel one: other iterates, same tolerance), the
// run restarts bit for bit (the solver's parameters are in the checkpoint), and the pour ends with
// every sub-step converged and no halving, as the Gauss-Seidel run does.
TEST(Run, ApgdContactSolverFromTheCaseFileRestartsExactly) {
  const std::string apgd = std::string(pour_2d) + "[contact]\nsolver = \"apgd\"\n";
  expect_exact_restart(apgd.c_str(), "pour2d_apgd", 0.2, 0.1);
  const std::string a = (scratch_root() / "pour2d_apgd_straight").string();  // expect_exact_restart's
  const std::string g = scratch("pour2d_apgd_gauss_seidel");
  sim::run_case(sim::load_case_text(pour_2d, "pour.toml", {"time.end=0.2"}), quiet(g));
  const auto fa = io::read_pvd(a + "/grains.pvd"), fg = io::read_pvd(g + "/grains.pvd");
  ASSERT_EQ(fa.size(), fg.size());
  EXPECT_FALSE(slurp(io::resolve_pvd_file(a + "/grains.pvd", fa.back())) ==
               slurp(io::resolve_pvd_file(g + "/grains.pvd", fg.back())))
      << "contact.solver = \"apgd\" gave the Gauss-Seidel run: the key did not reach the solver";
  const auto m = io::read_monitor_csv(a + "/monitors.csv");
  for (double n : m.column("halvings")) EXPECT_EQ(n, 0.0);
  for (double c : m.column("converged")) EXPECT_EQ(c, 1.0);
}

TEST(Run, WritesTheDocumentedOutput) {
  const std::string dir = scratch("layout");
  const sim::Case c = sim::load_case_text(pour_2d, "pour.toml", {"time.end=0.04"});
  const auto summary = sim::run_case(c, quiet(dir));
  for (const char* f : {"case.toml", "grains.pvd", "contacts.pvd", "boundaries.pvd", "monitors.csv", "checkpoint.bin",
                        "final.png", "log.txt"})
    EXPECT_TRUE(fs::exists(dir + "/" + f)) << f;
  const auto entries = io::read_pvd(dir + "/grains.pvd");
  ASSERT_EQ(entries.size(), 3u);  // t = 0, 0.02, 0.04
  const auto g = io::read_vtp(io::resolve_pvd_file(dir + "/grains.pvd", entries.back()));
  EXPECT_EQ(g.n_points(), summary.n_particles);
  for (const char* a : {"velocity", "omega", "radius", "body", "material", "contacts"})
    EXPECT_NE(g.point_data.find(a), nullptr) << a;
  const auto contacts = io::read_vtp(dir + "/contacts_000002.vtp");
  EXPECT_GT(contacts.n_lines(), 0u);
  EXPECT_NE(contacts.cell_data.find("normal_force"), nullptr);
  EXPECT_NE(contacts.cell_data.find("tangential_force"), nullptr);
  const auto m = io::read_monitor_csv(dir + "/monitors.csv");
  EXPECT_EQ(m.rows.size(), 21u);  // the initial state and 20 steps
  EXPECT_EQ(m.column("substeps").size(), 21u);
  EXPECT_EQ(m.column("force_wall_y").size(), 21u);
}

TEST(Run, BadInputNamesWhatAndWhere) {
  auto message = [](const std::string& text) {
    try {
      sim::check_case(sim::load_case_text(text, "bad.toml"));
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const std::string missing_csv = message("dim = 2\n[[grains]]\ngenerator = \"csv\"\nfile = \"nowhere.csv\"\n");
  EXPECT_NE(missing_csv.find("nowhere.csv"), std::string::npos) << missing_csv;
  const std::string missing_mesh =
      message("dim = 3\n[[boundaries]]\nshape = \"mesh\"\nfile = \"nowhere.msh\"\n");
  EXPECT_NE(missing_mesh.find("nowhere.msh"), std::string::npos) << missing_mesh;
  const std::string overlap = message(
      "dim = 2\n[[grains]]\ngenerator = \"single\"\nposition = [0, 0]\n[[grains]]\ngenerator = \"single\"\n"
      "position = [0.0005, 0]\n");
  EXPECT_NE(overlap.find("overlap"), std::string::npos) << overlap;
  const std::string outside = message(
      "dim = 2\ndomain_min = [0, 0]\ndomain_max = [1, 1]\n[[grains]]\ngenerator = \"single\"\nposition = [2, 0.5]\n");
  EXPECT_NE(outside.find("outside"), std::string::npos) << outside;
}

TEST(Run, RestartWithoutCheckpointIsAClearError) {
  const std::string dir = scratch("no_checkpoint");
  fs::create_directories(dir);
  sim::RunSettings s;
  s.output_dir = dir;
  EXPECT_THROW(sim::restart_run(dir, {}, s), Error);
}

// A gate that lifts from 0.05 s and stops at 0.1234 s (inside a sub-step of the step from 0.122 s),
// above a pour: restarted from 0.16 s (after the end: the gate at rest in the checkpoint) and from
// 0.1 s (before it: the end in the checkpoint, version 8), both runs end bit for bit as the straight
// one; the gate rests where it got to, velocity * (motion_end - motion_start) above where it was.
TEST(Run, RestartedRunMatchesUninterruptedRunAcrossAMotionEnd) {
  const std::string gated = std::string(pour_2d) +
                            "[[boundaries]]\nname = \"gate\"\nshape = \"polyline\"\npoints = [0.05, 0.23, 0.05, 0.3]\n"
                            "velocity = [0.0, 0.2]\nmotion_start = 0.05\nmotion_end = 0.1234\n";
  expect_exact_restart(gated.c_str(), "gate_after_end", 0.2, 0.16);
  expect_exact_restart(gated.c_str(), "gate_before_end", 0.2, 0.1);
  const std::string a = (scratch_root() / "gate_after_end_straight").string();  // expect_exact_restart's
  const auto series = io::read_pvd(a + "/boundaries.pvd");
  ASSERT_FALSE(series.empty());
  const io::VtkPolyData last = io::read_vtp(io::resolve_pvd_file(a + "/boundaries.pvd", series.back()));
  double top = 0;
  for (std::size_t p = 0; p < last.points.size(); ++p) top = std::max(top, last.points[p].y());
  EXPECT_NEAR(top, 0.3 + 0.2 * (0.1234 - 0.05), 1e-12);  // the box's top is at 0.3, the gate's above it
}
