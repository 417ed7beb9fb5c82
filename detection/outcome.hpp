// What happened to one detection in a run (placed, rejected or skipped, with its fit), its JSON
// row (placements.json, the ledger), and the interface that scores a building's outcomes against a
// known truth: synthetic buildings only (synth/truth_scoring.hpp implements it; the run calls it
// when its caller gives one, so no production room depends on the synthetic code).
#pragma once
#include <Eigen/Core>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "detection/detections.hpp"
#include "library/mesh.hpp"

namespace jishou {

// A component's fate in a run: placed (accepted within its LoD), rejected (fitted, not accepted)
// or skipped (not fitted: no candidate, too few points, the building not loaded).
enum class ComponentStatus { placed, rejected, skipped };
const char* to_string(ComponentStatus s);
// The status named `text`; nullopt for any other word.
std::optional<ComponentStatus> parse_component_status(std::string_view text);
// In JSON a status is its word (never its number).
NLOHMANN_JSON_SERIALIZE_ENUM(ComponentStatus, {{ComponentStatus::placed, "placed"},
                                               {ComponentStatus::rejected, "rejected"},
                                               {ComponentStatus::skipped, "skipped"}})

// What happened to one detection.
struct ComponentOutcome {
  int index = 0;                 // position in the detections file
  std::string detection;         // detection id
  std::string code;              // the type placed, else the best type tried, else the top candidate
  std::string cls;               // detector class label of `code` (catalogue), or the entry's pinyin
  double confidence = 0;         // detector confidence of `code`
  ComponentStatus status = ComponentStatus::skipped;
  std::string reason;
  bool has_pose = false;         // T is a fit (placed, or the best rejected fit)
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();  // template → world, full survey coordinates
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();  // per-axis scale
  double rms_m = 0, coverage = 0;
  int lod = 0;                   // highest LoD whose tolerance the fit meets (placed only; 0 otherwise)
  std::vector<std::string> tried;  // codes registered, in order
  std::size_t crop_points = 0;   // scan points in the cropped region
  // A refit at the building's size grade (scheduler/size_grade.hpp): the grade, and the first
  // fit's status and scale (what the grade is estimated from, so that a replay estimates it alike).
  double refit_grade = 0;        // 0: the first fit stands
  ComponentStatus first_status = ComponentStatus::skipped;
  Eigen::Vector3d first_scale = Eigen::Vector3d::Ones();
};

nlohmann::ordered_json outcome_to_json(const ComponentOutcome& c);
// Inverse of outcome_to_json (bit-exact doubles); DataError naming `where` on a malformed row.
ComponentOutcome outcome_from_json(const nlohmann::json& j, const std::string& where);

using MeshLookup = std::function<const Mesh&(const std::string& code)>;

// Scores one building's outcomes against its truth (made once per building from its truth file).
class OutcomeScorer {
 public:
  virtual ~OutcomeScorer() = default;
  // placements.json "accuracy": placed within LoD 300, misplaced, false placements, missed.
  virtual nlohmann::ordered_json accuracy(const std::vector<ComponentOutcome>& comps, const MeshLookup& mesh) const = 0;
  // The photo path's "truth" report: regions against the true components, the type check.
  virtual nlohmann::ordered_json photos(const nlohmann::ordered_json& report, const std::vector<Detection>& detections,
                                        const std::vector<ComponentOutcome>& outcomes, const Library& lib,
                                        const MeshLookup& mesh) const = 0;
};
// Reads a truth file into a scorer; DataError naming the file when it is malformed.
using OutcomeScorerFactory = std::function<std::shared_ptr<const OutcomeScorer>(const std::filesystem::path& truth)>;

}  // namespace jishou
