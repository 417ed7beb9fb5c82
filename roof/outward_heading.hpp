// The heading a component at a roof's edge faces — a tile end on an eave or at a ridge's end:
// away from the roof beside it, read from the survey cloud around it (the roof rises behind an
// eave and runs on behind a ridge end; in front of them is air, with walls and ground far below).
#pragma once
#include <Eigen/Core>
#include <cstddef>
#include <optional>

#include "engine/cloud.hpp"

namespace jishou {

struct OutwardSettings {
  double inner_m = 0.3;          // roof points this far (plan) from the component's centre …
  double outer_m = 1.5;          // … to this far count (m)
  double below_m = 0.3;          // from this far under its centre …
  double above_m = 1.5;          // … to this far over it (m)
  double min_resultant = 0.35;   // the mean of the unit plan directions to them is at least this long
  std::size_t min_points = 30;   // and they are at least this many
};

// Horizontal unit heading out of the roof at `centre` (survey coordinates); none where the roof
// around it lies on no one side (a finial, the middle of a slope) or too little of it was seen.
std::optional<Eigen::Vector3d> outward_heading(const Cloud& cloud, const Eigen::Vector3d& centre, const OutwardSettings& st = {});

}  // namespace jishou
