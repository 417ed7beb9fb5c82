// The fitted roof as a mesh (the body a viewer shows under the placed components): the height
// field sampled on a grid over the eave rectangles, cells split where a crease runs through them.
#pragma once
#include "library/mesh.hpp"
#include "roof/roof_model.hpp"

namespace jishou {

// Triangles of the roof top every `step` m; `origin` = the mesh's origin (survey coordinates), so
// its float vertices stay small.
Mesh roof_body_mesh(const RoofModel& m, const Eigen::Vector3d& origin, double step = 0.25);

}  // namespace jishou
