// Meshes and small helpers shared by the tests and the benchmarks (built as jishou_fixtures).
// Geometry is exact in float32, so tests can assert areas and extents tightly.
#pragma once
#include <Eigen/Core>
#include <filesystem>
#include <string>

#include "library/catalogue.hpp"
#include "library/mesh.hpp"

namespace jishou::test {

// Closed axis-aligned box [lo, hi] (local float vertices; `origin` added as the mesh origin):
// 8 vertices (vertex i takes hi.x when bit 0 of i is set, hi.y bit 1, hi.z bit 2) and 12
// triangles with outward (v1-v0)x(v2-v0) normals.
Mesh box_mesh(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi,
              const Eigen::Vector3d& origin = Eigen::Vector3d::Zero());
// Cube [-h, h]^3 around `origin`.
Mesh cube_mesh(float h = 0.5f, const Eigen::Vector3d& origin = Eigen::Vector3d::Zero());
// A template-frame box: x by y by z metres, centred in x and y, base at z = 0.
Mesh template_box(double x, double y, double z);
// Icosphere of radius r: the unit icosahedron subdivided `levels` times (20 * 4^levels
// triangles), every vertex on the sphere, outward winding.
Mesh icosphere_mesh(int levels, float r = 1.0f);

// The mesh as text files of other formats, full coordinates at 17 significant digits (read back
// exactly): OBJ (v/f, 1-based), OFF, ASCII STL (one facet per triangle, zero normals).
std::string obj_text(const Mesh& m);
std::string off_text(const Mesh& m);
std::string stl_ascii_text(const Mesh& m);

// A catalogue entry with test names and fields, complete but for sha256.
Entry test_entry(const std::string& code, Category c, Beast b, double size_m, const std::string& mesh);
// Writes a library of three template boxes that keep their rules into `dir` (created): SARDEZS01
// (zou shou dragon, 0.1 x 0.08 x 0.2 m), SHRDETS01 (tao shou, 0.42 x 0.3 x 0.3 m) and SHRTIGT01
// (tile end, 0.18 x 0.1 x 0.1 m), meshes as float binary PLY; returns it as saved.
Library write_small_library(const std::filesystem::path& dir);

// The whole file as bytes ("" when it cannot be opened).
std::string file_bytes(const std::filesystem::path& p);

}  // namespace jishou::test
