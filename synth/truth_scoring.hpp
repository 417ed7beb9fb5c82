// Scores a synthetic building's run against its truth.json: the accuracy of the placements
// (within LoD 300, misplaced, false placements, missed) and, on the photo path, how well the photo
// regions and their types match the true components. Used by the CLI, the tests and perf; the run
// itself only sees the OutcomeScorer interface (detection/outcome.hpp).
#pragma once
#include <filesystem>
#include <memory>
#include <vector>

#include <nlohmann/json.hpp>

#include "detection/outcome.hpp"
#include "synth/truth.hpp"

namespace jishou {

// Accuracy against the truth: placed within the LoD 300 tolerance (same code, RMS over template
// vertices of |T·v − T_true·v| ≤ 0.02 m), misplaced (placed, no such truth within 0.5 m of a true
// component), false placements (placed, no true component within 0.5 m), missed (truth unmatched);
// "placed_errors_m" maps each detection placed within the tolerance to its error (m).
nlohmann::ordered_json accuracy_against_truth(const std::vector<TruthComponent>& truth,
                                              const std::vector<ComponentOutcome>& comps, const MeshLookup& mesh);

// The photo path against the truth: truth components whose centre a region contains, regions
// containing none, and the type check (a wrong type placed although the true class was among the
// detection's top three). When the truth file maps every image box to its true component
// ("image_boxes", as `jishou synth --photos` writes), "goals" measures exactly: of the components
// that got a box, those whose detection (the one holding most of their boxes) has a region
// containing the component's centre, and among them those placed with a wrong class while the true
// class was in the detection's top three. Null when the truth has no components.
nlohmann::ordered_json photo_truth(const std::filesystem::path& truth_file, const std::vector<TruthComponent>& truth,
                                   const nlohmann::ordered_json& report, const std::vector<Detection>& detections,
                                   const std::vector<ComponentOutcome>& outcomes, const Library& lib,
                                   const MeshLookup& mesh);

// The scorer the run calls for a building with a truth file (reads it; DataError naming the file).
std::shared_ptr<const OutcomeScorer> truth_scorer(const std::filesystem::path& truth_file);
// truth_scorer as the run's factory (RunSettings::scorer).
OutcomeScorerFactory truth_scorer_factory();

}  // namespace jishou
