// The top surface of a survey cloud on a plan grid (what a roof fit sees from above): per cell
// the top height, each point marked when it lies in its cell's top layer, the ground level; and
// the roof region, the largest connected patch of tops standing clear of the ground.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "engine/cloud.hpp"

namespace jishou {

struct TopSurface {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // survey coordinates of local (0, 0, 0)
  double x0 = 0, y0 = 0, cell = 0.25;                // grid corner (local) and cell size (m)
  int nx = 0, ny = 0;
  std::vector<float> top;                 // per cell (row-major, y then x): top height (local m), NaN empty
  std::vector<Eigen::Vector3d> points;    // every cloud point, local (double)
  std::vector<std::uint8_t> in_top;       // per point: within the top layer of its cell
  double ground_z = 0;                    // local z of the ground: 1st percentile of the points
  int cell_of(const Eigen::Vector3d& p) const;  // −1 outside the grid
};

// Grid of `cell` m; a cell's top is its second-highest point (one stray return does not lift
// it); a point is in the top layer when it lies at most `top_layer` m below that top.
TopSurface top_surface(const Cloud& cloud, double cell, double top_layer);

// Cells of tree crowns (and bushes): blobs of rough tops (off their neighbourhood's plane) wider
// than a ridge or a beast.
std::vector<std::uint8_t> vegetation_cells(const TopSurface& top);

struct RoofRegion {
  bool found = false;
  std::string reason;                     // what was found instead when not
  std::vector<int> cells;                 // grid cells of the region
  std::vector<Eigen::Vector3d> top_points;  // top-layer points in those cells (local)
  double area_m2 = 0, height_m = 0;       // its area and its highest top over the ground
};

// The largest 8-connected patch of cells whose top stands `min_height` m over the ground, crowns
// left out; not found when none does or the patch is smaller than `min_area` m².
RoofRegion roof_region(const TopSurface& top, double min_height, double min_area);

}  // namespace jishou
