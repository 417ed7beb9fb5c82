// Mesh file dispatch, the common cleaning step, text helpers, and the PLY/GLB writers.
#include "library/mesh_io.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "library/atomic_file.hpp"
#include "library/error.hpp"
#include "library/mesh_io_detail.hpp"
#include "library/ply.hpp"

namespace jishou {
namespace mesh_io_detail {

bool LineReader::next(std::string_view& line) {
  if (pos_ >= text_.size()) return false;
  const std::size_t end = text_.find_first_of("\r\n", pos_);
  ++line_;
  if (end == std::string_view::npos) {
    line = text_.substr(pos_);
    pos_ = text_.size();
    return true;
  }
  line = text_.substr(pos_, end - pos_);
  pos_ = end + 1;
  if (text_[end] == '\r' && pos_ < text_.size() && text_[pos_] == '\n') ++pos_;
  return true;
}

std::string number_problem(std::string_view token, double& value) {
  const NumberStatus s = parse_double(token, value);
  if (s == NumberStatus::out_of_range) return fmt::format("number '{}' is out of range", token);
  if (s != NumberStatus::ok) return fmt::format("expected a number, found '{}'", token);
  return {};
}

bool parse_int(std::string_view token, std::int64_t& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty() || token.front() == '+') return false;
  const char* end = token.data() + token.size();
  const auto result = std::from_chars(token.data(), end, value);
  if (result.ec != std::errc() || result.ptr != end) return false;
  constexpr std::int64_t limit = std::int64_t{1} << 62;
  return value >= -limit && value <= limit;
}

std::string at_line(std::size_t line) { return fmt::format("line {}: ", line); }

Mesh finish_mesh(RawMesh&& raw, const std::string& name, MeshFileInfo* info) {
  const std::size_t n = raw.positions.size();
  std::vector<char> usable(n, 0);
  for (std::size_t i = 0; i < n; ++i) usable[i] = raw.positions[i].allFinite() ? 1 : 0;

  Mesh mesh;
  if (raw.origin_given) {
    mesh.origin = raw.origin;
  } else {
    // Origin rule (see mesh_io.hpp): zero for small coordinates, else the rounded box centre.
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d hi = -lo;
    for (std::size_t i = 0; i < n; ++i) {
      if (!usable[i]) continue;
      lo = lo.cwiseMin(raw.positions[i]);
      hi = hi.cwiseMax(raw.positions[i]);
    }
    if (lo.allFinite() && hi.allFinite() && std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff()) > 1000.0) {
      const Eigen::Vector3d centre = 0.5 * lo + 0.5 * hi;  // halves first: no overflow
      mesh.origin = centre.array().round().matrix();
    }
  }

  // Local float vertices; a vertex that is non-finite, or overflows float, is removed.
  std::vector<std::uint32_t> remap(n, 0);
  mesh.vertices.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!usable[i]) continue;
    const Eigen::Vector3d local = raw.positions[i] - (raw.origin_given ? Eigen::Vector3d::Zero() : mesh.origin);
    const Eigen::Vector3f f = local.cast<float>();
    if (!f.allFinite()) {
      usable[i] = 0;
      continue;
    }
    if (mesh.vertices.size() >= std::numeric_limits<std::uint32_t>::max())
      throw DataError(name, "more than 2^32-1 vertices");
    remap[i] = static_cast<std::uint32_t>(mesh.vertices.size());
    mesh.vertices.push_back(f);
  }

  MeshFileInfo counts;
  counts.triangles_read = raw.triangles.size() + raw.predropped_bad_index;
  counts.dropped_bad_index = raw.predropped_bad_index;
  mesh.faces.reserve(raw.triangles.size());
  const auto nn = static_cast<std::int64_t>(n);
  for (const auto& t : raw.triangles) {
    if (t[0] < 0 || t[1] < 0 || t[2] < 0 || t[0] >= nn || t[1] >= nn || t[2] >= nn) {
      ++counts.dropped_bad_index;
      continue;
    }
    const auto a = static_cast<std::size_t>(t[0]), b = static_cast<std::size_t>(t[1]),
               c = static_cast<std::size_t>(t[2]);
    if (!usable[a] || !usable[b] || !usable[c]) {
      ++counts.dropped_nonfinite;
      continue;
    }
    if (a == b || b == c || a == c) {
      ++counts.dropped_degenerate;
      continue;
    }
    const std::array<std::uint32_t, 3> f{remap[a], remap[b], remap[c]};
    const Eigen::Vector3d p0 = mesh.vertices[f[0]].cast<double>();
    const Eigen::Vector3d cross =
        (mesh.vertices[f[1]].cast<double>() - p0).cross(mesh.vertices[f[2]].cast<double>() - p0);
    if (cross.x() == 0.0 && cross.y() == 0.0 && cross.z() == 0.0) {
      ++counts.dropped_degenerate;
      continue;
    }
    mesh.faces.push_back(f);
  }
  if (mesh.faces.empty())
    throw DataError(name, fmt::format("no usable triangle ({} read: {} with an index out of range, {} "
                                      "with a non-finite corner, {} degenerate)",
                                      counts.triangles_read, counts.dropped_bad_index,
                                      counts.dropped_nonfinite, counts.dropped_degenerate));
  if (info) {
    info->triangles_read = counts.triangles_read;
    info->dropped_bad_index = counts.dropped_bad_index;
    info->dropped_nonfinite = counts.dropped_nonfinite;
    info->dropped_degenerate = counts.dropped_degenerate;
  }
  return mesh;
}

}  // namespace mesh_io_detail

