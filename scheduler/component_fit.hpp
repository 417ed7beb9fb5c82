// One detection of a building through the run's chain: its candidate types, the crop, the
// registration of each type the confidence rule asks for (templates from the store), the
// proportion check, and the outcome — always with a status and a reason, never just a pose.
#pragma once
#include <string>
#include <vector>

#include "detection/outcome.hpp"
#include "detection/confidence_rule.hpp"
#include "engine/acceptance.hpp"
#include "engine/cloud.hpp"
#include "scheduler/building_input.hpp"
#include "scheduler/run.hpp"
#include "scheduler/template_store.hpp"

namespace jishou {

// Scan points a crop needs before registration is tried.
inline constexpr std::size_t kMinCropPoints = 30;
// Nearest-neighbour queries the crop's median spacing is estimated from.
inline constexpr std::size_t kSpacingQueries = 2000;

// Candidate codes of a detection: codes as given (when in the library); a class label becomes the
// library's codes of that class on the nearest roof type, each with the label's confidence and the
// label as its type (the confidence rule then treats the variants as one type). Zou shou beyond
// the building's grade are ruled out (the row holds the immortal and the first `grade` beasts).
// What could not become a candidate is appended to `unknown` with why.
std::vector<Candidate> candidates_for(const Detection& d, const Library& lib, const std::string& roof, int grade,
                                      std::vector<std::string>& unknown);

// The building a component belongs to, as loaded: the cloud is null when loading failed.
struct LoadedBuilding {
  const BuildingInput& input;
  const Cloud* cloud = nullptr;
  const std::string& load_error;
};

// What the building tells a fit beyond its crop.
struct FitPriors {
  double size_grade = 0;   // > 0: the scale held to nominal × this, within ×/÷ (1 ± grade_band)
  double grade_band = 0.05;
};

// Fits detection `index` of the building (seeded by the run seed, building id and detection id).
ComponentOutcome fit_component(const LoadedBuilding& b, const Detection& d, int index, const RunSettings& st,
                               const Library& lib, TemplateStore& store, const FitPriors& priors = {});

}  // namespace jishou
