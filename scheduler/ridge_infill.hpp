// Ridge-rule infill: zou shou the detector missed, placed back as detections where the ridge row
// rule says one must stand. A hip ridge carries the immortal and then the first `grade` beasts of
// the row order, evenly spaced along a straight line; from the detected ones (their types give
// their positions in the row) a robust line fit predicts where each row position lies, and an
// empty position becomes a low-confidence detection of its beast. Registration and acceptance then
// decide, as for any detection: where nothing stands, the fit is rejected with its reason.
#pragma once
#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "library/catalogue.hpp"
#include "scheduler/building_input.hpp"

namespace jishou {

struct RidgeInfillSettings {
  bool enabled = true;
  double link_factor = 2.6;         // zou shou closer than this × the median neighbour distance share a row
  int min_members = 3;              // a row needs this many detections (two distinct positions) to be fitted
  double max_residual = 0.35;       // members must lie within this × the spacing of the fitted line …
  double min_inlier_fraction = 0.75;  // … at least this fraction of them, else the row is left alone
  double occupied = 0.6;            // a position with any detection within this × the spacing is taken
  double confidence = 0.3;          // confidence of an inferred detection (below the rule's threshold)
};

// The detections to add (ids "ridge<R>-<k>": row R, row position k, 0 = the immortal), in a fixed
// order; none when disabled, when the building has no grade, or when no row can be fitted. Each
// added one faces down its row (towards the immortal's end: the beasts' heading); with `facings`,
// so do the fitted rows' inlier members (index into `detections`, heading).
std::vector<Detection> ridge_infill(const std::vector<Detection>& detections, const BuildingInput& building,
                                    const Library& lib, const RidgeInfillSettings& settings = {},
                                    std::vector<std::pair<std::size_t, Eigen::Vector3d>>* facings = nullptr);

}  // namespace jishou