namespace {
using namespace mesh_io_detail;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

RawMesh from_ply(const PlyData& ply) {
  RawMesh raw;
  raw.positions = ply.positions;
  raw.triangles.reserve(ply.faces.size());
  for (const auto& f : ply.faces) raw.triangles.push_back({f[0], f[1], f[2]});
  raw.predropped_bad_index = ply.faces_invalid;
  return raw;
}

Mesh read_any(const std::string& bytes, const std::string& name, const std::string& format,
              const std::filesystem::path* base_dir, MeshFileInfo* info) {
  RawMesh raw;
  std::string variant = format;
  if (format == "stl") {
    raw = parse_stl(bytes, name, &variant);
  } else if (format == "off") {
    raw = parse_off(bytes, name);
  } else if (format == "obj") {
    raw = parse_obj(bytes, name);
  } else if (format == "ply") {
    raw = from_ply(read_ply_bytes(bytes, name));
  } else if (format == "glb" || format == "gltf") {
    raw = parse_gltf(bytes, name, format == "glb", base_dir);
  } else {
    throw UsageError(fmt::format("{}: unsupported mesh format '{}' (expected obj, ply, stl, off, gltf or glb)",
                                 name, format));
  }
  Mesh mesh = finish_mesh(std::move(raw), name, info);
  if (info) info->format = variant;
  return mesh;
}

// Throws UsageError unless `mesh` can be written.
void check_writable(const Mesh& mesh, const std::string& target) {
  if (mesh.faces.empty() || mesh.vertices.empty())
    throw UsageError(fmt::format("{}: cannot write a mesh without triangles", target));
  if (!mesh.origin.allFinite()) throw UsageError(fmt::format("{}: mesh origin is not finite", target));
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i)
    if (!mesh.vertices[i].allFinite())
      throw UsageError(fmt::format("{}: vertex {} is not finite", target, i));
  for (std::size_t i = 0; i < mesh.faces.size(); ++i)
    for (const std::uint32_t v : mesh.faces[i])
      if (v >= mesh.vertices.size())
        throw UsageError(fmt::format("{}: face {} has vertex index {} but the mesh has {} vertices", target,
                                     i, v, mesh.vertices.size()));
}

void append_u32(std::string& out, std::uint32_t v) {
  const char b[4] = {static_cast<char>(v & 0xFF), static_cast<char>((v >> 8) & 0xFF),
                     static_cast<char>((v >> 16) & 0xFF), static_cast<char>((v >> 24) & 0xFF)};
  out.append(b, 4);
}

void append_f32(std::string& out, float f) {
  std::uint32_t bits;
  std::memcpy(&bits, &f, 4);
  append_u32(out, bits);
}

