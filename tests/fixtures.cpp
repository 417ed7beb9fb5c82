#include "tests/fixtures.hpp"

#include "library/mesh_io.hpp"
#include "library/sha256.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

namespace jishou::test {

Mesh box_mesh(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, const Eigen::Vector3d& origin) {
  Mesh m;
  m.origin = origin;
  for (int i = 0; i < 8; ++i) m.vertices.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  // Quads (counter-clockwise seen from outside) split into two triangles each.
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.faces.push_back({std::uint32_t(q[0]), std::uint32_t(q[1]), std::uint32_t(q[2])});
    m.faces.push_back({std::uint32_t(q[0]), std::uint32_t(q[2]), std::uint32_t(q[3])});
  }
  return m;
}

Mesh cube_mesh(float h, const Eigen::Vector3d& origin) {
  return box_mesh(Eigen::Vector3f::Constant(-h), Eigen::Vector3f::Constant(h), origin);
}

Mesh template_box(double x, double y, double z) {
  return box_mesh(Eigen::Vector3f(float(-0.5 * x), float(-0.5 * y), 0.0f),
                  Eigen::Vector3f(float(0.5 * x), float(0.5 * y), float(z)));
}

Mesh icosphere_mesh(int levels, float r) {
  const float t = (1.0f + std::sqrt(5.0f)) / 2.0f;
  Mesh m;
  for (const auto& v : {Eigen::Vector3f(-1, t, 0), Eigen::Vector3f(1, t, 0), Eigen::Vector3f(-1, -t, 0),
                        Eigen::Vector3f(1, -t, 0), Eigen::Vector3f(0, -1, t), Eigen::Vector3f(0, 1, t),
                        Eigen::Vector3f(0, -1, -t), Eigen::Vector3f(0, 1, -t), Eigen::Vector3f(t, 0, -1),
                        Eigen::Vector3f(t, 0, 1), Eigen::Vector3f(-t, 0, -1), Eigen::Vector3f(-t, 0, 1)})
    m.vertices.push_back(v.normalized() * r);
  m.faces = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
             {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
             {3, 8, 9},  {4, 9, 5},  {2, 4, 11},  {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (int l = 0; l < levels; ++l) {
    std::vector<std::array<std::uint32_t, 3>> next;
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
    auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
      const auto key = std::minmax(a, b);
      if (auto it = mid.find(key); it != mid.end()) return it->second;
      m.vertices.push_back((m.vertices[a] + m.vertices[b]).normalized() * r);
      return mid[key] = std::uint32_t(m.vertices.size() - 1);
    };
    for (const auto& f : m.faces) {
      const std::uint32_t a = midpoint(f[0], f[1]), b = midpoint(f[1], f[2]), c = midpoint(f[2], f[0]);
      next.insert(next.end(), {{f[0], a, c}, {f[1], b, a}, {f[2], c, b}, {a, b, c}});
    }
    m.faces = std::move(next);
  }
  return m;
}

namespace {
std::string xyz(const Eigen::Vector3d& p) { return fmt::format("{:.17g} {:.17g} {:.17g}", p.x(), p.y(), p.z()); }
}  // namespace

std::string obj_text(const Mesh& m) {
  std::string s;
  for (std::size_t i = 0; i < m.vertices.size(); ++i) s += "v " + xyz(m.vertex(i)) + "\n";
  for (const auto& f : m.faces) s += fmt::format("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
  return s;
}

std::string off_text(const Mesh& m) {
  std::string s = fmt::format("OFF\n{} {} 0\n", m.vertices.size(), m.faces.size());
  for (std::size_t i = 0; i < m.vertices.size(); ++i) s += xyz(m.vertex(i)) + "\n";
  for (const auto& f : m.faces) s += fmt::format("3 {} {} {}\n", f[0], f[1], f[2]);
  return s;
}

std::string stl_ascii_text(const Mesh& m) {
  std::string s = "solid fixture\n";
  for (const auto& f : m.faces) {
    s += "  facet normal 0 0 0\n    outer loop\n";
    for (const std::uint32_t i : f) s += "      vertex " + xyz(m.vertex(i)) + "\n";
    s += "    endloop\n  endfacet\n";
  }
  return s + "endsolid fixture\n";
}

Entry test_entry(const std::string& code, Category c, Beast b, double size_m, const std::string& mesh) {
  Entry e;
  e.code = code;
  e.names = {"test " + code, "ceshi", "测试"};
  e.category = c;
  e.beast = b;
  e.lod = 300;
  e.nominal_size_m = size_m;
  e.proportion_rule = proportion_rule_for(c).id;
  e.location = "ridge";
  e.function = "test";
  e.cultural_note = "none";
  e.mesh = mesh;
  return e;
}

Library write_small_library(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir / "meshes");
  Library lib;
  lib.dir = dir;
  lib.name = "test library";
  struct Item {
    const char* code;
    Category c;
    Beast b;
    Mesh m;
  };
  const Item items[] = {{"SARDEZS01", Category::zou_shou, Beast::dragon, template_box(0.1, 0.08, 0.2)},
                        {"SHRDETS01", Category::tao_shou, Beast::none, template_box(0.42, 0.3, 0.3)},
                        {"SHRTIGT01", Category::other, Beast::none, template_box(0.18, 0.1, 0.1)}};
  for (const auto& it : items) {
    const std::string rel = std::string("meshes/") + it.code + ".ply";
    write_mesh(dir / rel, it.m);
    const auto [lo, hi] = it.m.local_bounds();
    Entry e = test_entry(it.code, it.c, it.b, double((hi - lo).maxCoeff()), rel);
    e.sha256 = sha256_file_hex(dir / rel);
    lib.entries.push_back(e);
  }
  save_library(lib);
  return lib;
}

std::string file_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace jishou::test
