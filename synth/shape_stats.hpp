// Cheap shape statistics of template meshes: how far a template is from its own mirror images
// (a registration can only lock onto an asymmetric template) and a descriptor to tell shapes apart.
#pragma once
#include <array>

#include "library/mesh.hpp"

namespace jishou {

// How far a mesh is from its mirror images: the grid cells (edge `distance`) the surface crosses are
// mapped about the area centroid; a cell mismatches when no crossed cell is or touches the cell of
// its image (so parts more than 2*sqrt(3)*distance away always mismatch, parts within `distance`
// never). Fractions of the crossed cells (~ of the surface) in [0, 1]: 0 for a surface the map
// leaves unchanged, several % for a turned head or a tail on one side.
struct MirrorMismatch {
  double mirror_x = 0;     // x -> -x about the centroid
  double mirror_y = 0;     // y -> -y about the centroid
  double half_turn_z = 0;  // (x, y) -> (-x, -y): half turn about the vertical axis
};
MirrorMismatch mirror_mismatch(const Mesh& mesh, double distance);

// Vertex moments after mapping the bounding box to the unit cube: centroid (3), second (6) and
// third (10) central moments. Equal for two meshes that differ by a per-axis scaling and shift.
std::array<double, 19> shape_descriptor(const Mesh& mesh);

}  // namespace jishou
