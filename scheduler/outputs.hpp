// Per-building outputs of a run, each written atomically under OUT/<building-id>/:
// placements.json (every component with status and reason, the ridge-rule check, the accuracy
// against truth.json for synthetic buildings), roof.glb (each template once, each placement a node)
// and preview.png (Embree rendering of the scan points and the fitted templates by status).
#pragma once
#include <Eigen/Core>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/cloud.hpp"
#include "library/catalogue.hpp"
#include "scheduler/building_input.hpp"

namespace jishou {

// What happened to one detection.
struct ComponentOutcome {
  int index = 0;                 // position in the detections file
  std::string detection;         // detection id
  std::string code;              // the type placed, else the best type tried, else the top candidate
  std::string cls;               // detector class label of `code` (catalogue), or the entry's pinyin
  double confidence = 0;         // detector confidence of `code`
  std::string status = "skipped";  // placed, rejected or skipped
  std::string reason;
  bool has_pose = false;         // T is a fit (placed, or the best rejected fit)
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();  // template → world, full survey coordinates
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();  // per-axis scale
  double rms_m = 0, coverage = 0;
  int lod = 0;                   // highest LoD whose tolerance the fit meets (placed only; 0 otherwise)
  std::vector<std::string> tried;  // codes registered, in order
  std::size_t crop_points = 0;   // scan points in the cropped region
};

nlohmann::ordered_json outcome_to_json(const ComponentOutcome& c);
// Inverse of outcome_to_json (bit-exact doubles); DataError naming `where` on a malformed row.
ComponentOutcome outcome_from_json(const nlohmann::json& j, const std::string& where);

// The highest LoD of lod_tolerance_table() whose tolerance `rms_m` meets; 0 when none.
int lod_reached(double rms_m);

using MeshLookup = std::function<const Mesh&(const std::string& code)>;

// Ridge-rule check: zou shou grouped into ridges by quadrant around `centre` (plan), ordered
// from the outer end inwards, checked with check_ridge_row and against the building's grade.
nlohmann::ordered_json ridge_check(const BuildingInput& b, const Library& lib, const std::vector<ComponentOutcome>& comps,
                                   const Eigen::Vector3d& centre);

// Accuracy against truth.json: placed within the LoD 300 tolerance (same code, RMS over template
// vertices of |T·v − T_true·v| ≤ 0.02 m), misplaced (placed, no such truth), missed (truth unmatched).
nlohmann::ordered_json accuracy_against_truth(const std::vector<TruthComponent>& truth,
                                              const std::vector<ComponentOutcome>& comps, const MeshLookup& mesh);

// glTF 2.0 binary: each template mesh once (template frame), each placed component a node with its
// matrix in a local frame, the root node translated by `offset` (also in the root's extras).
std::string roof_glb_bytes(const std::string& building_id, const std::vector<ComponentOutcome>& comps,
                           const MeshLookup& mesh, const Eigen::Vector3d& offset);

// An RGB rendering (width × height) of the scan points (grey) and the fitted templates (placed
// green, rejected red), oblique orthographic view; deterministic.
std::vector<unsigned char> render_preview(const Cloud& scan, const std::vector<ComponentOutcome>& comps,
                                          const MeshLookup& mesh, int width, int height);
// Writes an RGB image as PNG with OpenImageIO, atomically. TemporaryFailure on I/O errors.
void write_png_atomic(const std::filesystem::path& path, const std::vector<unsigned char>& rgb, int width, int height);

}  // namespace jishou
