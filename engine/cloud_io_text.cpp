// XYZ and PTS text readers: x y z first on each line (spaces, tabs, commas or semicolons between),
// further columns ignored; '#' and '//' comment lines skipped. PTS blocks start with a count line.
#include <fmt/format.h>

#include <charconv>
#include <optional>
#include <string_view>

#include "engine/cloud_io_detail.hpp"
#include "library/error.hpp"
#include "library/text_scan.hpp"

namespace jishou::cloud_io_detail {
namespace {

[[noreturn]] void fail(const std::string& name, const std::string& problem) { throw DataError(name + ": " + problem); }

bool is_sep(char c) { return c == ' ' || c == '\t' || c == '\r' || c == ',' || c == ';' || c == '\f' || c == '\v'; }

using text::printable;  // numbers: text::parse_number (out of range: +-inf, dropped as non-finite)

// Splits `line` into at most `max` fields and returns how many fields the line has in all.
std::size_t fields(std::string_view line, std::string_view* out, std::size_t max) {
  std::size_t n = 0, i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_sep(line[i])) ++i;
    const std::size_t s = i;
    while (i < line.size() && !is_sep(line[i])) ++i;
    if (i > s) {
      if (n < max) out[n] = line.substr(s, i - s);
      ++n;
    }
  }
  return n;
}

}  // namespace

RawCloud read_text(std::string_view bytes, const std::string& name, bool pts) {
  RawCloud raw;
  raw.coord_type = "text";
  std::size_t pos = 0, line_no = 0, columns = 0;
  std::uint64_t block_left = 0;  // PTS: points still expected in the current block
  std::uint64_t declared = 0;    // PTS: sum of the block counts
  bool any_block = false;
  raw.positions.reserve(bytes.size() / 24);  // a short xyz line has about 24 bytes
  while (pos < bytes.size()) {
    std::size_t nl = bytes.find('\n', pos);
    if (nl == std::string_view::npos) nl = bytes.size();
    const std::string_view line(bytes.data() + pos, nl - pos);
    pos = nl + 1;
    ++line_no;
    std::size_t lead = 0;
    while (lead < line.size() && is_sep(line[lead])) ++lead;
    const std::string_view body = line.substr(lead);
    if (body.empty() || body.starts_with("#") || body.starts_with("//")) continue;
    std::string_view f[3];
    const std::size_t n = fields(body, f, 3);
    if (pts && block_left == 0) {
      std::uint64_t c = 0;
      const auto r = std::from_chars(f[0].data(), f[0].data() + f[0].size(), c);
      if (n != 1 || r.ec != std::errc() || r.ptr != f[0].data() + f[0].size())
        fail(name, fmt::format("PTS line {}: expected a point count line, found '{}'", line_no, printable(body)));
      block_left = c;
      declared += c;
      any_block = true;
      continue;
    }
    if (n < 3)
      fail(name, fmt::format("{} line {}: expected at least 3 numbers (x y z), found {}: '{}'", pts ? "PTS" : "XYZ",
                             line_no, n, printable(body)));
    double v[3];
    for (int k = 0; k < 3; ++k) {
      const auto x = text::parse_number(f[k]);
      if (!x) fail(name, fmt::format("{} line {}: bad number '{}'", pts ? "PTS" : "XYZ", line_no, printable(f[k])));
      v[k] = *x;
    }
    if (raw.positions.empty()) columns = n;
    raw.positions.emplace_back(v[0], v[1], v[2]);
    if (pts) --block_left;
  }
  if (pts && !any_block) fail(name, "PTS file has no point count line (empty file?)");
  if (pts && block_left != 0)
    fail(name, fmt::format("PTS header declares {} points but the file holds {} (truncated?)", declared,
                           raw.positions.size()));
  if (!pts && raw.positions.empty()) fail(name, "XYZ file holds no points (empty file?)");
  raw.properties = {"x", "y", "z"};
  for (std::size_t c = 4; c <= columns; ++c) raw.properties.push_back(fmt::format("column{}", c));
  return raw;
}

}  // namespace jishou::cloud_io_detail
