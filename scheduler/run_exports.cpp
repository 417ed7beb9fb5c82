#include "scheduler/run_exports.hpp"

#include <fmt/format.h>

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>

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

// The documents' parts are written as they come, each into its own spill file (unlinked at once,
// so a crash leaves nothing), and the merged document is their concatenation: one building's
// document in memory at a time, whatever the number of buildings.
class CityJsonMerger {
 public:
  CityJsonMerger(const fs::path& spill_dir, std::string title) : spill_dir_(spill_dir), title_(std::move(title)) {}
  ~CityJsonMerger() {
    for (auto& p : parts_)
      if (p.file) std::fclose(p.file);
  }
  CityJsonMerger(const CityJsonMerger&) = delete;
  CityJsonMerger& operator=(const CityJsonMerger&) = delete;

  // Appends one document: its objects, vertices (re-encoded in the first one's transform) and templates.
  void add(const nlohmann::ordered_json& doc) {
    const std::string r = doc.contains("metadata") ? doc["metadata"].value("referenceSystem", std::string()) : std::string();
    if (documents_ == 0) {
      crs_ = r;
      to_ = transform_of(doc);
    } else if (r != crs_) {
      throw DataError("roof.city.json", fmt::format("the buildings' reference systems differ ('{}' and '{}'): one document cannot "
                                                    "hold both", crs_, r));
    }
    ++documents_;
    const std::int64_t voff = vertices_, toff = templates_, tvoff = template_vertices_;
    add_vertices(doc, transform_of(doc));
    if (doc.contains("geometry-templates")) {
      for (auto t : doc["geometry-templates"]["templates"]) {
        shift_indices(t["boundaries"], tvoff);
        emit(kTemplates, t.dump());
        ++templates_;
      }
      for (const auto& v : doc["geometry-templates"]["vertices-templates"]) {
        emit(kTemplateVertices, v.dump());
        ++template_vertices_;
      }
    }
    if (!doc.contains("CityObjects")) return;
    for (const auto& [id, obj] : doc.at("CityObjects").items()) {
      if (!ids_.insert(id).second) throw DataError("roof.city.json", fmt::format("the city object id '{}' repeats across buildings", id));
      nlohmann::ordered_json o = obj;
      if (o.contains("geometry"))
        for (auto& g : o["geometry"]) {
          shift_indices(g["boundaries"], voff);
          if (g.value("type", "") == "GeometryInstance") g["template"] = g["template"].get<std::int64_t>() + toff;
        }
      emit(kObjects, nlohmann::ordered_json(id).dump() + ":" + o.dump());
    }
  }

  // The merged document (as nlohmann's dump() of it would write it), then a newline.
  void write(std::ostream& os) {
    nlohmann::ordered_json head;
    head["type"] = "CityJSON";
    head["version"] = "2.0";
    head["transform"] = {{"scale", {to_.scale[0], to_.scale[1], to_.scale[2]}}, {"translate", {to_.translate[0], to_.translate[1], to_.translate[2]}}};
    head["metadata"] = {{"title", title_}};
    if (!crs_.empty()) head["metadata"]["referenceSystem"] = crs_;
    if (vertices_ > 0) head["metadata"]["geographicalExtent"] = {lo_[0], lo_[1], lo_[2], hi_[0], hi_[1], hi_[2]};
    std::string h = head.dump();
    h.pop_back();  // the closing brace: the parts follow
    os << h << ",\"CityObjects\":{";
    copy(kObjects, os);
    os << "},\"vertices\":[";
    copy(kVertices, os);
    os << "]";
    if (templates_ > 0) {
      os << ",\"geometry-templates\":{\"templates\":[";
      copy(kTemplates, os);
      os << "],\"vertices-templates\":[";
      copy(kTemplateVertices, os);
      os << "]}";
    }
    os << "}\n";
  }

