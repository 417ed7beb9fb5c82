// Logging to stderr (data goes to stdout). Thread-safe; one line per call, prefixed by level.
#pragma once
#include <fmt/format.h>

#include <string>

namespace jishou {

enum class LogLevel { debug = 0, info = 1, warn = 2, error = 3, off = 4 };

void set_log_level(LogLevel level);
LogLevel log_level();
// Writes one line "jishou: LEVEL: message" to stderr if `level` passes the threshold.
void log_line(LogLevel level, const std::string& message);

template <typename... A> void log_debug(fmt::format_string<A...> f, A&&... a) {
  if (log_level() <= LogLevel::debug) log_line(LogLevel::debug, fmt::format(f, std::forward<A>(a)...));
}
template <typename... A> void log_info(fmt::format_string<A...> f, A&&... a) {
  if (log_level() <= LogLevel::info) log_line(LogLevel::info, fmt::format(f, std::forward<A>(a)...));
}
template <typename... A> void log_warn(fmt::format_string<A...> f, A&&... a) {
  if (log_level() <= LogLevel::warn) log_line(LogLevel::warn, fmt::format(f, std::forward<A>(a)...));
}
template <typename... A> void log_error(fmt::format_string<A...> f, A&&... a) {
  if (log_level() <= LogLevel::error) log_line(LogLevel::error, fmt::format(f, std::forward<A>(a)...));
}

}  // namespace jishou
