// The log file (core/log.hpp): close_file(opening) closes the file of that opening only, so that a run closing its
// own log.txt at its end leaves the log of a run opened after it open (session 28, review RH2: a Python Simulation
// closed or dropped left its log.txt open, and a later refused Simulation.restart in the same process wrote there).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

#include "grainflow/core/log.hpp"

using namespace grainflow;

namespace {
std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}
}  // namespace

TEST(Log, ClosingAnEarlierOpeningLeavesTheLaterFileOpenAndClosingItsOwnClosesIt) {
  const std::string dir = (std::filesystem::temp_directory_path() / ("gf-log-test-" + std::to_string(getpid()))).string();
  std::filesystem::create_directories(dir);
  const std::string a = dir + "/a.txt", b = dir + "/b.txt";
  log::set_level(log::Level::error);  // (nothing on stderr)
  const std::uint64_t first = log::open_file(a);
  log::info("one");
  const std::uint64_t second = log::open_file(b);
  EXPECT_NE(first, second);
  log::close_file(first);  // an earlier run ends: the later one's file stays open
  log::info("two");
  log::close_file(second);  // the later one ends
  log::info("three");
  EXPECT_EQ(slurp(a), "[info] one\n");
  EXPECT_EQ(slurp(b), "[info] two\n");
  log::set_level(log::Level::info);
  std::filesystem::remove_all(dir);
}
