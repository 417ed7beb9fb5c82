#include "scheduler/run_exports.hpp"

#include <fmt/format.h>

#include <cmath>
#include <set>

#include "library/atomic_file.hpp"
#include "library/error.hpp"
#include "scheduler/export_report.hpp"

namespace jishou {
namespace fs = std::filesystem;

namespace {

// Adds `by` to every integer of a (nested) boundaries array.
void shift_indices(nlohmann::ordered_json& a, std::int64_t by) {
  if (a.is_array())
    for (auto& x : a) shift_indices(x, by);
  else if (a.is_number_integer())
    a = a.get<std::int64_t>() + by;
}

struct Transform {
  double scale[3] = {1, 1, 1}, translate[3] = {0, 0, 0};
};
Transform transform_of(const nlohmann::ordered_json& doc) {
  Transform t;
  if (!doc.contains("transform")) return t;
  for (int k = 0; k < 3; ++k) {
    t.scale[k] = doc["transform"]["scale"][std::size_t(k)].get<double>();
    t.translate[k] = doc["transform"]["translate"][std::size_t(k)].get<double>();
  }
  return t;
}

// The document's objects, vertices and templates appended to `out` (whose transform is `to`).
void append_document(nlohmann::ordered_json& out, const nlohmann::ordered_json& doc, const Transform& to, std::set<std::string>& ids) {
  const Transform from = transform_of(doc);
  const auto voff = std::int64_t(out["vertices"].size());
  auto& tpl = out["geometry-templates"];
  const auto toff = std::int64_t(tpl["templates"].size()), tvoff = std::int64_t(tpl["vertices-templates"].size());
  static const nlohmann::ordered_json none = nlohmann::ordered_json::array();
  for (const auto& v : doc.contains("vertices") ? doc.at("vertices") : none) {
    nlohmann::ordered_json w = nlohmann::ordered_json::array();
    for (int k = 0; k < 3; ++k) {
      const double real = v[std::size_t(k)].get<double>() * from.scale[k] + from.translate[k];
      w.push_back(std::llround((real - to.translate[k]) / to.scale[k]));
    }
    out["vertices"].push_back(w);
  }
  if (doc.contains("geometry-templates")) {
    for (auto t : doc["geometry-templates"]["templates"]) {
      shift_indices(t["boundaries"], tvoff);
      tpl["templates"].push_back(t);
    }
    for (const auto& v : doc["geometry-templates"]["vertices-templates"]) tpl["vertices-templates"].push_back(v);
  }
  if (!doc.contains("CityObjects")) return;
  for (const auto& [id, obj] : doc.at("CityObjects").items()) {
    if (!ids.insert(id).second) throw DataError("roof.city.json", fmt::format("the city object id '{}' repeats across buildings", id));
    nlohmann::ordered_json o = obj;
    if (o.contains("geometry"))
      for (auto& g : o["geometry"]) {
        shift_indices(g["boundaries"], voff);
        if (g.value("type", "") == "GeometryInstance") g["template"] = g["template"].get<std::int64_t>() + toff;
      }
    out["CityObjects"][id] = o;
  }
}

void add_extent(nlohmann::ordered_json& out, const Transform& t) {
  if (out["vertices"].empty()) return;
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (const auto& v : out["vertices"])
    for (int k = 0; k < 3; ++k) {
      const double real = v[std::size_t(k)].get<double>() * t.scale[k] + t.translate[k];
      lo[k] = std::min(lo[k], real), hi[k] = std::max(hi[k], real);
    }
  out["metadata"]["geographicalExtent"] = {lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]};
}

}  // namespace

nlohmann::ordered_json merge_cityjson(std::span<const nlohmann::ordered_json> docs, const std::string& title) {
  nlohmann::ordered_json out;
  out["type"] = "CityJSON";
  out["version"] = "2.0";
  const Transform to = docs.empty() ? Transform{{0.001, 0.001, 0.001}, {0, 0, 0}} : transform_of(docs[0]);
  out["transform"] = {{"scale", {to.scale[0], to.scale[1], to.scale[2]}}, {"translate", {to.translate[0], to.translate[1], to.translate[2]}}};
  out["metadata"] = {{"title", title}};
  std::string crs;
  for (std::size_t i = 0; i < docs.size(); ++i) {
    const std::string r = docs[i].contains("metadata") ? docs[i]["metadata"].value("referenceSystem", std::string()) : std::string();
    if (i == 0) crs = r;
    else if (r != crs)
      throw DataError("roof.city.json", fmt::format("the buildings' reference systems differ ('{}' and '{}'): one document cannot "
                                                    "hold both", crs, r));
  }
  if (!crs.empty()) out["metadata"]["referenceSystem"] = crs;
  out["CityObjects"] = nlohmann::ordered_json::object();
  out["vertices"] = nlohmann::ordered_json::array();
  out["geometry-templates"] = {{"templates", nlohmann::ordered_json::array()}, {"vertices-templates", nlohmann::ordered_json::array()}};
  std::set<std::string> ids;
  for (const auto& d : docs) append_document(out, d, to, ids);
  if (out["geometry-templates"]["templates"].empty()) out.erase("geometry-templates");
  add_extent(out, to);
  return out;
}

void write_run_exports(const fs::path& out, const nlohmann::ordered_json& summary, const ExportSettings& s) {
  const std::string name = summary.value("name", std::string("run"));
  std::vector<ComplexBuildingRow> rows;
  std::vector<nlohmann::ordered_json> docs;
  if (!summary.contains("per_building")) return;
  for (const auto& b : summary.at("per_building")) {
    const fs::path dir = out / b.value("building", std::string());
    ComplexBuildingRow row;
    row.summary = b;
    row.has_report = fs::exists(dir / "report.html");
    if (fs::exists(dir / "placements.json")) {
      const nlohmann::json p = nlohmann::json::parse(read_file(dir / "placements.json"));
      for (const auto& c : p.value("components", nlohmann::json::array()))
        if (c.value("status", std::string()) == "placed" && c.contains("rms_m")) row.rms_m.push_back(c["rms_m"].get<double>());
    }
    if (s.cityjson && fs::exists(dir / "roof.city.json")) docs.push_back(nlohmann::ordered_json::parse(read_file(dir / "roof.city.json")));
    rows.push_back(std::move(row));
  }
  if (s.report) write_text_atomic(out / "report.html", complex_report_html(summary, rows));
  if (s.cityjson) write_text_atomic(out / "roof.city.json", merge_cityjson(docs, name).dump() + "\n");
}

}  // namespace jishou
