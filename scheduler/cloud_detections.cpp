// The roof stage's components as detections, their JSON, the finder's settings, --detect.
#include "scheduler/cloud_detections.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "library/catalogue.hpp"
#include "library/error.hpp"
#include "scheduler/building_input.hpp"
#include "scheduler/photo_input.hpp"

namespace jishou {
namespace fs = std::filesystem;

std::vector<Detection> cloud_detections(const RoofFinding& f) {
  std::vector<Detection> out;
  if (f.status != RoofFindingStatus::found) return out;
  for (std::size_t i = 0; i < f.search.components.size(); ++i) {
    const FoundComponent& c = f.search.components[i];
    Detection d;
    d.id = fmt::format("c{:03d}", i);
    d.label = c.label;
    d.confidence = c.confidence;
    d.region.is_box = true;
    d.region.lo = c.lo;
    d.region.hi = c.hi;
    d.region.floor_z = c.floor_z;
    d.facing = c.facing;
    out.push_back(std::move(d));
  }
  return out;
}

nlohmann::ordered_json cloud_detections_json(const std::vector<Detection>& dets) {
  auto v3 = [](const Eigen::Vector3d& p) { return nlohmann::json::array({p.x(), p.y(), p.z()}); };
  nlohmann::ordered_json j;
  j["detector"] = "jishou roof (cloud)";
  j["detections"] = nlohmann::json::array();
  for (std::size_t i = 0; i < dets.size(); ++i) {
    const Detection& d = dets[i];
    nlohmann::ordered_json e;
    e["id"] = d.id;
    e["class"] = d.label;
    e["confidence"] = std::round(d.confidence * 1000) / 1000;
    e["box"] = {{"min", v3(d.region.lo)}, {"max", v3(d.region.hi)}};
    if (d.region.floor_z) e["floor_z"] = *d.region.floor_z;
    if (d.facing) e["facing"] = v3(*d.facing);
    j["detections"].push_back(e);
  }
  return j;
}

RoofFinderSettings roof_finder_settings(const Library& lib, const std::string& roof_type) {
  RoofFinderSettings st;
  st.fit.roof_type = roof_type;
  double smallest = std::numeric_limits<double>::infinity();
  for (const Entry& e : lib.entries) {
    const bool slot = e.category != Category::other ||
                      std::any_of(slot_component_names().begin(), slot_component_names().end(),
                                  [&](const char* n) { return e.names.pinyin == n; });
    if (slot && e.nominal_size_m > 0) smallest = std::min(smallest, e.nominal_size_m);
  }
  if (std::isfinite(smallest)) st.smallest_component_m = smallest;
  return st;
}

std::string_view to_string(DetectSource s) {
  switch (s) {
    case DetectSource::given: return "given";
    case DetectSource::photos: return "photos";
    case DetectSource::cloud: return "cloud";
    case DetectSource::automatic: return "auto";
  }
  return "?";
}

DetectSource detect_source_from_string(const std::string& s) {
  for (DetectSource d : {DetectSource::given, DetectSource::photos, DetectSource::cloud, DetectSource::automatic})
    if (s == to_string(d)) return d;
  throw UsageError(fmt::format("--detect {}: give given, photos, cloud or auto", s));
}

DetectSource resolve_detect_source(DetectSource want, const BuildingInput& b) {
  const bool photos = detection_source(b) != "3d";
  const fs::path file = b.dir / kBuildingFile;
  switch (want) {
    case DetectSource::automatic:  // photos a building names are what it wants used (synth writes both)
      return photos ? DetectSource::photos : b.detections ? DetectSource::given : DetectSource::cloud;
    case DetectSource::given:
      if (!b.detections) throw UsageError(fmt::format("{}: --detect given but the building names no 'detections'", file.string()));
      return want;
    case DetectSource::photos:
      if (!photos)
        throw UsageError(fmt::format("{}: --detect photos but the building names no photos ('images', 'cameras' and "
                                     "'image_boxes' or 'model')", file.string()));
      return want;
    case DetectSource::cloud: return want;
  }
  return want;
}

}  // namespace jishou
