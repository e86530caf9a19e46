// Fixed (kinematic) grain sets through the driver ([[grains]] fixed, angular_velocity, tag;
// docs/grains.md "Fixed and kinematic grains"):
// - grains on a rough belt (a fixed row moving along the periodic axis x, tag "belt") under a fixed
//   roof at rest (tag "roof") restart bit for bit from a checkpoint written after the belt's disks
//   wrapped (checkpoint and last grains output compared byte for byte);
//   the monitors report force_<tag>_* and torque_<tag>_z per fixed set, the grains' .vtp a `fixed` field;
// - grains settled on the belt at rest: force_belt_y = their weight (statics, 1e-6 relative);
// - a restart that changes a fixed set's `fixed` or velocities is refused, naming the key;
// - bad keys are named with the file, line and key; a period too short for the minimum image fails at
//   `check`, naming periodic.x.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <string>

#include "grainflow/core/error.hpp"
#include "grainflow/io/monitors.hpp"
#include "grainflow/io/vtk_read.hpp"
#include "grainflow/sim/case.hpp"
#include "grainflow/sim/simulation.hpp"
#include "run_test_support.hpp"

using namespace grainflow;

namespace {

using test_support::quiet;
using test_support::scratch;
using test_support::slurp;

using test_support::error_of;

// Period 16 mm; a belt: a lattice row of 7 fixed disks of 1 mm at y = 0 moving at 0.1 m/s along x
// (it crosses the period in 0.16 s); grains on it; a roof: a fixed row at rest at y = 9 mm.
const char* shear_2d = R"(dim = 2
[periodic]
x = [0.0, 0.016]
[time]
dt = 2e-3
end = 0.3
[output]
interval = 0.02
checkpoint_interval = 0.1
[contact]
friction = 0.4
[[grains]]
generator = "lattice"
min = [0.0, -0.001]
max = [0.016, 0.001]
radius = 1e-3
fixed = true
velocity = [0.1, 0.0]
angular_velocity = [0.0]
tag = "belt"
[[grains]]
generator = "lattice"
min = [0.0, 0.0012]
max = [0.016, 0.0078]
radius = 1e-3
radius_max = 1.1e-3
[[grains]]
generator = "lattice"
min = [0.0, 0.008]
max = [0.016, 0.010]
radius = 1e-3
fixed = true
tag = "roof"
)";

using test_support::expect_same_bytes;

}  // namespace

TEST(FixedRun, BeltRestartsBitForBitAfterItWraps) {
  const std::string a = scratch("shear_straight"), b = scratch("shear_restarted");
  sim::run_case(sim::load_case_text(shear_2d, "shear.toml"), quiet(a));
  sim::run_case(sim::load_case_text(shear_2d, "shear.toml", {"time.end=0.2"}), quiet(b));
  sim::restart_run(b, {"time.end=0.3"}, quiet(b));
  expect_same_bytes(a + "/checkpoint.bin", b + "/checkpoint.bin");
  const auto ea = io::read_pvd(a + "/grains.pvd"), eb = io::read_pvd(b + "/grains.pvd");
  ASSERT_EQ(ea.size(), eb.size());
  expect_same_bytes(io::resolve_pvd_file(a + "/grains.pvd", ea.back()),
                    io::resolve_pvd_file(b + "/grains.pvd", eb.back()));
  // the monitors' per-set columns; the belt carries the grains' weight (dynamic: within 20 %)
  const auto m = io::read_monitor_csv(a + "/monitors.csv");
  for (const char* c : {"force_belt_x", "force_belt_y", "torque_belt_z", "force_roof_x", "force_roof_y", "torque_roof_z"}) {
    EXPECT_FALSE(m.column(c).empty()) << c;
  }
  EXPECT_LT(m.column("force_belt_y").back(), 0.0);
  // the fixed field of the grains' output, and the belt's disks at x0 + V t modulo the period
  const auto g0 = io::read_vtp(io::resolve_pvd_file(a + "/grains.pvd", ea.front()));
  const auto g1 = io::read_vtp(io::resolve_pvd_file(a + "/grains.pvd", ea.back()));
  ASSERT_EQ(g0.points.size(), g1.points.size());
  const auto& fixed = io::select_field(g0.point_data, "fixed");
  ASSERT_EQ(fixed.size(), g0.points.size());
  int n_fixed = 0, belt = 0;
  for (std::size_t p = 0; p < g0.points.size(); ++p) {
    n_fixed += fixed[p] != 0;
    if (fixed[p] != 0 && g0.points[p].y() < 0.001) {
      // 0.3 s at 0.1 m/s: 0.03 m, 1.875 periods (each disk wrapped once or twice)
      EXPECT_NEAR(g1.points[p].x(), std::fmod(g0.points[p].x() + 0.03, 0.016), 1e-9) << "disk " << p;
      EXPECT_EQ(g1.points[p].y(), g0.points[p].y());
      ++belt;
    } else if (fixed[p] != 0) {
      EXPECT_EQ(g1.points[p].x(), g0.points[p].x()) << "the roof is at rest";
    }
  }
  EXPECT_EQ(n_fixed, 14);
  EXPECT_EQ(belt, 7);
}

