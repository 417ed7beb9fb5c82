// Wavefront OBJ reader on tinyobjloader (double build), with the checks tinyobjloader lacks:
// it reads "nan", "inf" and garbage coordinates as 0, lets int indices overflow, wraps polygons
// over 255 corners and keeps out-of-range or negative indices (e.g. "f -5 -6 -7" with 3 vertices).
// So a pre-pass parses every "v" line itself (those values are used) and checks the syntax of
// every "f" line; tinyobjloader resolves groups and relative indices; every index is range-checked.
#include <cstring>

#include <fmt/format.h>
#include <tiny_obj_loader.h>

#include "library/error.hpp"
#include "library/mesh_io_detail.hpp"

namespace jishou::mesh_io_detail {
namespace {

// Tokens separated by space and tab only, as tinyobjloader splits them.
void split_obj(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
}

// A face corner "v", "v/t", "v//n" or "v/t/n": each present part a non-zero integer that
// fits tinyobjloader's int (at most 9 digits).
bool valid_corner(std::string_view corner) {
  int part = 0;
  std::size_t start = 0;
  for (;;) {
    const std::size_t slash = corner.find('/', start);
    const std::string_view p = corner.substr(start, slash == std::string_view::npos ? std::string_view::npos : slash - start);
    const bool may_be_empty = part > 0;  // only "v" is required
    if (p.empty()) {
      if (!may_be_empty) return false;
    } else {
      std::string_view digits = p;
      if (digits.front() == '-' || digits.front() == '+') digits.remove_prefix(1);
      if (digits.empty() || digits.size() > 9) return false;
      for (const char c : digits)
        if (c < '0' || c > '9') return false;
      if (digits.find_first_not_of('0') == std::string_view::npos) return false;  // 0 is no OBJ index
    }
    if (slash == std::string_view::npos) return true;
    if (++part > 2) return false;
    start = slash + 1;
  }
}

}  // namespace

RawMesh parse_obj(const std::string& bytes, const std::string& name) {
  if (bytes.empty()) throw DataError(name, "empty file");
  if (bytes.find('\0') != std::string::npos) throw DataError(name, "binary data (NUL byte) in an OBJ file");

  RawMesh raw;
  LineReader lines(bytes);
  std::string_view line;
  std::vector<std::string_view> tok;
  while (lines.next(line)) {
    const std::size_t first = line.find_first_not_of(" \t");
    if (first == std::string_view::npos || line.size() < first + 2) continue;
    const char kind = line[first];
    if ((kind != 'v' && kind != 'f') || (line[first + 1] != ' ' && line[first + 1] != '\t')) continue;
    split_obj(line.substr(first + 2), tok);
    const std::string where = at_line(lines.line_number());
    if (kind == 'v') {
      if (tok.size() < 3) throw DataError(name, where + fmt::format("vertex has {} coordinates, needs 3", tok.size()));
      Eigen::Vector3d v;
      for (int k = 0; k < 3; ++k) {
        const std::string_view t = tok[static_cast<std::size_t>(k)];
        if (const std::string problem = number_problem(t, v[k]); !problem.empty()) throw DataError(name, where + problem);
      }
      raw.positions.push_back(v);
    } else {
      if (tok.size() < 3) throw DataError(name, where + fmt::format("face has {} corners, needs at least 3", tok.size()));
      if (tok.size() > 255)
        throw DataError(name, where + fmt::format("face has {} corners (at most 255 supported)", tok.size()));
      for (const std::string_view c : tok)
        if (!valid_corner(c))
          throw DataError(name, where + fmt::format("bad face corner '{}' (expected v, v/t, v//n or v/t/n with "
                                                    "non-zero indices of at most 9 digits)",
                                                    std::string(c.substr(0, 40))));
    }
  }

  tinyobj::ObjReaderConfig config;
  config.triangulate = false;  // fan-triangulated below, so every polygon is split the same way
  config.vertex_color = false;
  tinyobj::ObjReader reader;
  bool ok = false;
  try {
    ok = reader.ParseFromString(bytes, std::string(), config);
  } catch (const std::exception& e) {
    throw DataError(name, std::string("OBJ parse error (tinyobjloader threw): ") + e.what());
  }
  if (!ok) {
    std::string err = reader.Error();
    while (!err.empty() && (err.back() == '\n' || err.back() == '\r')) err.pop_back();
    throw DataError(name, "OBJ parse error: " + err);
  }
  const tinyobj::attrib_t& attrib = reader.GetAttrib();
  if (attrib.vertices.size() != 3 * raw.positions.size())
    throw DataError(name, fmt::format("OBJ vertex lines are ambiguous ({} found, tinyobjloader read {})",
                                      raw.positions.size(), attrib.vertices.size() / 3));

  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    const auto& indices = shape.mesh.indices;
    std::size_t offset = 0;
    for (const unsigned char corners : shape.mesh.num_face_vertices) {
      if (corners < 3 || offset + corners > indices.size())
        throw DataError(name, fmt::format("OBJ face table of shape '{}' is inconsistent", shape.name));
      const std::int64_t first = indices[offset].vertex_index;
      for (std::size_t c = 1; c + 1 < corners; ++c)
        raw.triangles.push_back({first, indices[offset + c].vertex_index, indices[offset + c + 1].vertex_index});
      offset += corners;
    }
    if (offset != indices.size())
      throw DataError(name, fmt::format("OBJ face table of shape '{}' is inconsistent", shape.name));
  }
  return raw;
}

}  // namespace jishou::mesh_io_detail