std::string glb_bytes(const Mesh& mesh, const std::string& target) {
  check_writable(mesh, target);
  const std::size_t nv = mesh.vertices.size(), nf = mesh.faces.size();
  if (nv > std::numeric_limits<std::uint32_t>::max() / 12 || nf > std::numeric_limits<std::uint32_t>::max() / 24)
    throw UsageError(fmt::format("{}: mesh too large for one GLB buffer", target));
  const auto [lo, hi] = mesh.local_bounds();
  const std::size_t pos_bytes = 12 * nv, idx_bytes = 12 * nf;

  nlohmann::json node = {{"mesh", 0}};
  if (mesh.origin != Eigen::Vector3d::Zero())
    node["translation"] = {mesh.origin.x(), mesh.origin.y(), mesh.origin.z()};
  const nlohmann::json doc = {
      {"asset", {{"version", "2.0"}, {"generator", "jishou"}}},
      {"scene", 0},
      {"scenes", {{{"nodes", {0}}}}},
      {"nodes", {node}},
      {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}}}, {"indices", 1}, {"mode", 4}}}}}}},
      {"accessors",
       {{{"bufferView", 0},
         {"componentType", 5126},
         {"count", nv},
         {"type", "VEC3"},
         {"min", {double(lo.x()), double(lo.y()), double(lo.z())}},
         {"max", {double(hi.x()), double(hi.y()), double(hi.z())}}},
        {{"bufferView", 1}, {"componentType", 5125}, {"count", 3 * nf}, {"type", "SCALAR"}}}},
      {"bufferViews",
       {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", pos_bytes}, {"target", 34962}},
        {{"buffer", 0}, {"byteOffset", pos_bytes}, {"byteLength", idx_bytes}, {"target", 34963}}}},
      {"buffers", {{{"byteLength", pos_bytes + idx_bytes}}}},
  };
  std::string json = doc.dump();
  while (json.size() % 4 != 0) json.push_back(' ');  // JSON chunk padded with spaces
  const std::size_t bin_size = pos_bytes + idx_bytes;  // multiple of 4 already
  const std::size_t total = 12 + 8 + json.size() + 8 + bin_size;
  if (total > std::numeric_limits<std::uint32_t>::max())
    throw UsageError(fmt::format("{}: mesh too large for GLB (over 4 GiB)", target));

  std::string out;
  out.reserve(total);
  out.append("glTF", 4);
  append_u32(out, 2);
  append_u32(out, static_cast<std::uint32_t>(total));
  append_u32(out, static_cast<std::uint32_t>(json.size()));
  append_u32(out, 0x4E4F534Au);  // "JSON"
  out += json;
  append_u32(out, static_cast<std::uint32_t>(bin_size));
  append_u32(out, 0x004E4942u);  // "BIN\0"
  for (const auto& v : mesh.vertices) {
    append_f32(out, v.x());
    append_f32(out, v.y());
    append_f32(out, v.z());
  }
  for (const auto& f : mesh.faces)
    for (const std::uint32_t i : f) append_u32(out, i);
  return out;
}

}  // namespace

Mesh read_mesh(const std::filesystem::path& path, MeshFileInfo* info) {
  const std::string ext = lower(path.extension().string());
  const std::string format = ext.empty() ? std::string() : ext.substr(1);
  if (format != "stl" && format != "off" && format != "obj" && format != "ply" && format != "glb" && format != "gltf")
    throw UsageError(fmt::format("{}: unsupported mesh file extension '{}' (expected .obj .ply .stl .off .gltf .glb)",
                                 path.string(), ext));
  const std::string bytes = read_file(path);
  const std::filesystem::path base = path.parent_path();
  return read_any(bytes, path.string(), format, &base, info);
}

Mesh read_mesh_bytes(const std::string& bytes, const std::string& name, const std::string& format,
                     MeshFileInfo* info) {
  return read_any(bytes, name, lower(format), nullptr, info);
}

std::string write_glb_bytes(const Mesh& mesh) { return glb_bytes(mesh, "GLB output"); }

void write_mesh(const std::filesystem::path& path, const Mesh& mesh, const MeshWriteSettings& write_settings) {
  const std::string ext = lower(path.extension().string());
  if (ext == ".glb") {
    const std::string bytes = glb_bytes(mesh, path.string());
    write_text_atomic(path, bytes);
  } else if (ext == ".ply") {
    check_writable(mesh, path.string());
    std::vector<Eigen::Vector3d> positions(mesh.vertices.size());
    for (std::size_t i = 0; i < positions.size(); ++i) positions[i] = mesh.vertex(i);
    PlyWriteSettings settings;
    settings.double_positions = mesh.origin != Eigen::Vector3d::Zero();
    settings.comment = write_settings.comment;
    write_ply(path, positions, {}, mesh.faces, settings);
  } else {
    throw UsageError(fmt::format("{}: cannot write mesh format '{}' (expected .ply or .glb)", path.string(), ext));
  }
}

}  // namespace jishou
