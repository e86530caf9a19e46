// Fixed sets with motion times and free axes through the driver ([[grains]] motion_start, motion_end,
// free, load, mass; docs/grains.md, "Fixed sets: motion times, free directions"):
// - a shear cell at imposed load: a periodic layer sheared by a rough plate moving along x whose
//   height is free (free = ["y"], a load pressing it down), on a fixed base that starts moving at
//   motion_start = 0.05 s, restarts bit for bit from a checkpoint (0.2 s -> 0.3 s; checkpoint and the
//   last grains output compared byte for byte), reports position_plate_y and velocity_plate_y, and
//   the plate falls onto the layer and rests on it (its height ends within the layer's top + a
//   diameter, its vertical force balances the load and its weight within 5 % over the last 0.1 s: a
//   sheared layer fluctuates); a restart that changes its free axes, load or mass is refused;
// - grainflow check accepts it;
// - bad keys are named with the file and key, and say what to do.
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

using test_support::expect_same_bytes;
using test_support::quiet;
using test_support::scratch;
using test_support::slurp;

using test_support::error_of;

// Period 16 mm: a base row of 8 fixed disks of 1 mm at y = 0 (at rest, then moving at -0.02 m/s
// along x from 0.05 s), grains up to 7.8 mm, a plate row at y = 9 mm moving at 0.05 m/s along x,
// free along y, pressed by 2 N/m (a pressure of 125 Pa), mass 1e-3 kg/m.
const char* plate_2d = R"(dim = 2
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
velocity = [-0.02, 0.0]
motion_start = 0.05
tag = "base"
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
velocity = [0.05, 0.0]
free = ["y"]
load = [0.0, -2.0]
mass = 1e-3
tag = "plate"
)";

}  // namespace

TEST(FixedPlateRun, PlateAtImposedLoadRestartsBitForBit) {
  const std::string a = scratch("plate_straight"), b = scratch("plate_restarted");
  sim::run_case(sim::load_case_text(plate_2d, "plate.toml"), quiet(a));
  sim::run_case(sim::load_case_text(plate_2d, "plate.toml", {"time.end=0.2"}), quiet(b));
  sim::restart_run(b, {"time.end=0.3"}, quiet(b));
  expect_same_bytes(a + "/checkpoint.bin", b + "/checkpoint.bin");
  const auto ea = io::read_pvd(a + "/grains.pvd"), eb = io::read_pvd(b + "/grains.pvd");
  ASSERT_EQ(ea.size(), eb.size());
  expect_same_bytes(io::resolve_pvd_file(a + "/grains.pvd", ea.back()),
                    io::resolve_pvd_file(b + "/grains.pvd", eb.back()));
  const auto m = io::read_monitor_csv(a + "/monitors.csv");
  const auto y = m.column("position_plate_y"), vy = m.column("velocity_plate_y"), fy = m.column("force_plate_y");
  ASSERT_GT(y.size(), 100u);
  ASSERT_EQ(vy.size(), y.size());
  EXPECT_ANY_THROW(m.column("position_plate_x")) << "imposed along x: no column";
  EXPECT_LT(y.back(), y.front()) << "the plate fell onto the layer";
  EXPECT_LT(y.back(), 0.0078 + 0.0022 + 1e-3);
  const double weight_and_load = 2.0 + 1e-3 * 9.81;
  double mean = 0;
  for (std::size_t i = fy.size() - 50; i < fy.size(); ++i) mean += fy[i] / 50;
  EXPECT_NEAR(mean, weight_and_load, 0.05 * weight_and_load) << "the grains hold the plate up";
  // a restart cannot change the set's free axes, load or mass (the checkpoint's state was made with them)
  // (free = [] with the load given fails the case's own check first)
  for (const char* k : {"grains[2].load=[0.0, -3.0]", "grains[2].mass=2e-3"}) {
    const std::string e = error_of([&] { sim::restart_run(b, {"time.end=0.4", k}, quiet(b)); });
    EXPECT_NE(e.find("is held by the checkpoint"), std::string::npos) << k << ": " << e;
  }
  // the base at rest before motion_start (0.05 s), then moving at -0.02 m/s along x
  const auto g0 = io::read_vtp(io::resolve_pvd_file(a + "/grains.pvd", ea.front()));
  const auto g1 = io::read_vtp(io::resolve_pvd_file(a + "/grains.pvd", ea.back()));
  const auto& fixed = io::select_field(g0.point_data, "fixed");
  for (std::size_t p = 0; p < g0.points.size(); ++p)
    if (fixed[p] != 0 && g0.points[p].y() < 0.001) {
      EXPECT_NEAR(g1.points[p].x(), std::fmod(g0.points[p].x() - 0.02 * 0.25 + 0.016, 0.016), 1e-9) << p;
    }
}

TEST(FixedPlateRun, CheckAcceptsAPlateCase) {
  const std::string s = sim::check_case(sim::load_case_text(plate_2d, "plate.toml"));
  EXPECT_NE(s.find(" fixed), "), std::string::npos) << s;
}

TEST(FixedPlateRun, BadKeysAreNamed) {
  auto load = [](const std::vector<std::string>& sets) {
    return error_of([&] { sim::load_case_text(plate_2d, "plate.toml", sets); });
  };
  auto expect = [&](const std::vector<std::string>& sets, const std::string& key, const std::string& what) {
    const std::string e = load(sets);
    // the file, or the --set that gave the value (a schema check of an override)
    EXPECT_TRUE(e.find("plate.toml") != std::string::npos || e.find("--set " + key) != std::string::npos)
        << key << ": " << e;
    EXPECT_NE(e.find(key), std::string::npos) << e;
    EXPECT_NE(e.find(what), std::string::npos) << e;
  };
  expect({"grains[1].free=[\"y\"]"}, "grains[1].free", "is not fixed");
  expect({"grains[1].motion_start=0.1"}, "grains[1].motion_start", "is not fixed");
  expect({"grains[2].free=[]"}, "grains[2].load", "no free axis");
  expect({"grains[2].free=[]", "grains[2].load=[]"}, "grains[2].mass", "no free axis");
  expect({"grains[2].mass=-1"}, "grains[2].mass", "");
  expect({"grains[2].free=[\"z\"]"}, "grains[2].free", "not an axis");
  expect({"grains[2].free=[\"y\", \"y\"]"}, "grains[2].free", "twice");
  expect({"grains[2].angular_velocity=[1.0]"}, "grains[2].angular_velocity", "free axes");
  expect({"grains[2].tag=\"base\""}, "grains[2].tag", "moves as one body");
  expect({"grains[1].fixed=true", "grains[1].tag=\"base\""}, "grains[0].tag", "motion times are the tag's");
  expect({"contact.solver=\"apgd\""}, "grains[2].free", "gauss-seidel");
  expect({"contact.rolling_friction=0.1"}, "grains[2].free", "rolling resistance");
  expect({"grains[0].velocity=[]"}, "grains[0].motion_start", "no velocity");
  expect({"grains[0].motion_end=0.01"}, "grains[0].motion_end", "not later than motion_start");
  expect({"grains[2].load=[1.0]"}, "grains[2].load", "2 entries");
}
