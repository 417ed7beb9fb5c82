// The cloud-only stage of a building: fit the roof, check the survey is dense enough for its
// components, and find them by the slot rules. The result carries a typed status and a reason;
// roof_finding_json is what `jishou roof` writes as roof.json.
#pragma once
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "roof/component_finder.hpp"
#include "roof/roof_fit.hpp"

namespace jishou {

struct RoofFinderSettings {
  RoofFitSettings fit;
  ComponentFinderSettings components;
  double smallest_component_m = 0.2;  // the smallest template the library would place here (m)
  double spacing_share = 0.2;         // the survey's median spacing must be at most this share of it
  std::uint64_t seed = 1;             // picks the spacing queries
};

enum class RoofFindingStatus { found, no_roof, too_sparse };
std::string_view to_string(RoofFindingStatus s);  // "found", "no_roof", "too_sparse"

struct RoofFinding {
  RoofFindingStatus status = RoofFindingStatus::no_roof;
  std::string reason;
  RoofFit fit;
  ComponentSearch search;
  double spacing_m = 0;       // median nearest-neighbour spacing of the survey
  double seconds_fit = 0, seconds_components = 0;
};

RoofFinding find_roof(const Cloud& cloud, const RoofFinderSettings& settings = {});

// roof.json: status, reason, roof type and parameters, ridges in survey coordinates, RMS per
// face, the types compared, the rows and grade, anomalies and the components found.
nlohmann::ordered_json roof_finding_json(const RoofFinding& f);

}  // namespace jishou
