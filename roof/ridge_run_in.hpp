// The ridge that runs into a component (a wen shou's mouth takes the main ridge): a ridge and the
// slopes beside it are horizontal extrusions, so the cloud repeats their points at the same height
// along the ridge beyond the component's box, while a beast's own points have air there. Masked
// from the crop, they no longer drag its fit or count against its RMS.
#pragma once
#include <Eigen/Core>
#include <optional>
#include <vector>

#include "engine/cloud.hpp"

namespace jishou {

struct RidgeRunInSettings {
  double near_probe_m = 0.15;  // beyond the box's side along the direction, the cloud repeats a point this far …
  double far_probe_m = 0.35;   // … and this far (m), both within the reach
  int directions = 24;         // plan directions tried (every 15°)
  double min_share = 0.05;     // a ridge runs in when the best direction repeats this share of the crop …
  std::size_t min_points = 20; // … and at least this many points
};

struct RidgeRunIn {
  std::optional<Eigen::Vector3d> direction;  // plan unit vector along which the ridge leaves the box; none: no ridge
  std::vector<bool> on_ridge;                // per crop point: repeated along that direction
  std::size_t count = 0;                     // points on the ridge
};

// The ridge running into the box [lo, hi] (survey coordinates) of `crop`, from `around` (the cloud
// about the box, at least far_probe_m + reach_m beyond it; same origin as `crop`). `reach_m`: how
// close a repeat must lie (about the survey spacing).
RidgeRunIn find_ridge_run_in(const Cloud& crop, const Cloud& around, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                             double reach_m, const RidgeRunInSettings& settings = {});

// `crop` without the points on the ridge.
Cloud without_ridge(const Cloud& crop, const RidgeRunIn& ridge);

}  // namespace jishou
