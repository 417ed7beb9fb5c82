// STL reader: binary (recognised by its size, 84 + 50 n bytes) and ascii ("solid ... endsolid").
// Corners with bit-identical coordinates are merged into one vertex.
#include <cctype>
#include <cmath>
#include <cstring>
#include <unordered_map>

#include <fmt/format.h>

#include "library/error.hpp"
#include "library/mesh_io_detail.hpp"

namespace jishou::mesh_io_detail {
namespace {

// Merges corners whose (x, y, z) doubles are bit-identical (-0 counts as +0); NaN corners stay apart.
class VertexWelder {
 public:
  explicit VertexWelder(RawMesh& raw) : raw_(raw) {}
  std::int64_t add(const Eigen::Vector3d& p) {
    const auto index = static_cast<std::int64_t>(raw_.positions.size());
    if (!p.allFinite()) {
      raw_.positions.push_back(p);
      return index;
    }
    Key key;
    for (int k = 0; k < 3; ++k) {
      const double v = p[k] == 0.0 ? 0.0 : p[k];
      std::memcpy(&key.bits[static_cast<std::size_t>(k)], &v, sizeof v);
    }
    const auto [it, inserted] = map_.try_emplace(key, index);
    if (inserted) raw_.positions.push_back(p);
    return it->second;
  }

 private:
  struct Key {
    std::array<std::uint64_t, 3> bits{};
    bool operator==(const Key& o) const { return bits == o.bits; }
  };
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      std::uint64_t h = 0x9E3779B97F4A7C15ull;
      for (const std::uint64_t b : k.bits) h = (h ^ b) * 0x100000001B3ull + (h >> 29);
      return static_cast<std::size_t>(h);
    }
  };
  RawMesh& raw_;
  std::unordered_map<Key, std::int64_t, KeyHash> map_;
};

std::uint32_t read_u32(const unsigned char* p) {
  return std::uint32_t{p[0]} | (std::uint32_t{p[1]} << 8) | (std::uint32_t{p[2]} << 16) | (std::uint32_t{p[3]} << 24);
}

float read_f32(const unsigned char* p) {
  const std::uint32_t bits = read_u32(p);
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

RawMesh parse_binary(std::string_view bytes, std::uint64_t count) {
  RawMesh raw;
  VertexWelder welder(raw);
  raw.triangles.reserve(count);
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  for (std::uint64_t t = 0; t < count; ++t) {
    const unsigned char* rec = data + 84 + 50 * t + 12;  // skip the facet normal
    std::array<std::int64_t, 3> tri{};
    for (int c = 0; c < 3; ++c) {
      const unsigned char* p = rec + 12 * c;
      tri[static_cast<std::size_t>(c)] = welder.add(Eigen::Vector3d(read_f32(p), read_f32(p + 4), read_f32(p + 8)));
    }
    raw.triangles.push_back(tri);
  }
  return raw;
}

// Whitespace-separated tokens over lines, for the free-form ascii STL grammar.
class Tokens {
 public:
  Tokens(std::string_view text, const std::string& name) : lines_(text), name_(name) {}
  // Next token, or empty at the end of the text.
  std::string_view next() {
    while (index_ >= tokens_.size()) {
      std::string_view line;
      if (!lines_.next(line)) return {};
      split_words(line, tokens_);
      index_ = 0;
    }
    return tokens_[index_++];
  }
  void skip_rest_of_line() { index_ = tokens_.size(); }
  std::size_t line() const { return lines_.line_number(); }
  [[noreturn]] void fail(const std::string& problem) const {
    throw DataError(name_, at_line(line()) + problem);
  }
  void expect(std::string_view word) {
    const std::string_view tok = next();
    if (tok.empty()) fail(fmt::format("file ends where '{}' was expected (truncated?)", word));
    if (tok != word) fail(fmt::format("expected '{}', found '{}'", word, tok));
  }
  double number() {
    const std::string_view tok = next();
    if (tok.empty()) fail("file ends where a number was expected (truncated?)");
    double v = 0.0;
    if (const std::string problem = number_problem(tok, v); !problem.empty()) fail(problem);
    return v;
  }

 private:
  LineReader lines_;
  const std::string& name_;
  std::vector<std::string_view> tokens_;
  std::size_t index_ = 0;
};

RawMesh parse_ascii(std::string_view text, const std::string& name) {
  RawMesh raw;
  VertexWelder welder(raw);
  Tokens tok(text, name);
  std::string_view word = tok.next();
  if (word != "solid") tok.fail("ascii STL must start with 'solid'");
  tok.skip_rest_of_line();  // solid name
  for (;;) {
    word = tok.next();
    if (word.empty()) tok.fail("file ends without 'endsolid' (truncated?)");
    if (word == "endsolid") {
      tok.skip_rest_of_line();
      word = tok.next();
      if (word.empty()) break;
      if (word != "solid") tok.fail(fmt::format("expected 'solid' or the end after 'endsolid', found '{}'", word));
      tok.skip_rest_of_line();
      continue;
    }
    if (word != "facet") tok.fail(fmt::format("expected 'facet' or 'endsolid', found '{}'", word));
    tok.expect("normal");
    for (int k = 0; k < 3; ++k) tok.number();
    tok.expect("outer");
    tok.expect("loop");
    std::vector<std::int64_t> corners;
    for (;;) {
      word = tok.next();
      if (word.empty()) tok.fail("file ends inside a facet (truncated?)");
      if (word == "endloop") break;
      if (word != "vertex") tok.fail(fmt::format("expected 'vertex' or 'endloop', found '{}'", word));
      const double x = tok.number(), y = tok.number(), z = tok.number();
      corners.push_back(welder.add(Eigen::Vector3d(x, y, z)));
    }
    if (corners.size() < 3) tok.fail(fmt::format("facet has {} vertices, needs at least 3", corners.size()));
    for (std::size_t k = 1; k + 1 < corners.size(); ++k) raw.triangles.push_back({corners[0], corners[k], corners[k + 1]});
    tok.expect("endfacet");
  }
  return raw;
}

}  // namespace

RawMesh parse_stl(std::string_view bytes, const std::string& name, std::string* format_out) {
  if (bytes.empty()) throw DataError(name, "empty file");
  if (bytes.size() >= 84) {
    const std::uint64_t count = read_u32(reinterpret_cast<const unsigned char*>(bytes.data()) + 80);
    if (bytes.size() == 84 + 50 * count) {
      if (format_out) *format_out = "stl-binary";
      return parse_binary(bytes, count);
    }
  }
  std::size_t first = 0;
  while (first < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[first]))) ++first;
  const bool solid = bytes.substr(first, 5) == "solid";
  if (!solid || bytes.find('\0') != std::string_view::npos) {
    // Binary data whose size does not match its header (many binary files start with "solid").
    const std::string what = solid ? "binary data after 'solid'" : "no leading 'solid'";
    if (bytes.size() < 84)
      throw DataError(name, fmt::format("not an STL file ({}): {} bytes, shorter than a binary STL header (84)",
                                        what, bytes.size()));
    const std::uint64_t count = read_u32(reinterpret_cast<const unsigned char*>(bytes.data()) + 80);
    throw DataError(name, fmt::format("not ascii STL ({}) and not binary STL: the header says {} triangles "
                                      "({} bytes) but the file has {} bytes",
                                      what, count, 84 + 50 * count, bytes.size()));
  }
  if (format_out) *format_out = "stl-ascii";
  return parse_ascii(bytes, name);
}

}  // namespace jishou::mesh_io_detail