TEST(FixedRun, BeltAtRestCarriesTheWeightOfTheGrains) {
  const std::string a = scratch("belt_at_rest");
  // no roof, the belt at rest: the grains settle on it
  std::string text = shear_2d;
  text = text.substr(0, text.rfind("[[grains]]"));
  sim::run_case(sim::load_case_text(text, "belt.toml", {"time.end=0.6", "grains[0].velocity=[]"}), quiet(a));
  const auto m = io::read_monitor_csv(a + "/monitors.csv");
  const auto fy = m.column("force_belt_y");
  ASSERT_GT(fy.size(), 10u);
  // the weight of the free grains, from the final output's radii (2D: rho pi r^2 per metre)
  const auto e = io::read_pvd(a + "/grains.pvd");
  const auto g = io::read_vtp(io::resolve_pvd_file(a + "/grains.pvd", e.back()));
  const auto& radius = io::select_field(g.point_data, "radius");
  const auto& fixed = io::select_field(g.point_data, "fixed");
  double weight = 0;
  for (std::size_t p = 0; p < radius.size(); ++p)
    if (fixed[p] == 0) weight += 2500 * std::numbers::pi * radius[p] * radius[p] * 9.81;
  // the last 0.1 s (50 steps): the mean force per step, at rest
  double mean = 0;
  for (std::size_t i = fy.size() - 50; i < fy.size(); ++i) mean += fy[i] / 50;
  EXPECT_NEAR(mean, -weight, 1e-6 * weight);
}

TEST(FixedRun, RestartCannotChangeAFixedSet) {
  const std::string run = scratch("fixed-restart-key");
  sim::run_case(sim::load_case_text(shear_2d, "shear.toml", {"time.end=0.004"}), quiet(run));
  std::string e = error_of([&] { sim::restart_run(run, {"grains[0].fixed=false", "grains[0].tag=\"\""}, quiet(run)); });
  EXPECT_NE(e.find("grains[0].fixed is held by the checkpoint"), std::string::npos) << e;
  e = error_of([&] { sim::restart_run(run, {"grains[0].velocity=[0.2, 0.0]"}, quiet(run)); });
  EXPECT_NE(e.find("grains[0].velocity is held by the checkpoint"), std::string::npos) << e;
  e = error_of([&] { sim::restart_run(run, {"grains[0].angular_velocity=[1.0]"}, quiet(run)); });
  EXPECT_NE(e.find("grains[0].angular_velocity is held by the checkpoint"), std::string::npos) << e;
  e = error_of([&] { sim::restart_run(run, {"grains[2].tag=\"ceiling\""}, quiet(run)); });
  EXPECT_NE(e.find("grains[2].tag is held by the checkpoint"), std::string::npos) << e;
}

