#include "detection/crop.hpp"

#include <algorithm>

namespace jishou {

Cloud crop_region(const Cloud& cloud, const Region& region, const CropSettings& settings) {
  const auto [rlo, rhi] = region.bounds(0);
  const double margin = settings.margin_fraction * (rhi - rlo).maxCoeff() + settings.margin_m;
  auto [lo, hi] = region.bounds(margin);
  if (region.floor_z) lo.z() = std::max(lo.z(), *region.floor_z);
  const Eigen::Vector3f llo = (lo - cloud.origin).cast<float>(), lhi = (hi - cloud.origin).cast<float>();
  Cloud crop;
  crop.origin = cloud.origin;
  for (const auto& p : cloud.points)
    if ((p.array() >= llo.array()).all() && (p.array() <= lhi.array()).all()) crop.points.push_back(p);
  return crop;
}

}  // namespace jishou
