// Resolves a `--template` argument: a mesh file path, or a library code looked up in `--library`
// (default: the starter library). Gives the mesh and what the library says about it.
#pragma once
#include <Eigen/Core>
#include <optional>
#include <string>

#include "library/mesh.hpp"

namespace jishou::cli {

struct TemplateSource {
  Mesh mesh;
  std::string label;                      // the path or the code
  double scale_prior = 1.0;               // nominal size / mesh size (1 for a bare mesh file)
  double tolerance_m = 0;                 // LoD tolerance from the catalogue (0: not known)
  std::optional<Eigen::Vector3d> up_axis; // from the catalogue
};

TemplateSource resolve_template(const std::string& arg, const std::string& library_dir);

}  // namespace jishou::cli
