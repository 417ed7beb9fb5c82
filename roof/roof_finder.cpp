// The cloud-only roof stage and its JSON.
#include "roof/roof_finder.hpp"

#include <chrono>
#include <cmath>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "engine/sampling.hpp"

namespace jishou {

namespace {
// Points drawn for the survey's median spacing (the sparse-survey check).
constexpr std::size_t kSpacingSamples = 20000;
}  // namespace

std::string_view to_string(RoofFindingStatus s) {
  switch (s) {
    case RoofFindingStatus::found: return "found";
    case RoofFindingStatus::no_roof: return "no_roof";
    case RoofFindingStatus::too_sparse: return "too_sparse";
  }
  return "?";
}

RoofFinding find_roof(const Cloud& cloud, const RoofFinderSettings& st) {
  RoofFinding out;
  const auto t0 = std::chrono::steady_clock::now();
  out.fit = fit_roof(cloud, st.fit);
  const auto t1 = std::chrono::steady_clock::now();
  out.seconds_fit = std::chrono::duration<double>(t1 - t0).count();
  if (out.fit.status != RoofFitStatus::found) {
    out.reason = out.fit.reason;
    return out;
  }
  out.spacing_m = cloud.size() >= 2 ? median_spacing(cloud, kSpacingSamples, st.seed) : 0.0;
  const double need = st.spacing_share * st.smallest_component_m;
  if (out.spacing_m > need) {
    out.status = RoofFindingStatus::too_sparse;
    out.reason = fmt::format("the survey is too sparse for the components: median spacing {:.3f} m, the smallest component "
                             "({:.2f} m) needs {:.3f} m or less",
                             out.spacing_m, st.smallest_component_m, need);
    return out;
  }
  out.search = find_components(cloud, out.fit.model, st.components);
  out.seconds_components = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  out.status = RoofFindingStatus::found;
  out.reason = fmt::format("{}: {} components, grade {}", out.fit.reason, out.search.components.size(),
                           out.search.grade < 0 ? std::string("unknown (no row)") : std::to_string(out.search.grade));
  return out;
}

namespace {

nlohmann::json v3(const Eigen::Vector3d& p) { return nlohmann::json::array({p.x(), p.y(), p.z()}); }

nlohmann::ordered_json fit_json(const RoofFit& fit) {
  nlohmann::ordered_json j = roof_model_json(fit.model);
  j["rms_m"] = fit.rms_m;
  j["inlier_fraction"] = fit.inlier_fraction;
  static const char* faces[8] = {"front", "back", "end +u", "end −u", "lower front", "lower back", "lower end +u", "lower end −u"};
  j["faces"] = nlohmann::json::array();
  for (std::size_t f = 0; f < fit.face_rms_m.size(); ++f)
    if (fit.face_points[f]) j["faces"].push_back({{"face", faces[f]}, {"points", fit.face_points[f]}, {"rms_m", fit.face_rms_m[f]}});
  j["ground_z"] = fit.ground_z;
  j["top_points"] = fit.top_points;
  j["types_compared"] = nlohmann::json::array();
  for (const auto& t : fit.types)
    j["types_compared"].push_back({{"roof_type", t.roof_type}, {"criterion", t.criterion}, {"rms_m", t.rms_m}, {"parameters", t.parameters}});
  if (!fit.warning.empty()) j["warning"] = fit.warning;
  return j;
}

}  // namespace

nlohmann::ordered_json roof_finding_json(const RoofFinding& f) {
  nlohmann::ordered_json j;
  j["status"] = std::string(to_string(f.status));
  j["reason"] = f.reason;
  if (f.fit.status == RoofFitStatus::found) j["roof"] = fit_json(f.fit);
  if (f.spacing_m > 0) j["spacing_m"] = f.spacing_m;
  if (f.status != RoofFindingStatus::found) return j;
  j["grade"] = f.search.grade < 0 ? nlohmann::json(nullptr) : nlohmann::json(f.search.grade);
  j["rows"] = nlohmann::json::array();
  for (const auto& r : f.search.rows)
    j["rows"].push_back({{"ridge", r.ridge}, {"kind", std::string(to_string(r.kind))}, {"crest_height_m", r.crest_height_m},
                         {"bumps", r.bumps}, {"slots", r.slots}, {"grade", r.grade}, {"empty_slots", r.empty_slots},
                         {"anomalies", r.anomalies}});
  j["anomalies"] = f.search.anomalies;
  j["components"] = nlohmann::json::array();
  for (const auto& c : f.search.components)
    j["components"].push_back({{"label", c.label}, {"category", std::string(to_string(c.category))},
                               {"beast", std::string(to_string(c.beast))}, {"slot", c.slot}, {"points", c.points},
                               {"height_m", c.height_m}, {"confidence", c.confidence}, {"box", {{"min", v3(c.lo)}, {"max", v3(c.hi)}}}});
  j["seconds"] = {{"fit", f.seconds_fit}, {"components", f.seconds_components}};
  return j;
}

}  // namespace jishou
