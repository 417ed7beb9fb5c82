// Registration cases (shared/bench/FORMAT.md layout) cut from a synthetic building: for each
// detection whose type is the true component it covers, the run's crop (scan.ply), the library
// template at its nominal size (template.ply) and the true pose (case.json). Registration can then
// be tuned and diagnosed on the run's own crops (`jishou bench-gen --from-building`).
#pragma once
#include <filesystem>
#include <string>

#include "library/catalogue.hpp"
#include "detection/crop.hpp"

namespace jishou {

struct BuildingCasesReport {
  std::size_t cases = 0;    // case folders written
  std::size_t skipped = 0;  // detections with no true component of their type inside the crop
};

// What a synthetic building folder gives for cutting cases (building.toml's files, absolute).
struct BuildingCaseInputs {
  std::string id;                      // the building id (case names start with it)
  std::filesystem::path cloud, detections, truth;
};

// Writes OUT/<building id>_<detection id>_<code>/ for each detection. DataError names the file.
BuildingCasesReport write_building_cases(const Library& lib, const BuildingCaseInputs& b,
                                         const std::filesystem::path& out, const CropSettings& crop = {});

}  // namespace jishou
