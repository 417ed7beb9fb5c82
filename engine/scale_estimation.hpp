// Scale of the template in the scan. The seed's Eq. 1 (ratio of mean distances to the centroid)
// is right for a component alone but 1.4–2× off when the ridge and roof are in the crop, so the
// estimate used downstream is a prior (the library's nominal size) with bounds, and a robust
// variant of Eq. 1 restricted to the scan points near the component.
#pragma once
#include <Eigen/Core>
#include <span>

namespace jishou {

// The seed's Eq. 1: mean |q − q̄| over the scan divided by mean |p − p̄| over the template cloud.
double scale_eq1(std::span<const Eigen::Vector3f> scan, std::span<const Eigen::Vector3f> templ);

struct ScaleSettings {
  double prior = 1.0;      // expected scale template → scan (nominal size / template size)
  double lo = 0.7;         // search bounds, relative to the prior
  double hi = 1.45;
  int robust_rounds = 3;   // re-centre/crop rounds of the robust Eq. 1
};

struct ScaleEstimate {
  double eq1 = 0;          // the seed's Eq. 1 on the whole scan
  double robust = 0;       // Eq. 1 on the scan points within the template's reach of a robust centre
  double lo = 0, hi = 0;   // absolute bounds for the coarse and fine stages
  double initial = 1;      // the value the pipeline starts from (robust, clamped into [lo, hi])
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // robust centre of the component in the scan
};

// Eq. 1 and its robust variant: the scan centre is moved to the medoid-like centre of the points
// within prior·(template radius) and the ratio recomputed on those points only.
ScaleEstimate estimate_scale(std::span<const Eigen::Vector3f> scan, std::span<const Eigen::Vector3f> templ,
                             const ScaleSettings& settings);

}  // namespace jishou
