#include "library/log.hpp"

#include <atomic>
#include <cstdio>
#include <mutex>

namespace jishou {
namespace {
std::atomic<LogLevel> g_level{LogLevel::info};
std::mutex g_mutex;
}  // namespace

void set_log_level(LogLevel level) { g_level = level; }
LogLevel log_level() { return g_level; }

void log_line(LogLevel level, const std::string& message) {
  if (level < g_level.load()) return;
  static const char* names[] = {"debug", "info", "warning", "error", ""};
  std::lock_guard lock(g_mutex);
  std::fprintf(stderr, "jishou: %s: %s\n", names[int(level)], message.c_str());
}

}  // namespace jishou
