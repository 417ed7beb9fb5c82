// The eave rectangle(s) of a roof region: orientation from the region's minimum-area rectangle,
// refined with robust line fits to the outermost top points along each side; on double-eave
// roofs the upper eave from the height step over the lower skirt, found on every side.
#pragma once
#include <Eigen/Core>

#include "roof/top_surface.hpp"

namespace jishou {

struct Footprint {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();  // local plan coordinates of the frame origin
  double axis = 0;                                   // +u (the long side) from local +x (rad)
  Eigen::Vector2d outer_half = Eigen::Vector2d::Zero();  // outer eave rectangle half sizes (u, v)
  Eigen::Vector2d upper_half = Eigen::Vector2d::Zero();  // upper eave (= outer on a single eave)
  bool double_eave = false;                          // an upper eave step was found on all four sides
};

// The footprint of the region; with `axis_from`, its axis is kept (and its centre and outer half
// sizes are the start): only the eave edges are measured.
Footprint footprint(const TopSurface& top, const RoofRegion& region, double min_step_m, const Footprint* axis_from = nullptr);

}  // namespace jishou
