// Lees-Edwards boundaries through the driver (case keys periodic.shear_rate, periodic.affine_velocity;
// docs/grains.md "Lees-Edwards boundaries"): a sheared 2D box restarts bit for bit from a checkpoint
// written after grains crossed the y faces (the images' shift s(t) is a function of the checkpointed
// time), monitors.csv has the stress columns, the affine start is the field gamma_dot (y - y_mid),
// and what the boundaries do not support is refused naming periodic.shear_rate.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <utility>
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
using test_support::expect_same_bytes;
using test_support::quiet;
using test_support::scratch;

// 18 disks placed at random (solid fraction 0.26) sheared in a Lees-Edwards box, started on the affine
// field (jump 30 * 0.012 = 0.36 m/s) plus 0.05 m/s along y (to cross the y faces).
const char* sheared = R"(dim = 2
gravity = [0.0, 0.0]
[periodic]
x = [0.0, 0.02]
y = [0.0, 0.012]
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
generator = "random"
count = 18
seed = 4
velocity = [0.0, 0.05]
min = [0.0012, 0.0012]
max = [0.0188, 0.0108]
radius = 1e-3
radius_max = 1.1e-3
)";

}  // namespace

TEST(LeesEdwardsRun, ShearedBoxRestartsBitForBitAfterCrossings) {
  const auto [a, b] = expect_restart_after_crossings(sheared, "lees", 0.012);
  const auto ea = io::read_pvd(a + "/grains.pvd"), eb = io::read_pvd(b + "/grains.pvd");
  ASSERT_EQ(ea.size(), eb.size());
  expect_same_bytes(io::resolve_pvd_file(a + "/grains.pvd", ea.back()),
                    io::resolve_pvd_file(b + "/grains.pvd", eb.back()));
  // the monitors: the stress columns, a shear stress of the sign of the shear (compression positive:
  // stress_xy < 0 for gamma_dot > 0) and a positive pressure over the run
  const auto m = io::read_monitor_csv(a + "/monitors.csv");
  const auto sxy = m.column("stress_xy"), syy = m.column("stress_yy"), kxx = m.column("kinetic_stress_xx");
  ASSERT_EQ(sxy.size(), syy.size());
  double tau = 0, p = 0;
  for (std::size_t i = sxy.size() / 2; i < sxy.size(); ++i) tau -= sxy[i], p += syy[i];
  EXPECT_GT(tau, 0.0);
  EXPECT_GT(p, 0.0);
  EXPECT_GT(kxx.back(), 0.0);
}

// 3D: 40 spheres placed at random (solid fraction 0.2) sheared in a box periodic along x, y and z, on
// the affine field (jump 30 * 0.012 = 0.36 m/s) plus 0.05 m/s along y and 0.03 m/s along z.
const char* sheared_3d = R"(dim = 3
gravity = [0.0, 0.0, 0.0]
[periodic]
x = [0.0, 0.016]
y = [0.0, 0.012]
z = [0.0, 0.01]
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
generator = "random"
count = 40
seed = 4
velocity = [0.0, 0.05, 0.03]
min = [0.0012, 0.0012, 0.0012]
max = [0.0148, 0.0108, 0.0088]
radius = 1e-3
radius_max = 1.1e-3
)";

TEST(LeesEdwardsRun, ShearedBox3DRestartsBitForBitAfterCrossings) {
  const std::string a = expect_restart_after_crossings(sheared_3d, "lees3", 0.012).first;
  // the nine components of both parts in monitors.csv; a shear stress of the sign of the shear
  const auto m = io::read_monitor_csv(a + "/monitors.csv");
  for (const char* q : {"stress_", "kinetic_stress_"})
    for (const char* ij : {"xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz"}) {
      EXPECT_EQ(m.column(std::string(q) + ij).size(), m.column("time").size()) << q << ij;
    }
  const auto sxy = m.column("stress_xy"), syy = m.column("stress_yy");
  double tau = 0, p = 0;
  for (std::size_t i = sxy.size() / 2; i < sxy.size(); ++i) tau -= sxy[i], p += syy[i];
  EXPECT_GT(tau, 0.0);
  EXPECT_GT(p, 0.0);
}

TEST(LeesEdwardsRun, AffineStartIsTheShearField) {
  const std::string dir = scratch("lees_affine");
  sim::run_case(sim::load_case_text(sheared, "lees.toml", {"time.end=0.001", "output.interval=0.001"}), quiet(dir));
  const auto e = io::read_pvd(dir + "/grains.pvd");
  const auto g = io::read_vtp(io::resolve_pvd_file(dir + "/grains.pvd", e.front()));
  const auto& v = g.point_data.get("velocity").float64;
  ASSERT_EQ(v.size(), 3 * g.points.size());
  for (std::size_t p = 0; p < g.points.size(); ++p) {
    EXPECT_NEAR(v[3 * p], 30.0 * (g.points[p].y() - 0.006), 1e-12) << p;
    EXPECT_EQ(v[3 * p + 1], 0.05) << p;
  }
}

TEST(LeesEdwardsRun, UnsupportedCasesNameTheKey) {
  auto load = [](const std::vector<std::string>& sets, const std::string& extra = "") {
    return error_of([&] { sim::load_case_text(std::string(sheared) + extra, "lees.toml", sets); });
  };
  std::string e = load({"periodic.y=[]"});
  EXPECT_NE(e.find("periodic.shear_rate needs the box periodic along the flow axis x and the gradient axis y"),
            std::string::npos)
      << e;
  e = load({"contact.solver=\"apgd\""});
  EXPECT_NE(e.find("periodic.shear_rate needs contact.solver"), std::string::npos) << e;
  e = load({"periodic.shear_rate=0.0"});
  EXPECT_NE(e.find("periodic.affine_velocity is true without periodic.shear_rate"), std::string::npos) << e;
  e = load({}, "[[boundaries]]\nname = \"floor\"\nshape = \"polyline\"\npoints = [0.0, 0.0005, 0.02, 0.0005]\n");
  EXPECT_NE(e.find("periodic.shear_rate is given with walls"), std::string::npos) << e;
  // a fixed set is met through the sheared images, a free one along y is refused (test_lees_edwards_fixed_run.cpp)
  e = load({}, "[[grains]]\ngenerator = \"csv\"\nfile = \"none.csv\"\nfixed = true\nfree = [\"y\"]\n");
  EXPECT_NE(e.find("grains[1].free = \"y\" is given with periodic.shear_rate"), std::string::npos) << e;
  // 3D: z periodic too
  const std::string three = R"(dim = 3
[periodic]
x = [0.0, 0.02]
y = [0.0, 0.02]
shear_rate = 1.0
)";
  e = error_of([&] { sim::load_case_text(three, "lees3.toml"); });
  EXPECT_NE(e.find("periodic.shear_rate needs a 3D box periodic along z (the vorticity axis) too"), std::string::npos)
      << e;
  // a restart cannot change the shear rate
  const std::string run = scratch("lees-restart-key");
  sim::run_case(sim::load_case_text(sheared, "lees.toml", {"time.end=0.002"}), quiet(run));
  e = error_of([&] { sim::restart_run(run, {"periodic.shear_rate=10.0"}, quiet(run)); });
  EXPECT_NE(e.find("periodic.shear_rate is held by the checkpoint"), std::string::npos) << e;
}
