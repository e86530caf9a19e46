#include "grainflow/core/log.hpp"

#include <fstream>
#include <iostream>
#include <mutex>

namespace grainflow::log {
namespace {
std::mutex mutex;
Level threshold = Level::info;
std::ofstream file;
std::uint64_t openings = 0;  // open_file calls so far: the number of the file open (if any)

const char* label(Level level) {
  switch (level) {
    case Level::debug: return "debug";
    case Level::info: return "info";
    case Level::warning: return "warning";
    case Level::error: return "error";
  }
  return "";
}
}  // namespace

void set_level(Level level) {
  std::lock_guard lock(mutex);
  threshold = level;
}

std::uint64_t open_file(const std::string& path) {
  std::lock_guard lock(mutex);
  if (file.is_open()) file.close();
  file.open(path, std::ios::app);
  return ++openings;
}

void close_file() {
  std::lock_guard lock(mutex);
  if (file.is_open()) file.close();
}

void close_file(std::uint64_t opening) {
  std::lock_guard lock(mutex);
  if (opening == openings && file.is_open()) file.close();
}

void write(Level level, const std::string& message) {
  std::lock_guard lock(mutex);
  if (file.is_open()) file << "[" << label(level) << "] " << message << std::endl;
  if (level < threshold) return;
  if (level == Level::info)
    std::cerr << message << '\n';
  else
    std::cerr << "grainflow " << label(level) << ": " << message << '\n';
}

}  // namespace grainflow::log
