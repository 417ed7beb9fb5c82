// Synthetic surveys (`jishou synth`): a complete roof of one of the nine roof types — concave 举架
// slopes, upturned corners, ridge solids, tile rolls — with decorative components from a template
// library placed by the library's rules in one size grade (wen shou biting the main ridge, tao shou
// pitched with the corner beams, beast rows on both eaves, settling tilts), trees and grass about
// it, standing rotated on the site; surveyed with Embree like a real survey (synth/survey.hpp) and
// written as a building folder with truth.json and detector-like detections. Deterministic for a
// seed at any thread count.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>

#include "library/catalogue.hpp"

namespace jishou {

struct SynthSettings {
  std::string id = "building";     // folder name and building id
  std::string name;                // building.toml name (default: "<roof type> hall <id>")
  std::string roof_type = "DG";    // DH DG DP SH SA SP SO SG SF
  int grade = 7;                   // zou shou behind the immortal on each beast ridge (odd ≤ 9; 10 on DH)
  std::uint64_t seed = 1;
  Eigen::Vector3d offset{500000.0, 4400000.0, 50.0};  // survey offset of the site (m)
  Eigen::Vector2d position = Eigen::Vector2d::Zero();   // building centre on the site (m)
  bool tile_ends = true;           // round tile ends along the eaves (two per eave side)
  std::string survey = "uav";      // uav: flight lines + ground stations (density set by the survey);
                                   // close: also three close views of every component (denser than any survey)
  double survey_spacing = 0.03;    // uav: mean point spacing on a level roof (m), 0.02–0.06
  double size_grade = 0;           // the building's one component scale (样); 0: drawn from the seed in [0.85, 1.25]
  double site_yaw_deg = std::numeric_limits<double>::quiet_NaN();  // heading on the survey grid; NaN: drawn
  bool clutter = true;             // trees about the building and grass tufts on the tiles
  // Detector simulation (fractions of the true components; false positives per building).
  double miss_rate = 0.02, low_confidence_rate = 0.12, wrong_class_rate = 0.06;
  int false_positives = 2;
  // Photos (synth/synth_photos.hpp): rendered views, COLMAP poses and image boxes from the
  // projected truth; building.toml then names them, so `jishou run` takes the photo path.
  bool photos = false;
  int photo_width = 800, photo_height = 600;
};

// The seed's case: the Gate of Supreme Harmony (太和门), DG, seven zou shou and the immortal on
// each hip ridge, 58 decorative components.
SynthSettings gate_of_supreme_harmony();

struct SynthReport {
  std::filesystem::path dir;
  std::size_t components = 0;   // true components placed (truth.json)
  std::size_t detections = 0;   // detections written (after misses, with false positives)
  std::size_t points = 0;       // survey points
  std::size_t photos = 0;       // photos rendered (settings.photos)
  std::size_t image_boxes = 0;  // image boxes written with them
};

// Writes DIR/{building.toml, scan.ply, truth.json, detections.json} (each atomically), with photos
// also DIR/images/, DIR/sparse/ (COLMAP text), DIR/image_boxes.json and in truth.json the true
// component of every image box ("image_boxes": index into "components", -1 false positive). UsageError
// for a bad roof type or grade, or when the library lacks a template a component needs.
SynthReport synth_building(const Library& lib, const SynthSettings& settings, const std::filesystem::path& dir);

// N buildings of mixed roof types and grades on one site: DIR/complex.toml and DIR/<id>/ each.
struct ComplexReport {
  std::filesystem::path manifest;
  std::vector<SynthReport> buildings;
};
ComplexReport synth_complex(const Library& lib, int buildings, std::uint64_t seed, const std::filesystem::path& dir,
                            const SynthSettings& base = {});

// The default grade of a roof type (DH 9, DG 7, DP 5, SH 7, SA 5, SP 3, SO 3, SG 1, SF 1).
int default_grade(const std::string& roof_type);

}  // namespace jishou
