// Small text-scanning helpers shared by the hand-written readers (PLY, PCD, XYZ/PTS, OFF, STL, OBJ).
// Internal to the readers: not a general string library.
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace jishou::text {

// Space, tab, CR, LF, form feed, vertical tab.
constexpr bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
}

// Whitespace-separated words of `line`: into `out` (cleared first), or as a new vector.
void split_words(std::string_view line, std::vector<std::string_view>& out);
std::vector<std::string_view> split_words(std::string_view line);

// `s` for an error message: at most 40 characters, non-printable bytes as '?', "..." when cut.
std::string printable(std::string_view s);

enum class NumberStatus { ok, syntax, out_of_range };
// A whole-word decimal number (one leading '+' allowed; "nan", "inf" accepted as such).
// out_of_range: the value overflows or underflows double; `value` is then +-inf or the nearest
// small value (strtod's), for readers that keep such values and drop non-finite points.
NumberStatus parse_double(std::string_view word, double& value);
// The same for readers that keep out-of-range values as +-inf (or tiny): nullopt on a syntax error.
std::optional<double> parse_number(std::string_view word);

}  // namespace jishou::text
