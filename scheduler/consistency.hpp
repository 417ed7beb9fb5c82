// Building-level consistency of the placements: the glazed components of one building are made in
// one size grade (样) and surveyed alike, so a placed component whose template surface the scan
// supports far less than the others of its kind in the building, or whose size is far from
// theirs, is not trusted: it becomes "rejected" with the reason. Applied after every component of
// a building is registered; idempotent (rows it rejected are judged again with the others).
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "library/catalogue.hpp"
#include "scheduler/outputs.hpp"

namespace jishou {

struct ConsistencySettings {
  bool enabled = true;
  int min_members = 4;            // kinds (category; other components by name) with fewer placed are not judged
  double min_coverage_ratio = 0.5;  // coverage below this × the kind's median → rejected
  double max_size_ratio = 1.25;   // size (scale over its nominal prior) beyond ×/÷ this of the median → rejected
};

// `scale_prior(code)`: the template's nominal scale (nominal size / mesh extent). Returns the
// indices of `comps` whose status it changed.
std::vector<std::size_t> check_consistency(std::vector<ComponentOutcome>& comps, const Library& lib,
                                           const std::function<double(const std::string&)>& scale_prior,
                                           const ConsistencySettings& settings = {});

// The reason prefix of a row this check rejected.
inline constexpr const char* kConsistencyReason = "building consistency: ";

}  // namespace jishou
