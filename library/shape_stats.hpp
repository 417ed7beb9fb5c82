// Cheap shape statistics of template meshes: how far a template is from its own mirror images
// (a registration can only lock onto an asymmetric template) and a descriptor to tell shapes apart.
#pragma once
#include <array>

#include "library/mesh.hpp"

namespace jishou {

// Skew lengths (m): the cube root of the largest |third central moment| of the surface (area
// weighted) among the monomials that change sign under the map. Exactly 0 for a surface that the
// map leaves unchanged; a turned head or a tail on one side gives a few % of the size.
struct SymmetryMeasures {
  double mirror_x = 0;     // x -> -x about the centroid (x^3, x y^2, x z^2, x y z)
  double mirror_y = 0;     // y -> -y about the centroid
  double half_turn_z = 0;  // (x, y) -> (-x, -y): half turn about the vertical axis
};
SymmetryMeasures symmetry_measures(const Mesh& mesh);

// Vertex moments after mapping the bounding box to the unit cube: centroid (3), second (6) and
// third (10) central moments. Equal for two meshes that differ by a per-axis scaling and shift.
std::array<double, 19> shape_descriptor(const Mesh& mesh);

}  // namespace jishou
