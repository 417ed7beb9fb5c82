// Detections from the cloud alone (roof/roof_finder.hpp): the roof stage's components as the
// run's Detection type, cloud_detections.json in the detections schema, the finder's settings
// from the library, and the choice of a building's detection source (--detect).
#pragma once
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "detection/detections.hpp"
#include "roof/roof_finder.hpp"

namespace jishou {

struct Library;
struct BuildingInput;

// Each component found becomes a detection of its slot's class ("class": detector label or slot
// component name), its box and confidence; ids c000, c001, … in roof order.
std::vector<Detection> cloud_detections(const RoofFinding& finding);

// {"detector": "jishou roof (cloud)", "detections": [...]}: readable by read_detections (each
// component's slot is in roof.json, in the same order).
nlohmann::ordered_json cloud_detections_json(const std::vector<Detection>& detections);

// The finder's settings for a building: the roof type given (or "" to choose by the fit), the
// smallest template of the slot categories in `lib` for the spacing check.
RoofFinderSettings roof_finder_settings(const Library& lib, const std::string& roof_type);

// Where a building's detections come from: "given" (detections.json), "photos", "cloud".
enum class DetectSource { given, photos, cloud, automatic };
std::string_view to_string(DetectSource s);   // "given", "photos", "cloud", "auto"
DetectSource detect_source_from_string(const std::string& s);  // UsageError for another word
// The source `wanted` resolves to for building `b` (auto: the photos when the building
// names them, else the given detections, else the cloud);
// UsageError naming the building file when the building lacks that input.
DetectSource resolve_detect_source(DetectSource wanted, const BuildingInput& b);

}  // namespace jishou
