#include "scheduler/building_outputs.hpp"

#include <map>

#include "library/atomic_file.hpp"
#include "library/fault_injection.hpp"
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/task_arena.h>

#include "scheduler/building_exports.hpp"
#include "scheduler/component_fit.hpp"
#include "scheduler/consistency.hpp"
#include "scheduler/image_draw.hpp"
#include "scheduler/size_grade.hpp"
#include "scheduler/outputs.hpp"
#include "scheduler/photo_input.hpp"

namespace jishou {
namespace fs = std::filesystem;

namespace {

double since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

struct Counts {
  int placed = 0, rejected = 0, skipped = 0;
};
Counts count(const std::vector<ComponentOutcome>& comps) {
  Counts c;
  for (const auto& o : comps) {
    if (o.status == ComponentStatus::placed) ++c.placed;
    else if (o.status == ComponentStatus::rejected) ++c.rejected;
    else ++c.skipped;
  }
  return c;
}

// The ledger rows of `changed` components follow their new outcomes.
void update_rows(const BuildingResult& b, const std::vector<std::size_t>& changed, Ledger& ledger) {
  if (changed.empty()) return;
  std::map<int, LedgerComponent> rows;
  for (auto& lc : ledger.components(b.plan.input.id)) rows[lc.index] = lc;
  for (std::size_t i : changed) {
    const ComponentOutcome& o = b.components[i];
    auto it = rows.find(o.index);
    if (it == rows.end()) continue;
    it->second.status = o.status;
    it->second.reason = o.reason;
    it->second.result = outcome_to_json(o).dump();
    ledger.add_component(it->second);
  }
}

ScalePrior nominal_prior(const Library& lib, TemplateStore& store) {
  return [&lib, &store](const std::string& code) {
    const Entry* e = lib.find(code);
    return e ? nominal_scale(*e, store.mesh(code)) : 1.0;
  };
}

// The building's size grade from its large components; the rows off it (or rejected) refitted at
// it, in parallel, merged in detection order (none when `cancelled()` turned true meanwhile).
SizeGrade apply_size_grade(BuildingResult& b, const RunSettings& st, const Library& lib, TemplateStore& store, Ledger& ledger,
                           const std::function<bool()>& cancelled) {
  if (!b.cloud) return {};
  const ScalePrior prior = nominal_prior(lib, store);
  const SizeGrade g = estimate_size_grade(b.components, lib, prior, st.size_grade);
  const std::vector<std::size_t> rows_to_refit = refit_candidates(b.components, g, prior, st.size_grade);
  if (rows_to_refit.empty()) return g;
  const std::string no_error;
  const LoadedBuilding lb{b.plan.input, b.cloud, no_error};
  const FitPriors priors{g.grade, st.size_grade.refit_band};
  std::vector<ComponentOutcome> refits(rows_to_refit.size());
  tbb::parallel_for(std::size_t(0), rows_to_refit.size(), [&](std::size_t k) {
    const ComponentOutcome& first = b.components[rows_to_refit[k]];
    const Detection& d = b.plan.detections[std::size_t(first.index)];
    tbb::this_task_arena::isolate([&] { refits[k] = fit_component(lb, d, first.index, st, lib, store, priors); });
  });
  // A cancelled context may have cut the refits' parallel loops short: nothing of them is kept
  // (finish_building then writes nothing; a resume refits again).
  if (cancelled()) return g;
  for (std::size_t k = 0; k < rows_to_refit.size(); ++k)
    b.components[rows_to_refit[k]] = merge_refit(b.components[rows_to_refit[k]], refits[k], g, prior, st.size_grade);
  update_rows(b, rows_to_refit, ledger);
  return g;
}

// The building's placements against each other; the ledger rows follow the changed verdicts.
void apply_consistency(BuildingResult& b, const RunSettings& st, const Library& lib, TemplateStore& store,
                       Ledger& ledger) {
  update_rows(b, check_consistency(b.components, lib, nominal_prior(lib, store), st.consistency), ledger);
}

// The preview's title and marks: labels at the large components (wen shou, chui shou, tao shou),
// boxes at the skipped detections' regions.
PreviewLabels preview_labels(const BuildingResult& b, const Library& lib) {
  PreviewLabels l;
  bool ascii = true;
  for (unsigned char ch : b.plan.input.name) ascii = ascii && ch >= 0x20 && ch < 0x7F;
  l.title = ascii ? b.plan.input.name : b.plan.input.id;  // the image font has only ASCII
  for (const auto& o : b.components) {
    const Entry* e = lib.find(o.code);
    const bool large = e && (e->category == Category::wen_shou || e->category == Category::chui_shou || e->category == Category::tao_shou);
    if (o.has_pose && large && o.status == ComponentStatus::placed) l.marks.push_back({o.T.topRightCorner<3, 1>(), e->names.pinyin, o.status});
    if (o.status == ComponentStatus::skipped && std::size_t(o.index) < b.plan.detections.size()) {
      const Region& r = b.plan.detections[std::size_t(o.index)].region;
      l.marks.push_back({0.5 * (r.lo + r.hi), "", o.status});
    }
  }
  return l;
}

nlohmann::ordered_json placements_json(const BuildingResult& b, const Library& lib, const MeshLookup& mesh,
                                       const Eigen::Vector3d& offset, const SizeGrade& grade, const fs::path& dir) {
  const BuildingPlan& p = b.plan;
  nlohmann::ordered_json pj;
  pj["building"] = p.input.id;
  pj["name"] = p.input.name;
  pj["roof_type"] = p.input.roof_type;
  pj["grade"] = p.input.grade;
  pj["detections_from"] = std::string(to_string(p.source));
  pj["status"] = to_string(b.load_error.empty() ? BuildingStatus::done : BuildingStatus::failed);
  if (!b.load_error.empty()) pj["error"] = b.load_error;
  pj["survey_offset"] = {offset.x(), offset.y(), offset.z()};
  pj["size_grade"] = {{"grade", grade.grade > 0 ? nlohmann::json(grade.grade) : nlohmann::json(nullptr)}, {"members", grade.members}};
  pj["components"] = nlohmann::json::array();
  for (const auto& o : b.components) pj["components"].push_back(outcome_to_json(o));
  Eigen::Vector3d centre = offset;
  if (b.cloud) {
    const auto [blo, bhi] = b.cloud->bounds();
    centre = 0.5 * (blo + bhi);
  }
  pj["ridge_check"] = ridge_check(p.input, lib, b.components, centre);
  if (p.scorer) pj["accuracy"] = p.scorer->accuracy(b.components, mesh);
  if (!p.photos.is_null())
    pj["photos"] = photo_outputs(dir, p.photos, p.detections, b.components, lib, mesh, p.scorer.get());
  return pj;
}

}  // namespace

std::optional<nlohmann::ordered_json> finish_building(BuildingResult& b, const RunSettings& st, const Library& lib,
                                                      TemplateStore& store, Ledger& ledger,
                                                      const std::function<bool()>& cancelled,
                                                      std::size_t& buildings_written) {
  const BuildingPlan& p = b.plan;
  const fs::path dir = st.out / p.input.id;
  const Eigen::Vector3d offset =
      b.cloud ? Eigen::Vector3d(b.cloud->origin.array().round().matrix()) : Eigen::Vector3d::Zero();
  const MeshLookup mesh = [&](const std::string& code) -> const Mesh& { return store.mesh(code); };
  const SizeGrade grade = apply_size_grade(b, st, lib, store, ledger, cancelled);
  if (cancelled()) return std::nullopt;
  apply_consistency(b, st, lib, store, ledger);
  const nlohmann::ordered_json pj = placements_json(b, lib, mesh, offset, grade, dir);
  const auto t_out = std::chrono::steady_clock::now();
  const bool preview = st.preview && b.cloud;
  std::vector<std::string> outputs = {"placements.json"};
  if (preview) outputs.push_back("preview.png");
  std::vector<unsigned char> image;
  BuildingFiles files;
  ExportInputs in{p, b.cloud, b.components, lib, mesh, offset, pj, {}};
  if (preview)  // the preview shares the report's scene of the fitted components
    in.with_scene = [&](const FittedScene& fs) {
      image = render_preview(*b.cloud, b.components, fs, kPreviewWidth, kPreviewHeight, preview_labels(b, lib));
    };
  files = make_building_files(in, st.exports, outputs);
  // The rendering's parallel loops run in the graph's context: when it was cancelled meanwhile
  // the images may be cut short, so nothing of this building is written (resume redoes it).
  if (cancelled()) return std::nullopt;
  if (!p.roof.is_null()) files.push_back({"roof.json", p.roof.dump(1) + "\n"});
  if (!p.cloud_detections.is_null()) files.push_back({"cloud_detections.json", p.cloud_detections.dump(1) + "\n"});
  if (!image.empty()) files.push_back({"preview.png", png_bytes(image, kPreviewWidth, kPreviewHeight)});
  files.push_back({"placements.json", pj.dump(1) + "\n"});  // last: a resume redoes a building without it
  std::vector<std::pair<fs::path, std::string>> paths;
  for (auto& [name, bytes] : files) paths.push_back({dir / name, std::move(bytes)});
  // A run killed inside an earlier write left its temps here (the run lock says no one else writes).
  for (const fs::path& d : {dir, dir / kReportViewsDir}) remove_stale_temps(d);
  write_files_atomic(paths);
  const double outputs_seconds = since(t_out);
  maybe_test_crash("outputs", ++buildings_written);
  const Counts c = count(b.components);
  LedgerBuilding lb;
  lb.id = p.input.id;
  lb.status = b.load_error.empty() ? BuildingStatus::done : BuildingStatus::failed;
  lb.components = int(b.components.size());
  lb.placed = c.placed;
  lb.rejected = c.rejected;
  lb.skipped = c.skipped;
  lb.seconds = since(b.start);
  lb.error = b.load_error;
  nlohmann::ordered_json s = {{"building", p.input.id}, {"status", to_string(lb.status)},     {"components", lb.components},
                              {"placed", c.placed},     {"rejected", c.rejected}, {"skipped", c.skipped},
                              {"ridge_ok", pj["ridge_check"]["ok"]}};
  if (pj.contains("accuracy")) s["accuracy"] = pj["accuracy"];
  if (pj.contains("photos")) s["photos"] = pj["photos"];
  if (!b.load_error.empty()) {
    s["error"] = b.load_error;
    s["exit_code"] = int(b.load_error_code);
  }
  lb.summary = s.dump();
  ledger.finish_building(lb);
  s["seconds"] = lb.seconds;
  s["outputs_seconds"] = outputs_seconds;  // timings stay out of the ledger (its rows compare across runs)
  return s;
}

}  // namespace jishou
