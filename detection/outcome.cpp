#include "detection/outcome.hpp"

#include <fmt/format.h>

#include "library/error.hpp"
#include "library/json_io.hpp"

namespace jishou {

const char* to_string(ComponentStatus s) {
  switch (s) {
    case ComponentStatus::placed: return "placed";
    case ComponentStatus::rejected: return "rejected";
    case ComponentStatus::skipped: return "skipped";
  }
  return "skipped";
}

std::optional<ComponentStatus> parse_component_status(std::string_view text) {
  for (ComponentStatus s : {ComponentStatus::placed, ComponentStatus::rejected, ComponentStatus::skipped})
    if (text == to_string(s)) return s;
  return std::nullopt;
}

nlohmann::ordered_json outcome_to_json(const ComponentOutcome& c) {
  nlohmann::ordered_json j;
  j["index"] = c.index;
  j["detection"] = c.detection;
  j["code"] = c.code;
  j["class"] = c.cls;
  j["confidence"] = c.confidence;
  j["status"] = to_string(c.status);
  j["reason"] = c.reason;
  if (c.has_pose) {
    j["T"] = matrix_json(c.T);
    j["scale"] = {c.scale.x(), c.scale.y(), c.scale.z()};
    j["rms_m"] = c.rms_m;
    j["coverage"] = c.coverage;
  } else {
    j["T"] = nullptr;
  }
  j["lod"] = c.lod;
  j["tried"] = c.tried;
  j["crop_points"] = c.crop_points;
  if (c.refit_grade > 0)
    j["refit"] = {{"grade", c.refit_grade}, {"first_status", to_string(c.first_status)},
                  {"first_scale", {c.first_scale.x(), c.first_scale.y(), c.first_scale.z()}}};
  return j;
}

ComponentOutcome outcome_from_json(const nlohmann::json& j, const std::string& where) {
  try {
    ComponentOutcome c;
    c.index = j.at("index").get<int>();
    c.detection = j.at("detection").get<std::string>();
    c.code = j.at("code").get<std::string>();
    c.cls = j.at("class").get<std::string>();
    c.confidence = j.at("confidence").get<double>();
    const std::string status = j.at("status").get<std::string>();
    const auto parsed = parse_component_status(status);
    if (!parsed) throw DataError(fmt::format("{}: malformed component row: unknown status '{}'", where, status));
    c.status = *parsed;
    c.reason = j.at("reason").get<std::string>();
    c.has_pose = !j.at("T").is_null();
    if (c.has_pose) {
      for (int r = 0; r < 4; ++r)
        for (int k = 0; k < 4; ++k) c.T(r, k) = j["T"].at(std::size_t(r)).at(std::size_t(k)).get<double>();
      for (int k = 0; k < 3; ++k) c.scale(k) = j.at("scale").at(std::size_t(k)).get<double>();
      c.rms_m = j.at("rms_m").get<double>();
      c.coverage = j.at("coverage").get<double>();
    }
    c.lod = j.at("lod").get<int>();
    c.tried = j.at("tried").get<std::vector<std::string>>();
    c.crop_points = j.at("crop_points").get<std::size_t>();
    if (j.contains("refit")) {
      const auto& r = j.at("refit");
      c.refit_grade = r.at("grade").get<double>();
      const auto first = parse_component_status(r.at("first_status").get<std::string>());
      if (!first || !(c.refit_grade > 0)) throw DataError(where + ": malformed component row: bad refit record");
      c.first_status = *first;
      for (int k = 0; k < 3; ++k) c.first_scale(k) = r.at("first_scale").at(std::size_t(k)).get<double>();
    }
    return c;
  } catch (const nlohmann::json::exception& e) {
    throw DataError(where + ": malformed component row: " + e.what());
  }
}

}  // namespace jishou
