// Fixed grain sets in a Lees-Edwards box through the driver (docs/grains.md, "Lees-Edwards boundaries"):
// a case with a fixed intruder (tag "intruder") at the middle of a sheared box and a kinematic fixed
// disk near the bottom face moving along x (tag "belt") passes `grainflow check` (check_case), runs,
// restarts bit for bit from a checkpoint written after free grains crossed the y faces (the end
// checkpoints byte for byte), reports the force on each set in monitors.csv, keeps the fixed sets'
// velocities (affine_velocity adds the affine field to the free grains only); a fixed set free along y
// or with a velocity along y is refused naming its key; the intruder rotating freely (session 22) passes
// the check, runs and restarts bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "grainflow/core/error.hpp"
#include "grainflow/io/monitors.hpp"
#include "grainflow/io/vtk_read.hpp"
#include "grainflow/sim/case.hpp"
#include "grainflow/sim/simulation.hpp"
#include "lees_edwards_run_support.hpp"
#include "run_test_support.hpp"

using namespace grainflow;

namespace {

using test_support::error_of;
using test_support::expect_restart_after_crossings;

// The intruder (r = 2.5 mm) at the middle, the belt disk (1 mm, 0.2 m/s along x) 1 mm above the bottom
// face, a lattice of free disks around them (clear of them) on the affine field (jump 30 x 0.02 = 0.6
// m/s) plus 0.1 m/s along y, to cross the y faces.
const char* intruder_case = R"(dim = 2
gravity = [0.0, 0.0]
[periodic]
x = [0.0, 0.03]
y = [0.0, 0.02]
shear_rate = 30.0
affine_velocity = true
[time]
dt = 1e-3
end = 0.2
[output]
interval = 0.01
checkpoint_interval = 0.1
[contact]
friction = 0.5
[[grains]]
generator = "single"
position = [0.015, 0.01]
radius = 2.5e-3
fixed = true
tag = "intruder"
[[grains]]
generator = "single"
position = [0.005, 0.001]
radius = 1e-3
fixed = true
velocity = [0.2, 0.0]
tag = "belt"
[[grains]]
generator = "lattice"
count = 40
seed = 3
velocity = [0.0, 0.1]
min = [0.0012, 0.0012]
max = [0.0288, 0.0188]
radius = 1e-3
radius_max = 1.1e-3
)";

}  // namespace

TEST(LeesEdwardsFixedRun, IntruderCasePassesCheckAndRestartsBitForBitAfterCrossings) {
  const std::string summary = sim::check_case(sim::load_case_text(intruder_case, "intruder.toml"));
  EXPECT_NE(summary.find("2 fixed"), std::string::npos) << summary;
  // the end checkpoints byte for byte; grains crossed a y face before the cut (expect_restart_after_crossings)
  // and after it (y jumping by more than half the period between outputs); the fixed disks kept their heights
  // and velocities (not on the affine field)
  const std::string a = expect_restart_after_crossings(intruder_case, "lees_fixed", 0.02).first;
  int after = 0;
  std::vector<double> last;
  const auto entries = io::read_pvd(a + "/grains.pvd");
  for (const auto& e : entries) {
    const auto g = io::read_vtp(io::resolve_pvd_file(a + "/grains.pvd", e));
    const auto fixed = io::select_field(g.point_data, "fixed");
    const auto vx = io::select_field(g.point_data, "velocity.x"), vy = io::select_field(g.point_data, "velocity.y");
    std::vector<double> y(g.points.size());
    for (std::size_t p = 0; p < g.points.size(); ++p) {
      y[p] = g.points[p].y();
      if (fixed[p] == 0) continue;
      const bool belt = y[p] < 0.005;
      EXPECT_EQ(y[p], belt ? 0.001 : 0.01) << "t = " << e.time;
      EXPECT_EQ(vx[p], belt ? 0.2 : 0.0) << "t = " << e.time;
      EXPECT_EQ(vy[p], 0.0) << "t = " << e.time;
    }
    if (e.time > 0.1 + 1e-12) {
      for (std::size_t p = 0; p < last.size() && p < y.size(); ++p) after += std::abs(y[p] - last[p]) > 0.01;
    }
    last = y;
  }
  EXPECT_GT(after, 0) << "no grain crossed a y face after the checkpoint";
  const auto m = io::read_monitor_csv(a + "/monitors.csv");
  double largest = 0.0;
  for (const char* c : {"force_intruder_x", "force_intruder_y", "force_belt_x", "force_belt_y"}) {
    ASSERT_FALSE(m.column(c).empty()) << c;
    for (double f : m.column(c)) largest = std::max(largest, std::abs(f));
  }
  EXPECT_GT(largest, 0.0) << "no force on the fixed sets";
  EXPECT_FALSE(m.column("stress_xy").empty());
}

TEST(LeesEdwardsFixedRun, FreelyRotatingIntruderCaseRestartsBitForBit) {
  std::string text = intruder_case;
  const std::string tag = "tag = \"intruder\"\n";
  text.replace(text.find(tag), tag.size(), tag + "free_rotation = true\n");
  const std::string summary = sim::check_case(sim::load_case_text(text.c_str(), "wheel.toml"));
  EXPECT_NE(summary.find("2 fixed"), std::string::npos) << summary;
  const std::string a = expect_restart_after_crossings(text.c_str(), "lees_free_rotation", 0.02).first;
  const auto m = io::read_monitor_csv(a + "/monitors.csv");
  double torque = 0.0;
  ASSERT_FALSE(m.column("torque_intruder_z").empty());
  for (double t : m.column("torque_intruder_z")) torque = std::max(torque, std::abs(t));
  EXPECT_GT(torque, 0.0) << "no torque on the freely rotating intruder";
}

TEST(LeesEdwardsFixedRun, UnsupportedFixedSetsNameTheKey) {
  auto load = [](const std::vector<std::string>& sets) {
    return error_of([&] { sim::load_case_text(intruder_case, "intruder.toml", sets); });
  };
  std::string e = load({"grains[1].velocity=[0.2, 0.1]"});
  EXPECT_NE(e.find("grains[1].velocity has a y component with periodic.shear_rate"), std::string::npos) << e;
  // a free set (session 22): along y refused (its centre would cross the y faces); along x, or rotating, accepted
  e = load({"grains[0].free=[\"y\"]"});
  EXPECT_NE(e.find("grains[0].free = \"y\" is given with periodic.shear_rate"), std::string::npos) << e;
  EXPECT_EQ(load({"grains[0].free=[\"x\"]"}), "");
  EXPECT_EQ(load({"grains[0].free_rotation=true"}), "");
  // a fixed grain outside the y span: the grain system's check, through the case's build
  e = error_of([&] {
    sim::check_case(sim::load_case_text(intruder_case, "intruder.toml", {"grains[0].position=[0.015, 0.025]"}));
  });
  EXPECT_NE(e.find("outside the periodic span along y"), std::string::npos) << e;
}
