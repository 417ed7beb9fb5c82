// The decorative components of a fitted roof, found in the cloud by the roof's own rules: along
// every ridge the points standing over the ridge crest, cut into bumps; under the eave corners
// and outside the eaves the points off the roof. The slot rules give each bump its category and,
// in a zou shou row, its beast: wen shou at the main-ridge ends, the immortal then the row in
// order from the outer end of a beast ridge, the chui shou behind it, tao shou at the corners,
// tile ends along the eaves, the finial on a pyramid's apex.
#pragma once
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "engine/cloud.hpp"
#include "library/catalogue.hpp"
#include "roof/roof_model.hpp"

namespace jishou {

struct ComponentFinderSettings {
  double corridor_m = 0.45;      // plan half width of a ridge's search corridor (m)
  double end_reach_m = 0.6;      // the corridor runs on this far past a ridge's ends (m)
  double junction_clear_m = 0.3; // no component this near a ridge's inner end, where it joins another (m)
  double crown_clear_m = 1.0;    // nor this near the inner end of a hip or gable ridge: the main ridge's end
                                 // or the apex, where a wen shou or the finial stands over it (m)
  double max_height_m = 1.3;     // components on a ridge stand at most this high over its crest (m)
  double max_main_height_m = 4.0;  // on the main ridge (the wen shou are large) (m)
  double above_crest_m = 0.05;   // component points stand this far over the ridge crest (m)
  double gap_m = 0.08;           // a gap this long along a ridge separates two components (m)
  std::size_t min_points = 8;    // a bump needs this many points
  double min_height_m = 0.1;     // and must stand this high over the crest (m)
  double extra_height_ratio = 0.5;  // a row bump lower than this share of the row's median is no slot
  double missing_gap_ratio = 1.6;   // a gap this many pitches long leaves a slot empty
  double off_roof_m = 0.06;      // eave search: points nearer the roof surface are roof (m)
  double corner_reach_m = 1.2;   // tao shou: how far outside the eave corner to look (m)
  double eave_reach_m = 0.5;     // tile ends: how far outside the eave line (m)
  double tile_end_drop_m = 0.03;   // tile ends: points at least this far below the eave line (m)
  double tile_end_reach_m = 0.08;  // tile ends: project at least this far past the eave line (m)
  double corner_clear_m = 1.0;   // tile ends: not this near an eave corner (the tao shou's place) (m)
};

// One component found: its slot's category and beast, the detector class label (or pinyin name
// outside the detector's classes) the run expands to the library's variants, and where it is.
struct FoundComponent {
  Category category = Category::other;
  Beast beast = Beast::none;
  std::string label;               // "wenshou", "long", ..., "goutou", "baoding"
  std::string slot;                // where in the roof: "main ridge −u end", "hip 2 slot 3", ...
  int ridge = -1;                  // index into ridge_lines(model); −1 at an eave or the apex
  int slot_index = -1;             // place in a row (0 immortal), −1 elsewhere
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();  // survey box (m)
  std::size_t points = 0;
  double height_m = 0;             // over the crest / below the eave
  double confidence = 0;           // how clearly the slot is filled, in [0, 1]
  // Where its template's +x points (survey frame, horizontal unit): down its ridge to the outer
  // end (row, chui shou), out of the ridge end (wen shou), out of its corner or eave.
  std::optional<Eigen::Vector3d> facing;
  // Survey z of its foot on a ridge: the crest under its highest end (its base is level), less the
  // crest's noise; its box starts there and its crop keeps nothing lower. None at an eave or apex.
  std::optional<double> floor_z;
};

// The row on one beast ridge.
struct RidgeRow {
  int ridge = -1;
  RidgeKind kind = RidgeKind::hip;
  double crest_height_m = 0;       // ridge solid over the slope junction
  int bumps = 0;                   // bumps found on the ridge
  int slots = 0;                   // row slots (immortal + zou shou), empty ones included
  int grade = -1;                  // zou shou behind the immortal (slots − 1); −1 without a row
  std::vector<int> empty_slots;    // slot indices with no bump
  std::vector<std::string> anomalies;
};

struct ComponentSearch {
  std::vector<FoundComponent> components;  // roof order: main ridge, apex, rows, gable ridges, corners, eaves
  std::vector<RidgeRow> rows;
  int grade = -1;                          // the rows' grade (most common; −1 without rows)
  std::vector<std::string> anomalies;      // rows disagreeing, an even or impossible count, extra bumps
};

// Finds the components of `model` in `cloud`, labels from `lib`'s detector classes.
ComponentSearch find_components(const Cloud& cloud, const RoofModel& model, const ComponentFinderSettings& settings = {});

// The label of a (category, beast) slot: the detector class label, or for category other the
// component's pinyin name ("goutou", "baoding").
std::string slot_label(Category c, Beast b, const char* other_pinyin = "");

}  // namespace jishou
