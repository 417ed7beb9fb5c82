// The synthetic building's scene mesh and the pieces it is built from: tiled slopes, boxes, ridge
// solids cut into segments (so that a roof deformation bends them), placed template meshes, and
// the survey's clutter (trees, grass tufts on the tiles). Building-local frame, metres.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "library/mesh.hpp"
#include "library/random.hpp"

namespace jishou::synth_detail {

struct SceneMesh {
  Mesh mesh;  // building-local frame: centre of the footprint at the origin, ground z = 0
  std::uint32_t add_vertex(const Eigen::Vector3d& p);
  void tri(std::uint32_t a, std::uint32_t b, std::uint32_t c) { mesh.faces.push_back({a, b, c}); }
  std::uint32_t vertex_count() const { return std::uint32_t(mesh.vertices.size()); }
};

// A convex planar polygon (std::logic_error if not) as a tiled fan: cover-tile rolls (a sinusoid
// of `amplitude` and `period`, m) run down the fall line.
void add_slope(SceneMesh& s, const std::vector<Eigen::Vector3d>& poly, double amplitude = 0.02, double period = 0.3);
// A box [lo, hi] in the frame (R, t).
void add_box(SceneMesh& s, const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const Eigen::Vector3d& lo,
             const Eigen::Vector3d& hi);
// A ridge solid from a to b (width, from `below` under the centreline to `height` over it, `up`
// its cross-section up), cut into boxes no longer than `segment` m.
void add_ridge_solid(SceneMesh& s, const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& up,
                     double width, double below, double height, double segment = 0.5);
// A template mesh placed by T (template → building-local).
void add_mesh(SceneMesh& s, const Mesh& m, const Eigen::Matrix4d& T);
// A tree at `foot` (ground): a trunk and a porous crown of leaf triangles (the survey sees through
// it in places, as it does through real crowns).
void add_tree(SceneMesh& s, const Eigen::Vector3d& foot, double height, double crown_radius, CounterRng& rng);
// A tuft of grass or a small bush growing on the tiles at `base` (radius m).
void add_tuft(SceneMesh& s, const Eigen::Vector3d& base, double radius, CounterRng& rng);

}  // namespace jishou::synth_detail
