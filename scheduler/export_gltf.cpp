#include "scheduler/export_gltf.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace jishou {
using Eigen::Vector3d;
using Eigen::Vector3f;

namespace {

constexpr double kHalfSqrt2 = 0.70710678118654752;  // the root's −90° turn about x: z up → y up
constexpr int kFloat = 5126, kUnsignedInt = 5125, kUnsignedByte = 5121;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;
constexpr int kModePoints = 0, kModeTriangles = 4;
enum Material { kPlaced = 0, kRejected = 1, kRoofMaterial = 2, kScanMaterial = 3 };

// Area-weighted vertex normals of a mesh (unit; +z where a vertex has no face with area).
std::vector<Vector3f> vertex_normals(const Mesh& m) {
  std::vector<Vector3d> n(m.vertices.size(), Vector3d::Zero());
  for (const auto& f : m.faces) {
    const Vector3d a = m.vertices[f[0]].cast<double>(), b = m.vertices[f[1]].cast<double>(), c = m.vertices[f[2]].cast<double>();
    const Vector3d w = (b - a).cross(c - a);  // |w| = twice the area
    for (int k = 0; k < 3; ++k) n[f[std::size_t(k)]] += w;
  }
  std::vector<Vector3f> out(n.size());
  for (std::size_t i = 0; i < n.size(); ++i) {
    const double len = n[i].norm();
    out[i] = len > 0 ? Vector3f((n[i] / len).cast<float>()) : Vector3f(Vector3f::UnitZ());
  }
  return out;
}

// The JSON arrays and the binary chunk of a GLB under construction.
struct GlbBuilder {
  std::string bin;
  nlohmann::json meshes = nlohmann::json::array(), accessors = nlohmann::json::array(),
                 views = nlohmann::json::array(), nodes = nlohmann::json::array();

  void pad4() {
    while (bin.size() % 4) bin.push_back('\0');
  }
  // A buffer view over `bytes` appended to the binary chunk; its index.
  int view(const void* bytes, std::size_t length, int target) {
    pad4();
    const std::size_t off = bin.size();
    bin.append(static_cast<const char*>(bytes), length);
    views.push_back({{"buffer", 0}, {"byteOffset", off}, {"byteLength", length}, {"target", target}});
    return int(views.size()) - 1;
  }
  int vec3_accessor(const std::vector<Vector3f>& v, bool bounds) {
    nlohmann::json a = {{"bufferView", view(v.data(), 12 * v.size(), kArrayBuffer)},
                        {"componentType", kFloat}, {"count", v.size()}, {"type", "VEC3"}};
    if (bounds) {
      Vector3f lo = Vector3f::Constant(INFINITY), hi = -lo;
      for (const auto& p : v) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
      a["min"] = {lo.x(), lo.y(), lo.z()};
      a["max"] = {hi.x(), hi.y(), hi.z()};
    }
    accessors.push_back(a);
    return int(accessors.size()) - 1;
  }
  // A triangle mesh (positions shifted by −`shift`, so its floats stay small) with normals.
  int add_mesh(const Mesh& m, const std::string& name, int material, const Vector3d& shift) {
    std::vector<Vector3f> pos(m.vertices.size());
    for (std::size_t i = 0; i < pos.size(); ++i) pos[i] = (m.vertex(i) - shift).cast<float>();
    const int p = vec3_accessor(pos, true), n = vec3_accessor(vertex_normals(m), false);
    accessors.push_back({{"bufferView", view(m.faces.data(), 12 * m.faces.size(), kElementArrayBuffer)},
                         {"componentType", kUnsignedInt}, {"count", 3 * m.faces.size()}, {"type", "SCALAR"}});
    const int idx = int(accessors.size()) - 1;
    meshes.push_back({{"name", name},
                      {"primitives", {{{"attributes", {{"POSITION", p}, {"NORMAL", n}}}, {"indices", idx},
                                       {"mode", kModeTriangles}, {"material", material}}}}});
    return int(meshes.size()) - 1;
  }
  int add_node(nlohmann::json node) {
    nodes.push_back(std::move(node));
    return int(nodes.size()) - 1;
  }
};

nlohmann::json material(const char* name, double r, double g, double b, bool double_sided) {
  return {{"name", name},
          {"doubleSided", double_sided},
          {"pbrMetallicRoughness", {{"baseColorFactor", {r, g, b, 1.0}}, {"metallicFactor", 0.0}, {"roughnessFactor", 0.8}}}};
}

// The fits drawn: placed and rejected components with a pose, one mesh per (code, status).
int add_components(GlbBuilder& g, const ExportBuilding& b) {
  std::vector<std::pair<std::string, int>> keys;  // (code, material) → mesh, first use order sorted below
  for (const auto& c : b.components)
    if (c.has_pose && c.status != ComponentStatus::skipped)
      keys.push_back({c.code, c.status == ComponentStatus::placed ? kPlaced : kRejected});
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  std::vector<int> mesh_of(keys.size());
  for (std::size_t k = 0; k < keys.size(); ++k)
    mesh_of[k] = g.add_mesh(b.mesh(keys[k].first), keys[k].second == kPlaced ? keys[k].first : keys[k].first + " (rejected)",
                            keys[k].second, Vector3d::Zero());
  nlohmann::json children = nlohmann::json::array();
  for (const auto& c : b.components) {
    if (!c.has_pose || c.status == ComponentStatus::skipped) continue;
    const std::pair<std::string, int> key{c.code, c.status == ComponentStatus::placed ? kPlaced : kRejected};
    const std::size_t k = std::size_t(std::lower_bound(keys.begin(), keys.end(), key) - keys.begin());
    const Eigen::Matrix4d L = local_transform(c, b.offset);
    nlohmann::json mat = nlohmann::json::array();
    for (int col = 0; col < 4; ++col)
      for (int r = 0; r < 4; ++r) mat.push_back(L(r, col));  // glTF: column-major
    children.push_back(g.add_node({{"name", fmt::format("{} {}", c.detection, c.code)}, {"mesh", mesh_of[k]},
                                   {"matrix", mat}, {"extras", component_attributes(b, c)}}));
  }
  nlohmann::json group = {{"name", "components"}};
  if (!children.empty()) group["children"] = children;
  return g.add_node(group);
}

// The scan as points (every k-th, at most `max_points`), grey by height, in the local frame.
int add_scan(GlbBuilder& g, const Cloud& scan, std::size_t max_points, const Vector3d& offset) {
  const std::size_t step = std::max<std::size_t>(1, (scan.size() + max_points - 1) / std::max<std::size_t>(1, max_points));
  std::vector<Vector3f> pos;
  for (std::size_t i = 0; i < scan.size(); i += step) pos.push_back((scan.point(i) - offset).cast<float>());
  float zlo = INFINITY, zhi = -INFINITY;
  for (const auto& p : pos) zlo = std::min(zlo, p.z()), zhi = std::max(zhi, p.z());
  std::vector<std::uint8_t> rgba(4 * pos.size());
  for (std::size_t i = 0; i < pos.size(); ++i) {
    const double t = zhi > zlo ? (pos[i].z() - zlo) / (zhi - zlo) : 0.5;
    const auto grey = std::uint8_t(std::lround(90 + 140 * t));
    rgba[4 * i] = rgba[4 * i + 1] = rgba[4 * i + 2] = grey;
    rgba[4 * i + 3] = 255;
  }
  const int p = g.vec3_accessor(pos, true);
  g.accessors.push_back({{"bufferView", g.view(rgba.data(), rgba.size(), kArrayBuffer)}, {"componentType", kUnsignedByte},
                         {"normalized", true}, {"count", pos.size()}, {"type", "VEC4"}});
  const int col = int(g.accessors.size()) - 1;
  g.meshes.push_back({{"name", "scan"},
                      {"primitives", {{{"attributes", {{"POSITION", p}, {"COLOR_0", col}}}, {"mode", kModePoints},
                                       {"material", kScanMaterial}}}}});
  return g.add_node({{"name", "scan"}, {"mesh", int(g.meshes.size()) - 1},
                     {"extras", {{"points", pos.size()}, {"of", scan.size()}, {"every", step}}}});
}

std::string glb_container(std::string json, std::string bin) {
  while (json.size() % 4) json.push_back(' ');
  while (bin.size() % 4) bin.push_back('\0');
  std::string out;
  auto u32 = [&](std::uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };
  const std::uint32_t total = 12 + 8 + std::uint32_t(json.size()) + (bin.empty() ? 0 : 8 + std::uint32_t(bin.size()));
  u32(0x46546C67);  // "glTF"
  u32(2);
  u32(total);
  u32(std::uint32_t(json.size()));
  u32(0x4E4F534A);  // "JSON"
  out += json;
  if (!bin.empty()) {
    u32(std::uint32_t(bin.size()));
    u32(0x004E4942);  // "BIN\0"
    out += bin;
  }
  return out;
}

}  // namespace

