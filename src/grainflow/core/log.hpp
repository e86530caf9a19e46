#pragma once
// Minimal logging to stderr and, when opened, to a log file (out/log.txt).
#include <cstdint>
#include <string>

namespace grainflow::log {

enum class Level { debug, info, warning, error };

void set_level(Level level);
// Appends to path from now on (closes any previous file); returns the number of this opening, for close_file(opening).
std::uint64_t open_file(const std::string& path);
void close_file();
// Closes the file if it is still the one of that opening (a later open_file's stays open): a run closes its own
// log.txt when it ends without closing the log of a run opened after it.
void close_file(std::uint64_t opening);
void write(Level level, const std::string& message);

inline void debug(const std::string& m) { write(Level::debug, m); }
inline void info(const std::string& m) { write(Level::info, m); }
inline void warning(const std::string& m) { write(Level::warning, m); }
inline void error(const std::string& m) { write(Level::error, m); }

}  // namespace grainflow::log