 private:
  enum Part { kObjects, kVertices, kTemplates, kTemplateVertices, kParts };
  struct Spill {
    std::FILE* file = nullptr;
    bool any = false;
  };

  void add_vertices(const nlohmann::ordered_json& doc, const Transform& from) {
    if (!doc.contains("vertices")) return;
    for (const auto& v : doc.at("vertices")) {
      std::int64_t w[3];
      for (int k = 0; k < 3; ++k) {
        const double real = v[std::size_t(k)].get<double>() * from.scale[k] + from.translate[k];
        w[k] = std::llround((real - to_.translate[k]) / to_.scale[k]);
        const double back = double(w[k]) * to_.scale[k] + to_.translate[k];
        lo_[k] = std::min(lo_[k], back), hi_[k] = std::max(hi_[k], back);
      }
      emit(kVertices, fmt::format("[{},{},{}]", w[0], w[1], w[2]));
      ++vertices_;
    }
  }

  // Writes `text` as the next element of a part (comma-separated).
  void emit(Part part, const std::string& text) {
    Spill& s = parts_[part];
    if (!s.file) open(part);
    if ((s.any && std::fputc(',', s.file) == EOF) || std::fwrite(text.data(), 1, text.size(), s.file) != text.size())
      throw_output_error(spill_dir_, "cannot write the merged CityJSON's spill file", errno);
    s.any = true;
  }

  void open(Part part) {
    static std::atomic<unsigned> counter{0};
    const fs::path p = spill_dir_ / fmt::format(".roof.city.json.part{}.tmp.{}.{}", int(part), ::getpid(), counter++);
    parts_[part].file = std::fopen(p.c_str(), "w+b");
    if (!parts_[part].file) throw_output_error(p, "cannot open a spill file for the merged CityJSON", errno);
    std::error_code ec;
    fs::remove(p, ec);  // unlinked: the open file lives until closed
  }

  void copy(Part part, std::ostream& os) {
    std::FILE* f = parts_[part].file;
    if (!f) return;
    std::fflush(f);
    std::rewind(f);
    char buf[1 << 16];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) os.write(buf, std::streamsize(n));
    if (std::ferror(f)) throw_output_error(spill_dir_, "cannot read back the merged CityJSON's spill file", errno);
  }

  fs::path spill_dir_;
  std::string title_, crs_;
  Transform to_{{0.001, 0.001, 0.001}, {0, 0, 0}};
  std::size_t documents_ = 0;
  std::int64_t vertices_ = 0, templates_ = 0, template_vertices_ = 0;
  double lo_[3] = {INFINITY, INFINITY, INFINITY}, hi_[3] = {-INFINITY, -INFINITY, -INFINITY};
  std::set<std::string> ids_;
  Spill parts_[kParts];
};
}  // namespace

nlohmann::ordered_json merge_cityjson(std::span<const nlohmann::ordered_json> docs, const std::string& title) {
  CityJsonMerger merger(fs::temp_directory_path(), title);
  for (const auto& d : docs) merger.add(d);
  std::ostringstream os;
  merger.write(os);
  return nlohmann::ordered_json::parse(os.str());
}

void write_run_exports(const fs::path& out, const nlohmann::ordered_json& summary, const ExportSettings& s) {
  const std::string name = summary.value("name", std::string("run"));
  std::vector<ComplexBuildingRow> rows;
  std::vector<fs::path> documents;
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
    if (s.cityjson && fs::exists(dir / "roof.city.json")) documents.push_back(dir / "roof.city.json");
    rows.push_back(std::move(row));
  }
  if (s.report) write_text_atomic(out / "report.html", complex_report_html(summary, rows));
  if (!s.cityjson) return;
  CityJsonMerger merger(out, name);
  for (const auto& d : documents) merger.add(nlohmann::ordered_json::parse(read_file(d)));
  write_file_atomic(out / "roof.city.json", [&](std::ostream& os) { merger.write(os); });
}

}  // namespace jishou
