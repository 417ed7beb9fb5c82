#include "detection/image_box_io.hpp"
#include "library/json_io.hpp"

#include <fmt/format.h>

#include <cmath>
#include <map>
#include <set>

#include "library/atomic_file.hpp"
#include "library/error.hpp"

namespace jishou {
namespace {

double number(const nlohmann::json& v, const std::string& source, const std::string& where) {
  if (!v.is_number()) throw DataError(source + ": " + where + " must be a number");
  const double x = v.get<double>();
  if (!std::isfinite(x)) throw DataError(source + ": " + where + " must be finite");
  return x;
}

double unit_score(const nlohmann::json& v, const std::string& source, const std::string& where) {
  const double x = number(v, source, where);
  if (x < 0 || x > 1) throw DataError(source + ": " + fmt::format("{} must be in [0, 1] (got {})", where, x));
  return x;
}

}  // namespace

ImageBoxes image_boxes_from_json(const nlohmann::json& j, const std::string& source) {
  if (!j.is_object()) throw DataError(source + ": expected an object with 'classes' and 'boxes'");
  for (const auto& [k, v] : j.items()) {
    (void)v;
    if (k != "classes" && k != "boxes" && k != "detector")
      throw DataError(source + ": " + fmt::format("unknown key '{}' (known: classes boxes detector)", k));
  }
  if (!j.contains("classes") || !j["classes"].is_array() || j["classes"].empty())
    throw DataError(source + ": 'classes' must be a non-empty array of class labels");
  if (!j.contains("boxes") || !j["boxes"].is_array()) throw DataError(source + ": 'boxes' must be an array");
  ImageBoxes out;
  std::map<std::string, int> index;
  for (const auto& c : j["classes"]) {
    if (!c.is_string() || c.get<std::string>().empty())
      throw DataError(source + ": 'classes' entries must be non-empty strings");
    const std::string label = c.get<std::string>();
    if (!index.emplace(label, int(out.classes.size())).second)
      throw DataError(source + ": " + fmt::format("class '{}' is listed twice", label));
    out.classes.push_back(label);
  }
  static const std::set<std::string> known = {"image", "box", "class", "confidence", "scores"};
  std::size_t i = 0;
  for (const auto& b : j["boxes"]) {
    const std::string where = fmt::format("box {}", i++);
    if (!b.is_object()) throw DataError(source + ": " + where + " must be an object");
    for (const auto& [k, v] : b.items()) {
      (void)v;
      if (!known.count(k)) throw DataError(source + ": " + fmt::format("{}: unknown key '{}'", where, k));
    }
    ImageBox box;
    if (!b.contains("image") || !b["image"].is_string() || b["image"].get<std::string>().empty())
      throw DataError(source + ": " + where + ": 'image' must be a non-empty string");
    box.image = b["image"].get<std::string>();
    if (!b.contains("box") || !b["box"].is_array() || b["box"].size() != 4)
      throw DataError(source + ": " + where + ": 'box' must be [x0, y0, x1, y1] in pixels");
    box.x0 = number(b["box"][0], source, where + " box x0");
    box.y0 = number(b["box"][1], source, where + " box y0");
    box.x1 = number(b["box"][2], source, where + " box x1");
    box.y1 = number(b["box"][3], source, where + " box y1");
    if (!(box.x1 > box.x0) || !(box.y1 > box.y0))
      throw DataError(source + ": " + fmt::format("{}: empty box [{}, {}, {}, {}] (need x1 > x0 and y1 > y0)", where,
                                                  box.x0, box.y0, box.x1, box.y1));
    if (!b.contains("class") || !b["class"].is_string())
      throw DataError(source + ": " + where + ": 'class' must be a class label string");
    const auto it = index.find(b["class"].get<std::string>());
    if (it == index.end())
      throw DataError(source + ": " + fmt::format("{}: class '{}' is not in 'classes'", where, b["class"].get<std::string>()));
    box.cls = it->second;
    if (!b.contains("confidence")) throw DataError(source + ": " + where + ": 'confidence' is missing");
    box.confidence = unit_score(b["confidence"], source, where + " confidence");
    if (b.contains("scores")) {
      const auto& s = b["scores"];
      if (!s.is_array() || s.size() != out.classes.size())
        throw DataError(source + ": " + fmt::format("{}: 'scores' must hold {} numbers (one per class)", where,
                                                    out.classes.size()));
      for (std::size_t c = 0; c < s.size(); ++c)
        box.scores.push_back(unit_score(s[c], source, fmt::format("{} scores[{}]", where, c)));
    }
    out.boxes.push_back(std::move(box));
  }
  return out;
}

ImageBoxes read_image_boxes(const std::filesystem::path& file) {
  nlohmann::json j = read_json_file(file);
  return image_boxes_from_json(j, file.string());
}

nlohmann::ordered_json image_boxes_to_json(const ImageBoxes& boxes) {
  nlohmann::ordered_json j;
  j["classes"] = boxes.classes;
  j["boxes"] = nlohmann::ordered_json::array();
  for (const auto& b : boxes.boxes) {
    if (b.cls < 0 || std::size_t(b.cls) >= boxes.classes.size())
      throw UsageError(fmt::format("image box in {} has class index {} outside the {} classes", b.image, b.cls,
                                   boxes.classes.size()));
    nlohmann::ordered_json e;
    e["image"] = b.image;
    e["box"] = {b.x0, b.y0, b.x1, b.y1};
    e["class"] = boxes.classes[std::size_t(b.cls)];
    e["confidence"] = b.confidence;
    if (!b.scores.empty()) e["scores"] = b.scores;
    j["boxes"].push_back(std::move(e));
  }
  return j;
}

void write_image_boxes(const std::filesystem::path& file, const ImageBoxes& boxes) {
  write_text_atomic(file, image_boxes_to_json(boxes).dump(1) + "\n");
}

}  // namespace jishou
