// The scan points a detection's registration sees: its region grown by a margin (the run's crop).
#pragma once
#include "engine/cloud.hpp"
#include "detection/detections.hpp"

namespace jishou {

struct CropSettings {
  double margin_fraction = 0.2;  // the region grown by this × its largest extent …
  double margin_m = 0.05;        // … plus this (m)
};

// Points of `cloud` inside the grown region's axis-aligned bounds and not below its floor, where
// it has one (same origin as `cloud`).
Cloud crop_region(const Cloud& cloud, const Region& region, const CropSettings& settings);

}  // namespace jishou