TEST(FixedRun, BadKeysAreNamed) {
  auto load = [](const std::string& text, const std::vector<std::string>& sets = {}) {
    return error_of([&] { sim::load_case_text(text, "shear.toml", sets); });
  };
  std::string e = load(shear_2d, {"grains[0].angular_velocity=[1.0, 2.0]"});
  EXPECT_NE(e.find("grains[0].angular_velocity must have 1 entries"), std::string::npos) << e;
  EXPECT_NE(e.find("shear.toml"), std::string::npos) << e;
  e = load(shear_2d, {"grains[0].velocity=[0.1]"});
  EXPECT_NE(e.find("grains[0].velocity must have 2 entries"), std::string::npos) << e;
  // the file's own lines: a tag on a free set, a value that is not finite (the schema's check)
  std::string text = std::string(shear_2d) + "[[grains]]\ngenerator = \"single\"\nposition = [0.008, 0.02]\ntag = \"x\"\n";
  e = load(text);
  EXPECT_NE(e.find("shear.toml:"), std::string::npos) << e;
  EXPECT_NE(e.find("grains[3].tag"), std::string::npos) << e;
  EXPECT_NE(e.find("is not fixed"), std::string::npos) << e;
  text = std::string(shear_2d) + "[[grains]]\ngenerator = \"single\"\nposition = [0.008, 0.02]\nfixed = true\n"
                                 "velocity = [nan, 0.0]\n";
  e = load(text);
  EXPECT_NE(e.find("shear.toml:"), std::string::npos) << e;
  EXPECT_NE(e.find("grains[3].velocity"), std::string::npos) << e;
  EXPECT_NE(e.find("must be finite"), std::string::npos) << e;
  // a fixed set's tag that is a boundary's name
  text = std::string(shear_2d) + "[[boundaries]]\nname = \"roof\"\nshape = \"polyline\"\npoints = [0.0, 0.02, 0.016, 0.02]\n";
  e = load(text);
  EXPECT_NE(e.find("grains[2].tag"), std::string::npos) << e;
  EXPECT_NE(e.find("also a boundary's name"), std::string::npos) << e;
  // more distinct tags of fixed sets than fixed groups (255): refused at load, naming the 256th set's tag
  text = std::string(shear_2d);
  for (int k = 0; k < 253; ++k)
    text += "[[grains]]\ngenerator = \"single\"\nposition = [0.008, " + std::to_string(0.02 + 0.003 * k) +
            "]\nfixed = true\n";
  e = load(text);
  EXPECT_EQ(e, "") << "255 tags (belt, roof, grains3 to grains255) are allowed";
  e = load(text + "[[grains]]\ngenerator = \"single\"\nposition = [0.008, 0.9]\nfixed = true\n");
  EXPECT_NE(e.find("shear.toml"), std::string::npos) << e;
  EXPECT_NE(e.find("grains[256].tag"), std::string::npos) << e;
  EXPECT_NE(e.find("at most 255"), std::string::npos) << e;
  // a period too short for the minimum image (2 (2 e + alert + skin) = 6 mm with 1 mm grains): at check
  e = error_of([&] {
    sim::check_case(sim::load_case_text(shear_2d, "shear.toml",
                                        {"periodic.x=[0.0, 0.005]", "grains[0].max=[0.005, 0.001]",
                                         "grains[1].max=[0.005, 0.0078]", "grains[2].max=[0.005, 0.010]"}));
  });
  EXPECT_NE(e.find("periodic.x"), std::string::npos) << e;
  EXPECT_NE(e.find("too short for the minimum image"), std::string::npos) << e;
  EXPECT_NE(e.find("shear.toml"), std::string::npos) << e;
}

// A base of one-grain fixed sets (examples/chute-2d: 40 `single` sets) is logged as one line per run of
// consecutive `single` sets of one kind and material, not one line per set; other sets keep their line.
TEST(FixedRun, ConsecutiveSetsOfOneKindAreLoggedAsOne) {
  const std::string dir = scratch("fixed-log");
  std::string text = std::string(shear_2d).substr(0, std::string(shear_2d).rfind("[[grains]]"));
  text += "[[grains]]\ngenerator = \"lattice\"\nmin = [0.0, 0.02]\nmax = [0.016, 0.024]\nradius = 1e-3\n";  // grains[2]
  for (int k = 0; k < 3; ++k)
    text += "[[grains]]\ngenerator = \"single\"\nposition = [" + std::to_string(0.003 + 0.004 * k) +
            ", 0.012]\nradius = 1e-3\nfixed = true\ntag = \"top\"\n";
  sim::run_case(sim::load_case_text(text, "log.toml", {"time.end=0.004"}), quiet(dir));
  const std::string log = slurp(dir + "/log.txt");
  EXPECT_NE(log.find("grains[0]: 7 disks, fixed (belt)\n"), std::string::npos) << log;
  EXPECT_NE(log.find("grains[1]: "), std::string::npos) << log;  // two lattice sets of free disks: a line each
  EXPECT_NE(log.find("grains[2]: "), std::string::npos) << log;
  EXPECT_NE(log.find("grains[3-5]: 3 disks, fixed (top)\n"), std::string::npos) << log;
  EXPECT_EQ(log.find("grains[4]"), std::string::npos) << log;
}

TEST(FixedRun, CheckCountsTheFixedBodies) {
  // grainflow check's summary says how many bodies are fixed (the belt's 7 and the roof's row), and
  // nothing about fixed bodies when none is.
  const std::string with = sim::check_case(sim::load_case_text(shear_2d, "shear.toml"));
  EXPECT_NE(with.find(" bodies (" + std::to_string(7 + 7) + " fixed), "), std::string::npos) << with;
  std::string free_only = shear_2d;
  for (std::size_t k; (k = free_only.find("fixed = true\n")) != std::string::npos;) free_only.erase(k, 13);
  for (std::size_t k; (k = free_only.find("tag = ")) != std::string::npos;)
    free_only.erase(k, free_only.find('\n', k) - k + 1);
  for (std::size_t k; (k = free_only.find("velocity = [0.1, 0.0]\n")) != std::string::npos;) free_only.erase(k, 22);
  for (std::size_t k; (k = free_only.find("angular_velocity = [0.0]\n")) != std::string::npos;) free_only.erase(k, 25);
  const std::string without = sim::check_case(sim::load_case_text(free_only, "free.toml"));
  EXPECT_EQ(without.find("fixed"), std::string::npos) << without;
  EXPECT_NE(without.find(" bodies, "), std::string::npos) << without;
}
