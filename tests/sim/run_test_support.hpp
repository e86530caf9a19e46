#pragma once
// What the driver tests share: a scratch folder per test process, whole-file reads for bit-for-bit
// comparisons, and quiet run settings.
//
// Every output folder lives under one root named after the process id, so two test runs on one
// machine (two build trees, ctest -j) never write into each other's folders; the root is removed
// when the process's tests all pass and kept for inspection when one fails.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include "grainflow/core/error.hpp"
#include "grainflow/sim/simulation.hpp"

namespace grainflow::test_support {

inline std::filesystem::path scratch_root() {
  return std::filesystem::temp_directory_path() / ("gf-sim-tests-" + std::to_string(::getpid()));
}

// A fresh (removed if present) folder `name` under the process's root; its parent exists.
inline std::string scratch(const std::string& name) {
  const std::filesystem::path dir = scratch_root() / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir.parent_path());
  return dir.string();
}

class RemoveScratchRoot : public ::testing::Environment {
 public:
  void TearDown() override {
    if (!::testing::UnitTest::GetInstance()->Failed()) std::filesystem::remove_all(scratch_root());
  }
};
// inline: registered once for the whole test executable, however many files include this header.
[[maybe_unused]] inline const auto* const remove_scratch_root =
    ::testing::AddGlobalTestEnvironment(new RemoveScratchRoot);

inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Expects files a and b to hold the same bytes (naming the first that differs).
inline void expect_same_bytes(const std::string& a, const std::string& b) {
  const std::string ca = slurp(a), cb = slurp(b);
  ASSERT_FALSE(ca.empty()) << a;
  ASSERT_EQ(ca.size(), cb.size()) << a << " vs " << b;
  std::size_t first = 0;
  while (first < ca.size() && ca[first] == cb[first]) ++first;
  EXPECT_EQ(first, ca.size()) << a << " and " << b << " differ from byte " << first;
}

// The message of the grainflow::Error that f throws ("" if none).
inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

inline sim::RunSettings quiet(const std::string& dir) {
  sim::RunSettings s;
  s.output_dir = dir;
  s.quiet = true;
  return s;
}

// A scratch case folder `name` holding case.toml (`toml`, whose fluid mesh is "cube.geo") and cube.geo,
// the unit cube meshed by gmsh at `mesh_size` (surfaces "walls", volume "fluid"); returns case.toml's path.
inline std::string write_cube_case(const std::string& name, const std::string& toml, const std::string& mesh_size) {
  const std::string folder = scratch(name);
  std::filesystem::create_directories(folder);
  std::ofstream(folder + "/cube.geo") << "SetFactory(\"OpenCASCADE\");\nBox(1) = {0, 0, 0, 1, 1, 1};\n"
                                         "Mesh.MeshSizeMax = "
                                      << mesh_size
                                      << ";\nPhysical Surface(\"walls\") = {1, 2, 3, 4, 5, 6};\n"
                                         "Physical Volume(\"fluid\") = {1};\n";
  std::ofstream(folder + "/case.toml") << toml;
  return folder + "/case.toml";
}

// The case at `path` run to its end into `straight`, and into `restarted` run to `cut`, then restarted
// from its final checkpoint to `end` (times as written in the case file, e.g. "0.05").
inline void run_straight_and_restarted(const std::string& path, const std::string& straight,
                                       const std::string& restarted, const std::string& cut, const std::string& end) {
  sim::run_case(sim::load_case(path), quiet(straight));
  sim::run_case(sim::load_case(path, {"time.end=" + cut}), quiet(restarted));
  sim::restart_run(restarted, {"time.end=" + end}, quiet(restarted));
}

}  // namespace grainflow::test_support
