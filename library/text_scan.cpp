#include "library/text_scan.hpp"

#include <charconv>
#include <cstdlib>

namespace jishou::text {

void split_words(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
}

std::vector<std::string_view> split_words(std::string_view line) {
  std::vector<std::string_view> out;
  split_words(line, out);
  return out;
}

std::string printable(std::string_view s) {
  std::string out;
  for (char c : s.substr(0, 40)) out += (c >= 32 && c < 127) ? c : '?';
  if (s.size() > 40) out += "...";
  return out;
}

NumberStatus parse_double(std::string_view word, double& value) {
  if (word.size() > 1 && word.front() == '+') word.remove_prefix(1);
  if (word.empty() || word.front() == '+') return NumberStatus::syntax;  // from_chars takes no sign '+'
  const char* end = word.data() + word.size();
  const auto r = std::from_chars(word.data(), end, value);
  if (r.ptr != end) return NumberStatus::syntax;
  if (r.ec == std::errc::result_out_of_range) {
    // from_chars leaves `value` untouched on overflow or underflow; strtod gives +-inf or the nearest small value.
    value = std::strtod(std::string(word).c_str(), nullptr);
    return NumberStatus::out_of_range;
  }
  return r.ec == std::errc() ? NumberStatus::ok : NumberStatus::syntax;
}

std::optional<double> parse_number(std::string_view word) {
  double v = 0.0;
  if (parse_double(word, v) == NumberStatus::syntax) return std::nullopt;
  return v;
}

}  // namespace jishou::text