std::string roof_glb(const ExportBuilding& b, const GltfSettings& s) {
  GlbBuilder g;
  const nlohmann::json off = {b.offset.x(), b.offset.y(), b.offset.z()};
  g.add_node({{"name", "jishou"},
              {"rotation", {-kHalfSqrt2, 0.0, 0.0, kHalfSqrt2}},
              {"extras", {{"building", b.id}, {"name", b.name}, {"survey_offset", off}, {"crs", b.crs},
                          {"frame", "this node turns the z-up survey frame y-up; beneath it metres in the local "
                                    "frame: survey coordinates = local + survey_offset"}}}});
  nlohmann::json children = nlohmann::json::array({add_components(g, b)});
  if (b.roof_body && !b.roof_body->faces.empty())
    children.push_back(g.add_node({{"name", "roof"}, {"mesh", g.add_mesh(*b.roof_body, "roof", kRoofMaterial, b.offset)},
                                   {"extras", {{"kind", "fitted roof body"}, {"form", b.roof_form}, {"roof_type", b.roof_type}}}}));
  if (s.scan && !s.scan->empty()) children.push_back(add_scan(g, *s.scan, s.scan_max_points, b.offset));
  g.nodes[0]["children"] = children;
  nlohmann::ordered_json j;
  j["asset"] = {{"version", "2.0"}, {"generator", "jishou run"}};
  j["scene"] = 0;
  j["scenes"] = nlohmann::json::array({{{"name", b.id}, {"nodes", {0}}}});
  j["nodes"] = g.nodes;
  j["materials"] = nlohmann::json::array({material("placed", 0.30, 0.72, 0.32, false), material("rejected", 0.88, 0.22, 0.18, false),
                                          material("roof", 0.62, 0.38, 0.26, true), material("scan", 1.0, 1.0, 1.0, false)});
  if (!g.meshes.empty()) {
    j["meshes"] = g.meshes;
    j["accessors"] = g.accessors;
    j["bufferViews"] = g.views;
    g.pad4();
    j["buffers"] = nlohmann::json::array({{{"byteLength", g.bin.size()}}});
  }
  return glb_container(j.dump(), std::move(g.bin));
}

}  // namespace jishou
