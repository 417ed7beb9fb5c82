// OFF reader (Geomview object file format, ascii): header [ST][C][N][4][n]OFF, counts line
// "nv nf [ne]", one vertex per line (extra columns such as normals, colours, texture coordinates
// skipped), one polygon per line "k i1 .. ik [colour]" (fan-triangulated). '#' starts a comment.
#include <fmt/format.h>

#include "library/error.hpp"
#include "library/mesh_io_detail.hpp"

namespace jishou::mesh_io_detail {
namespace {

struct Header {
  bool homogeneous = false;  // 4OFF: x y z w
  bool ndim = false;         // nOFF: a dimension follows the keyword
};

// Parses the keyword; false when it is not an OFF keyword.
bool parse_keyword(std::string_view word, Header& h) {
  if (word.size() < 3 || word.substr(word.size() - 3) != "OFF") return false;
  std::string_view prefix = word.substr(0, word.size() - 3);
  auto take = [&prefix](std::string_view p) {
    if (prefix.substr(0, p.size()) != p) return false;
    prefix.remove_prefix(p.size());
    return true;
  };
  take("ST");
  take("C");
  take("N");
  h.homogeneous = take("4");
  h.ndim = take("n");
  return prefix.empty();
}

class OffReader {
 public:
  OffReader(std::string_view text, const std::string& name) : lines_(text), name_(name) {}

  // Next line with content (comments stripped) split into tokens; false at the end.
  bool next_line() {
    std::string_view line;
    while (lines_.next(line)) {
      const std::size_t hash = line.find('#');
      if (hash != std::string_view::npos) line = line.substr(0, hash);
      split_words(line, tokens_);
      if (!tokens_.empty()) return true;
    }
    tokens_.clear();
    return false;
  }
  const std::vector<std::string_view>& tokens() const { return tokens_; }
  [[noreturn]] void fail(const std::string& problem) const {
    throw DataError(name_, at_line(lines_.line_number()) + problem);
  }
  std::int64_t integer(std::string_view tok, const char* what) const {
    std::int64_t v = 0;
    if (!parse_int(tok, v)) fail(fmt::format("expected an integer {}, found '{}'", what, tok));
    return v;
  }
  double number(std::string_view tok) const {
    double v = 0.0;
    if (const std::string problem = number_problem(tok, v); !problem.empty()) fail(problem);
    return v;
  }

 private:
  LineReader lines_;
  const std::string& name_;
  std::vector<std::string_view> tokens_;
};

}  // namespace

RawMesh parse_off(std::string_view bytes, const std::string& name) {
  if (bytes.empty()) throw DataError(name, "empty file");
  OffReader in(bytes, name);
  if (!in.next_line()) throw DataError(name, "no OFF header (file has only blanks and comments)");
  Header header;
  if (!parse_keyword(in.tokens()[0], header))
    in.fail(fmt::format("OFF header keyword expected ([ST][C][N][4][n]OFF), found '{}'",
                        std::string(in.tokens()[0].substr(0, 40))));

  // The remaining numbers of the header (dimension for nOFF, then the counts) may share the
  // keyword's line or follow on the next lines.
  std::vector<std::string> pending(in.tokens().begin() + 1, in.tokens().end());
  if (!pending.empty() && pending[0] == "BINARY") in.fail("binary OFF is not supported");
  const std::size_t needed = header.ndim ? 3 : 2;  // [dim] nv nf (ne optional)
  while (pending.size() < needed) {
    if (!in.next_line()) in.fail("file ends inside the OFF header (no vertex/face counts)");
    pending.insert(pending.end(), in.tokens().begin(), in.tokens().end());
  }
  std::size_t p = 0;
  if (header.ndim) {
    const std::int64_t dim = in.integer(pending[p++], "dimension");
    if (dim != 3) in.fail(fmt::format("nOFF with dimension {} is not supported (only 3)", dim));
  }
  const std::int64_t nv = in.integer(pending[p++], "vertex count");
  const std::int64_t nf = in.integer(pending[p++], "face count");
  if (p < pending.size()) in.integer(pending[p++], "edge count");
  if (p < pending.size()) in.fail(fmt::format("unexpected '{}' after the counts", pending[p]));
  if (nv < 0 || nf < 0) in.fail(fmt::format("negative count in the header ({} vertices, {} faces)", nv, nf));
  // Every vertex and face line takes at least 2 bytes: counts beyond that are lies.
  if (static_cast<std::uint64_t>(nv) + static_cast<std::uint64_t>(nf) > bytes.size() / 2)
    in.fail(fmt::format("header declares {} vertices and {} faces, impossible in a file of {} bytes", nv, nf,
                        bytes.size()));

  RawMesh raw;
  const std::size_t coords = header.homogeneous ? 4 : 3;
  raw.positions.reserve(static_cast<std::size_t>(nv));
  for (std::int64_t i = 0; i < nv; ++i) {
    if (!in.next_line())
      in.fail(fmt::format("file ends after {} of the {} vertices declared in the header", i, nv));
    const auto& t = in.tokens();
    if (t.size() < coords)
      in.fail(fmt::format("vertex {} has {} values, needs {}", i, t.size(), coords));
    Eigen::Vector3d v(in.number(t[0]), in.number(t[1]), in.number(t[2]));
    if (header.homogeneous) v /= in.number(t[3]);  // w = 0 gives a non-finite vertex (dropped)
    raw.positions.push_back(v);
  }
  raw.triangles.reserve(static_cast<std::size_t>(nf));
  for (std::int64_t f = 0; f < nf; ++f) {
    if (!in.next_line())
      in.fail(fmt::format("file ends after {} of the {} faces declared in the header", f, nf));
    const auto& t = in.tokens();
    const std::int64_t k = in.integer(t[0], "corner count");
    if (k < 3) in.fail(fmt::format("face {} has {} corners, needs at least 3", f, k));
    if (static_cast<std::uint64_t>(k) >= t.size())
      in.fail(fmt::format("face {} declares {} corners but the line has {} indices", f, k, t.size() - 1));
    const std::int64_t first = in.integer(t[1], "vertex index");
    std::int64_t prev = in.integer(t[2], "vertex index");
    for (std::size_t c = 3; c <= static_cast<std::size_t>(k); ++c) {
      const std::int64_t cur = in.integer(t[c], "vertex index");
      raw.triangles.push_back({first, prev, cur});
      prev = cur;
    }
  }
  if (in.next_line())
    in.fail(fmt::format("unexpected data after the {} vertices and {} faces declared in the header", nv, nf));
  return raw;
}

}  // namespace jishou::mesh_io_detail
