#include "scheduler/run.hpp"

#include <fmt/format.h>
#include <oneapi/tbb/flow_graph.h>
#include <oneapi/tbb/task_arena.h>
#include <oneapi/tbb/task_group.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include "engine/cloud_io.hpp"
#include "engine/registration.hpp"
#include "engine/sampling.hpp"
#include "library/atomic_file.hpp"
#include "library/cpus.hpp"
#include "library/error.hpp"
#include "library/log.hpp"
#include "library/random.hpp"
#include "library/sha256.hpp"
#include "detection/crop.hpp"
#include "scheduler/ledger.hpp"
#include "scheduler/outputs.hpp"
#include "scheduler/photo_input.hpp"
#include "scheduler/summary.hpp"

namespace jishou {
namespace fs = std::filesystem;
namespace flow = tbb::flow;
using Clock = std::chrono::steady_clock;

void maybe_test_crash(const char* point, std::size_t count) {
  const char* env = std::getenv("JISHOU_TEST_CRASH");
  if (!env) return;
  const std::string s(env);
  const auto colon = s.find(':');
  if (colon == std::string::npos || s.substr(0, colon) != point) return;
  if (std::strtoull(s.c_str() + colon + 1, nullptr, 10) == count) std::_Exit(137);
}

namespace {

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ull;
  return h;
}

struct BuildingPlan {
  BuildingInput input;
  std::vector<Detection> detections;
  std::shared_ptr<const OutcomeScorer> scorer;  // set when the run scores truth.json (synthetic buildings)
  nlohmann::ordered_json photos;         // the photo path's report (null on the 3D path)
  std::string input_hash;
  std::map<int, ComponentOutcome> done;  // finished in an earlier run (resume)
  std::size_t seq0 = 0;                  // first global sequence number (detections, then the end marker)
};

struct BuildingState {
  const BuildingPlan* plan = nullptr;
  std::shared_ptr<const Cloud> cloud;  // null when loading failed
  std::string error;
  Clock::time_point start;
};

struct ComponentTask {
  std::size_t seq = 0;
  std::shared_ptr<BuildingState> b;
  int index = -1;  // -1: the building's end marker
};

struct ComponentResult {
  std::size_t seq = 0;
  std::shared_ptr<BuildingState> b;
  int index = -1;
  ComponentOutcome outcome;
  double seconds = 0;
  bool from_ledger = false;
  bool cancelled = false;
};

// Meshes of the library, loaded once; template models cached per (code, density bucket).
class TemplateStore {
 public:
  explicit TemplateStore(const Library& lib) : lib_(lib) {}
  const Mesh& mesh(const std::string& code) {
    std::lock_guard<std::mutex> lock(mesh_mutex_);
    auto it = meshes_.find(code);
    if (it != meshes_.end()) return *it->second;
    const Entry* e = lib_.find(code);
    if (!e) throw DataError(fmt::format("code {} is not in the library {}", code, lib_.dir.string()));
    auto m = std::make_shared<Mesh>(load_mesh(lib_, *e));
    return *meshes_.emplace(code, m).first->second;
  }
  std::shared_ptr<const TemplateModel> model(const std::string& code, int bucket, std::uint64_t seed) {
    std::shared_future<std::shared_ptr<const TemplateModel>> fut;
    std::promise<std::shared_ptr<const TemplateModel>> prom;
    bool mine = false;
    {
      std::lock_guard<std::mutex> lock(model_mutex_);
      auto key = std::make_pair(code, bucket);
      auto it = models_.find(key);
      if (it == models_.end()) {
        fut = prom.get_future().share();
        models_.emplace(key, fut);
        mine = true;
      } else {
        fut = it->second;
      }
    }
    if (mine) {
      try {
        TemplateSettings ts;
        ts.seed = seed;
        ts.dense_spacing = std::pow(2.0, bucket / 2.0) / 2.0;  // twice the scan density (template units)
        const Mesh& m = mesh(code);
        std::shared_ptr<const TemplateModel> mod;
        tbb::this_task_arena::isolate([&] { mod = prepare_template(m, ts); });
        prom.set_value(mod);
      } catch (...) {
        prom.set_exception(std::current_exception());
      }
    }
    return fut.get();
  }
  std::size_t models() {
    std::lock_guard<std::mutex> lock(model_mutex_);
    return models_.size();
  }

 private:
  const Library& lib_;
  std::mutex mesh_mutex_, model_mutex_;
  std::map<std::string, std::shared_ptr<Mesh>> meshes_;
  std::map<std::pair<std::string, int>, std::shared_future<std::shared_ptr<const TemplateModel>>> models_;
};

int roof_rank(const std::string& rt) {
  const auto t = roof_type_table();
  for (std::size_t i = 0; i < t.size(); ++i)
    if (rt == t[i].code) return int(i);
  return 0;
}


// Candidate codes of a detection: codes as given (when in the library); a class label becomes the
// library's codes of that class on the nearest roof type, each with the label's confidence and
// the label as its type (the confidence rule then treats the variants as one type). Zou shou
// beyond the building's grade are ruled out: the ridge row holds the immortal and the first
// `grade` beasts.
std::vector<Candidate> candidates_for(const Detection& d, const Library& lib, const std::string& roof, int grade,
                                      std::vector<std::string>& unknown) {
  std::map<std::string, Candidate> best;
  const auto row = ridge_row_order();
  auto keep = [&](const std::string& code, double conf, const std::string& type) {
    const Entry& e = *lib.find(code);
    if (grade > 0 && e.category == Category::zou_shou) {
      const auto at = std::find_if(row.begin(), row.end(), [&](const BeastInfo& b) { return b.beast == e.beast; });
      if (at != row.end() && at - row.begin() > grade) {
        unknown.push_back(fmt::format("{} (beast {} of the row on a grade-{} roof)", code, at - row.begin(), grade));
        return;
      }
    }
    auto it = best.find(code);
    if (it == best.end() || conf > it->second.confidence) best[code] = {code, conf, type};
  };
  auto add = [&](const std::string& code, const std::string& label, double conf) {
    if (!code.empty()) {
      if (!lib.find(code)) {
        unknown.push_back(code);
        return;
      }
      keep(code, conf, "");
      return;
    }
    const DetectorClass* dc = nullptr;
    for (const auto& c : detector_classes())
      if (label == c.label) dc = &c;
    std::map<int, std::vector<std::string>> by_distance;
    for (const Entry& e : lib.entries)
      if (dc && e.category == dc->category && e.beast == dc->beast)
        by_distance[std::abs(roof_rank(e.code.substr(0, 2)) - roof_rank(roof))].push_back(e.code);
    if (by_distance.empty()) {
      unknown.push_back(label);
      return;
    }
    for (const auto& c : by_distance.begin()->second) keep(c, conf, label);
  };
  add(d.code, d.label, d.confidence);
  for (const auto& a : d.alternatives) add(a.code, a.label, a.confidence);
  std::vector<Candidate> out;
  for (const auto& [code, c] : best) out.push_back(c);
  return out;
}

// The template's nominal scale: the entry's nominal size over the mesh's largest extent (1 when
// the mesh is empty).
double scale_prior_of(const Entry& e, const Mesh& m) {
  const auto [lo, hi] = m.local_bounds();
  const double ext = double((hi - lo).maxCoeff());
  return ext > 0 ? e.nominal_size_m / ext : 1.0;
}

// Per-axis scale freedom a rule leaves: one that fixes every ratio between the three extents (tao
// shou: length, thickness and height) lets an instance differ from its template only by the
// library's proportion tolerance; otherwise `fallback`. (A sleeve seen only from the front
// otherwise shortens along the beam.)
double aniso_bound_for(const ProportionRule& rule, double fallback) {
  if (rule.term_count < 2) return fallback;
  for (int t = 0; t < rule.term_count; ++t)
    if (rule.terms[t].min_ratio != rule.terms[t].max_ratio) return fallback;
  return std::min(fallback, kProportionTolerance);
}

ComponentOutcome register_component(const BuildingState& b, int index, const RunSettings& st, const Library& lib,
                                    TemplateStore& store) {
  const BuildingPlan& plan = *b.plan;
  const Detection& d = plan.detections[std::size_t(index)];
  ComponentOutcome o;
  o.index = index;
  o.detection = d.id;
  o.code = d.code;
  o.confidence = d.confidence;
  std::vector<std::string> unknown;
  std::vector<Candidate> cands = candidates_for(d, lib, plan.input.roof_type, plan.input.grade, unknown);
  if (!cands.empty()) {
    const auto top = std::max_element(cands.begin(), cands.end(), [](const Candidate& x, const Candidate& y) {
      return x.confidence != y.confidence ? x.confidence < y.confidence : x.code > y.code;
    });
    o.code = top->code;
    o.confidence = top->confidence;
  }
  o.cls = detector_label(lib, o.code);
  if (o.cls.empty()) o.cls = d.label;
  if (!b.cloud) {
    o.reason = "building not loaded: " + b.error;
    return o;
  }
  if (cands.empty()) {
    o.reason = fmt::format("no candidate template for the detected type ({})", fmt::join(unknown, ", "));
    return o;
  }
  // Crop: the region grown by the margin.
  const Cloud crop = crop_region(*b.cloud, d.region, {st.crop_margin_fraction, st.crop_margin_m});
  o.crop_points = crop.size();
  if (crop.size() < 30) {
    o.reason = fmt::format("only {} scan points in the region (need 30)", crop.size());
    return o;
  }
  const std::uint64_t seed = mix64(st.seed ^ fnv1a(plan.input.id + "/" + d.id));
  const double scan_spacing = median_spacing(crop, 2000, seed);
  std::map<std::string, RegistrationResult> results;
  auto fit = [&](const std::string& code) -> TypeFit {
    const Entry& e = *lib.find(code);
    const Mesh& m = store.mesh(code);
    RegistrationSettings rs;
    rs.seed = seed;
    rs.scale_prior = scale_prior_of(e, m);
    rs.acceptance.tolerance_m = lod_tolerance_m(e.lod);
    rs.up_axis = Eigen::Vector3d::UnitZ();
    rs.region = d.region.bounds(0);
    rs.region_slack = st.centre_slack_fraction;
    rs.aniso_bound = aniso_bound_for(proportion_rule_for(e.category), rs.aniso_bound);
    const int bucket = int(std::lround(2.0 * std::log2(std::max(1e-4, scan_spacing / rs.scale_prior))));
    auto model = store.model(code, bucket, st.seed);
    RegistrationResult r = register_template(*model, crop, rs);
    if (r.status == FitStatus::accepted) {
      // The template keeps its category's proportions (seed's Table 3); a fit that distorts a
      // ruled ratio by more than st.max_proportion_change is leaning on something else.
      const ProportionRule& rule = proportion_rule_for(e.category);
      for (int t = 0; t < rule.term_count && r.status == FitStatus::accepted; ++t) {
        const double change = r.scale(int(rule.terms[t].numerator)) / r.scale(int(rule.terms[t].denominator));
        if (std::abs(std::log(change)) > std::log(1 + st.max_proportion_change)) {
          r.status = FitStatus::rejected;
          r.reason = fmt::format("the fit changes the {} proportion ({}) by a factor {:.3f} (at most {:.0f} %)", rule.id,
                                 rule.description, change, 100 * st.max_proportion_change);
        }
      }
    }
    results[code] = r;
    // Among passing types, the one whose template surface the scan supports best: a smaller
    // template sitting inside a bigger component has the lower RMS but leaves its own parts bare.
    return {{r.status, r.reason}, 1.0 - r.quality.coverage};
  };
  const RuleOutcome ro = apply_confidence_rule(cands, st.rule, fit);
  o.tried = ro.tried;
  o.reason = ro.reason;
  const RegistrationResult* chosen = nullptr;
  if (ro.status == FitStatus::accepted) {
    o.status = "placed";
    o.code = ro.code;
    chosen = &results.at(ro.code);
  } else {
    for (const auto& code : ro.tried) {
      const RegistrationResult& r = results.at(code);
      if (r.has_pose && (!chosen || r.quality.coverage > chosen->quality.coverage)) {
        chosen = &r;
        o.code = code;
      }
    }
    o.status = ro.tried.empty() ? "skipped" : "rejected";
  }
  for (const auto& c : cands)
    if (c.code == o.code) o.confidence = c.confidence;
  o.cls = detector_label(lib, o.code);
  if (chosen && chosen->has_pose) {
    o.has_pose = true;
    o.T = chosen->T;
    o.scale = chosen->scale;
    o.rms_m = chosen->quality.rms_m;
    o.coverage = chosen->quality.coverage;
  }
  o.lod = o.status == "placed" ? lod_reached(o.rms_m) : 0;
  return o;
}

std::string hash_inputs(const BuildingInput& b) {
  std::string all = sha256_file_hex(b.dir / kBuildingFile) + sha256_file_hex(b.cloud);
  if (b.detections) all += sha256_file_hex(*b.detections);
  if (b.truth) all += sha256_file_hex(*b.truth);
  all += photo_inputs_hash(b);
  return sha256_hex(all);
}

struct Counts {
  int placed = 0, rejected = 0, skipped = 0;
};
Counts count(const std::vector<ComponentOutcome>& comps) {
  Counts c;
  for (const auto& o : comps) {
    if (o.status == "placed") ++c.placed;
    else if (o.status == "rejected") ++c.rejected;
    else ++c.skipped;
  }
  return c;
}

}  // namespace

nlohmann::ordered_json run_buildings(const RunInputs& inputs, const RunSettings& st) {
  const auto t_run = Clock::now();
  const int threads = st.threads > 0 ? st.threads : granted_cpus();
  const fs::path ledger_dir = st.ledger_dir.empty() ? st.out : st.ledger_dir;
  if (Ledger::exists(ledger_dir) && !st.resume)
    throw UsageError(fmt::format("{} already holds a run ledger ({}); give --resume to continue it, or a new --out",
                                 st.out.string(), kLedgerFile));
  const Library lib = load_library(st.library);
  TemplateStore store(lib);
  // Config hash: everything that changes results (not the thread count).
  nlohmann::ordered_json cfg = {{"format", "jishou-run-1"},
                                {"seed", st.seed},
                                {"crop_margin_fraction", st.crop_margin_fraction},
                                {"crop_margin_m", st.crop_margin_m},
                                {"centre_slack_fraction", st.centre_slack_fraction},
                                {"max_proportion_change", st.max_proportion_change},
                                {"threshold", st.rule.threshold},
                                {"top_n", st.rule.top_n},
                                {"preview", st.preview},
                                {"ridge_infill", st.ridge_infill.enabled},
                                {"consistency", {st.consistency.enabled, st.consistency.min_members, st.consistency.min_coverage_ratio,
                                                 st.consistency.max_size_ratio}},
                                {"library", sha256_file_hex(lib.dir / kCatalogueFile)}};
  const std::string config_hash = sha256_hex(cfg.dump());
  Ledger ledger(ledger_dir, true);
  const long long run_id = ledger.begin_run(st.command, config_hash, threads, st.resume);

  // Plan: every building, what is already finished, global sequence numbers.
  std::vector<std::unique_ptr<BuildingPlan>> plans;
  std::vector<nlohmann::ordered_json> finished_summaries;
  std::size_t seq = 0, components_total = 0;
  for (const auto& dir : inputs.buildings) {
    auto p = std::make_unique<BuildingPlan>();
    p->input = load_building(dir);
    const bool from_photos = detection_source(p->input) != "3d";
    if (p->input.detections && !from_photos) p->detections = read_detections(*p->input.detections);
    if (p->input.truth && st.scorer) p->scorer = st.scorer(*p->input.truth);
    p->input_hash = hash_inputs(p->input);
    const auto prev = ledger.building(p->input.id);
    const bool same = prev && prev->input_hash == p->input_hash && prev->config_hash == config_hash;
    if (same && (prev->status == "done" || prev->status == "failed") &&
        fs::exists(st.out / p->input.id / "placements.json")) {
      nlohmann::ordered_json s = nlohmann::ordered_json::parse(prev->summary.empty() ? "{}" : prev->summary);
      s["resumed"] = "finished earlier";
      finished_summaries.push_back(s);
      continue;
    }
    if (from_photos) {  // photos + model or image boxes → detections (reads the cloud once more)
      PhotoDetections pd = detections_from_photos(p->input);
      p->detections = std::move(pd.detections);
      p->photos = std::move(pd.report);
    }
    {
      // Missing zou shou where the ridge row rule puts one: extra detections (deterministic, so a
      // resumed run plans the same ones).
      std::vector<Detection> inferred = ridge_infill(p->detections, p->input, lib, st.ridge_infill);
      for (auto& d : inferred) {
        while (std::any_of(p->detections.begin(), p->detections.end(), [&](const Detection& x) { return x.id == d.id; }))
          d.id += "'";
        p->detections.push_back(std::move(d));
      }
    }
    if (same) {
      for (const auto& c : ledger.components(p->input.id))
        if (c.index >= 0 && c.index < int(p->detections.size()))
          p->done[c.index] = outcome_from_json(nlohmann::json::parse(c.result), fmt::format("{} {}", kLedgerFile, p->input.id));
    }
    LedgerBuilding lb;
    lb.id = p->input.id;
    lb.dir = p->input.dir.string();
    lb.input_hash = p->input_hash;
    lb.config_hash = config_hash;
    lb.components = int(p->detections.size());
    ledger.plan_building(lb, same);
    p->seq0 = seq;
    seq += p->detections.size() + 1;
    components_total += p->detections.size();
    plans.push_back(std::move(p));
  }

  // The graph.
  std::vector<nlohmann::ordered_json> summaries;
  RunProgress progress;
  progress.buildings_total = plans.size();
  progress.components_total = components_total;
  std::size_t rows_written = 0, buildings_written = 0;
  std::vector<ComponentOutcome> current;
  double component_seconds = 0;
  bool building_incomplete = false, cancelled = false;
  tbb::task_group_context ctx;
  std::atomic<bool> graph_done{false};
  std::thread watcher([&] {
    while (!graph_done.load()) {
      if (st.cancel && st.cancel->load()) {
        ctx.cancel_group_execution();
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  const int comp_limit = st.components_in_flight > 0 ? st.components_in_flight : 2 * threads;
  tbb::task_arena arena(threads);
  std::exception_ptr writer_error;
  arena.execute([&] {
    flow::graph g(ctx);
    std::size_t next = 0;
    flow::input_node<BuildingPlan*> source(g, [&](tbb::flow_control& fc) -> BuildingPlan* {
      if (next >= plans.size() || (st.cancel && st.cancel->load())) {
        fc.stop();
        return nullptr;
      }
      return plans[next++].get();
    });
    flow::limiter_node<BuildingPlan*> building_limit(g, std::size_t(std::max(1, st.buildings_in_flight)));
    using LoadNode = flow::multifunction_node<BuildingPlan*, std::tuple<ComponentTask>>;
    LoadNode load(g, flow::unlimited, [&](BuildingPlan* p, LoadNode::output_ports_type& ports) {
      auto state = std::make_shared<BuildingState>();
      state->plan = p;
      state->start = Clock::now();
      try {  // also when every component finished earlier: the outputs need the offset and the preview
        state->cloud = std::make_shared<const Cloud>(read_cloud(p->input.cloud));
      } catch (const std::exception& e) {
        state->error = e.what();
      }
      for (std::size_t i = 0; i <= p->detections.size(); ++i) {
        ComponentTask t;
        t.seq = p->seq0 + i;
        t.b = state;
        t.index = i < p->detections.size() ? int(i) : -1;
        std::get<0>(ports).try_put(t);
      }
    });
    flow::queue_node<ComponentTask> queue(g);
    flow::limiter_node<ComponentTask> comp_limit_node(g, std::size_t(comp_limit));
    using ComputeNode = flow::multifunction_node<ComponentTask, std::tuple<ComponentResult, flow::continue_msg>>;
    ComputeNode compute(g, flow::unlimited, [&](const ComponentTask& t, ComputeNode::output_ports_type& ports) {
      ComponentResult r;
      r.seq = t.seq;
      r.b = t.b;
      r.index = t.index;
      const auto t0 = Clock::now();
      if (t.index >= 0) {
        const BuildingPlan& p = *t.b->plan;
        if (auto it = p.done.find(t.index); it != p.done.end()) {
          r.outcome = it->second;
          r.from_ledger = true;
        } else if (st.cancel && st.cancel->load()) {
          r.cancelled = true;
        } else {
          try {
            tbb::this_task_arena::isolate([&] { r.outcome = register_component(*t.b, t.index, st, lib, store); });
            // A cancelled context may have cut the registration's parallel loops short: discard.
            if (ctx.is_group_execution_cancelled() || (st.cancel && st.cancel->load())) r.cancelled = true;
          } catch (const std::exception& e) {
            r.outcome = ComponentOutcome{};
            r.outcome.index = t.index;
            r.outcome.detection = p.detections[std::size_t(t.index)].id;
            r.outcome.code = p.detections[std::size_t(t.index)].code;
            r.outcome.cls = p.detections[std::size_t(t.index)].label;
            r.outcome.confidence = p.detections[std::size_t(t.index)].confidence;
            r.outcome.reason = std::string("error: ") + e.what();
          }
        }
      }
      r.seconds = since(t0);
      std::get<1>(ports).try_put(flow::continue_msg());
      std::get<0>(ports).try_put(r);
    });
    flow::sequencer_node<ComponentResult> sequencer(g, [](const ComponentResult& r) { return r.seq; });
    using WriterNode = flow::multifunction_node<ComponentResult, std::tuple<flow::continue_msg>>;
    WriterNode writer(g, flow::serial, [&](const ComponentResult& r, WriterNode::output_ports_type& ports) {
      try {
        const BuildingPlan& p = *r.b->plan;
        if (r.index >= 0) {
          if (r.cancelled) {
            building_incomplete = true;
            return;
          }
          if (!r.from_ledger) {
            LedgerComponent lc;
            lc.building = p.input.id;
            lc.index = r.index;
            lc.detection = r.outcome.detection;
            lc.code = r.outcome.code;
            lc.status = r.outcome.status;
            lc.reason = r.outcome.reason;
            lc.result = outcome_to_json(r.outcome).dump();
            lc.seconds = r.seconds;
            lc.run_id = run_id;
            ledger.add_component(lc);
            component_seconds += r.seconds;
            maybe_test_crash("component", ++rows_written);
          }
          current.push_back(r.outcome);
          ++progress.components_done;
          progress.last_building.clear();
          progress.seconds = since(t_run);
          if (st.progress) st.progress(progress);
          return;
        }
        // End of a building: its outputs, then the ledger marks it done.
        if (building_incomplete || (st.cancel && st.cancel->load())) {
          cancelled = true;
        } else {
          const fs::path dir = st.out / p.input.id;
          const Cloud* cloud = r.b->cloud.get();
          const Eigen::Vector3d offset = cloud ? Eigen::Vector3d(cloud->origin.array().round().matrix()) : Eigen::Vector3d::Zero();
          const MeshLookup mesh = [&](const std::string& code) -> const Mesh& { return store.mesh(code); };
          // The building's placements against each other; the ledger rows follow the verdicts.
          const auto prior = [&](const std::string& code) {
            const Entry* e = lib.find(code);
            return e ? scale_prior_of(*e, store.mesh(code)) : 1.0;
          };
          const std::vector<std::size_t> changed = check_consistency(current, lib, prior, st.consistency);
          if (!changed.empty()) {
            std::map<int, LedgerComponent> rows;
            for (auto& lc : ledger.components(p.input.id)) rows[lc.index] = lc;
            for (std::size_t i : changed) {
              const ComponentOutcome& o = current[i];
              auto it = rows.find(o.index);
              if (it == rows.end()) continue;
              it->second.status = o.status;
              it->second.reason = o.reason;
              it->second.result = outcome_to_json(o).dump();
              ledger.add_component(it->second);
            }
          }
          nlohmann::ordered_json pj;
          pj["building"] = p.input.id;
          pj["name"] = p.input.name;
          pj["roof_type"] = p.input.roof_type;
          pj["grade"] = p.input.grade;
          pj["status"] = r.b->error.empty() ? "done" : "failed";
          if (!r.b->error.empty()) pj["error"] = r.b->error;
          pj["survey_offset"] = {offset.x(), offset.y(), offset.z()};
          pj["components"] = nlohmann::json::array();
          for (const auto& o : current) pj["components"].push_back(outcome_to_json(o));
          Eigen::Vector3d centre = offset;
          if (cloud) {
            const auto [blo, bhi] = cloud->bounds();
            centre = 0.5 * (blo + bhi);
          }
          pj["ridge_check"] = ridge_check(p.input, lib, current, centre);
          if (p.scorer) pj["accuracy"] = p.scorer->accuracy(current, mesh);
          if (!p.photos.is_null()) pj["photos"] = photo_outputs(dir, p.photos, p.detections, current, lib, mesh, p.scorer.get());
          const int W = 960, H = 720;
          std::vector<unsigned char> image;
          if (st.preview && cloud) image = render_preview(*cloud, current, mesh, W, H);
          // The rendering's parallel loops run in the graph's context: when it was cancelled meanwhile
          // the image may be cut short, so nothing of this building is written (resume redoes it).
          if (ctx.is_group_execution_cancelled()) {
            cancelled = true;
            return;
          }
          write_text_atomic(dir / "placements.json", pj.dump(1) + "\n");
          write_text_atomic(dir / "roof.glb", roof_glb_bytes(p.input.id, current, mesh, offset));
          if (!image.empty()) write_png_atomic(dir / "preview.png", image, W, H);
          maybe_test_crash("outputs", ++buildings_written);
          const Counts c = count(current);
          LedgerBuilding lb;
          lb.id = p.input.id;
          lb.status = r.b->error.empty() ? "done" : "failed";
          lb.components = int(current.size());
          lb.placed = c.placed;
          lb.rejected = c.rejected;
          lb.skipped = c.skipped;
          lb.seconds = since(r.b->start);
          lb.error = r.b->error;
          nlohmann::ordered_json s = {{"building", p.input.id}, {"status", lb.status}, {"components", lb.components},
                                      {"placed", c.placed}, {"rejected", c.rejected}, {"skipped", c.skipped},
                                      {"ridge_ok", pj["ridge_check"]["ok"]}};
          if (pj.contains("accuracy")) s["accuracy"] = pj["accuracy"];
          if (pj.contains("photos")) s["photos"] = pj["photos"];
          if (!r.b->error.empty()) s["error"] = r.b->error;
          lb.summary = s.dump();
          ledger.finish_building(lb);
          s["seconds"] = lb.seconds;
          summaries.push_back(s);
          ++progress.buildings_done;
          progress.last_building = p.input.id;
          progress.seconds = since(t_run);
          if (st.progress) st.progress(progress);
        }
        current.clear();
        building_incomplete = false;
        std::get<0>(ports).try_put(flow::continue_msg());
      } catch (...) {
        if (!writer_error) writer_error = std::current_exception();
        ctx.cancel_group_execution();
      }
    });
    flow::make_edge(source, building_limit);
    flow::make_edge(building_limit, load);
    flow::make_edge(flow::output_port<0>(load), queue);
    flow::make_edge(queue, comp_limit_node);
    flow::make_edge(comp_limit_node, compute);
    flow::make_edge(flow::output_port<0>(compute), sequencer);
    flow::make_edge(flow::output_port<1>(compute), comp_limit_node.decrementer());
    flow::make_edge(sequencer, writer);
    flow::make_edge(flow::output_port<0>(writer), building_limit.decrementer());
    source.activate();
    g.wait_for_all();
  });
  graph_done = true;
  watcher.join();
  if (st.cancel && st.cancel->load()) cancelled = true;
  if (progress.buildings_done < plans.size()) cancelled = true;
  ledger.end_run(run_id, writer_error ? "failed" : cancelled ? "cancelled" : "finished");
  if (writer_error) std::rethrow_exception(writer_error);

  nlohmann::ordered_json out;
  out["out"] = st.out.string();
  out["name"] = inputs.name;
  out["run_id"] = run_id;
  out["status"] = cancelled ? "cancelled" : "finished";
  out["threads"] = threads;
  const double secs = since(t_run);
  out["seconds"] = secs;
  std::vector<nlohmann::ordered_json> all = finished_summaries;
  all.insert(all.end(), summaries.begin(), summaries.end());
  std::sort(all.begin(), all.end(), [](const auto& a, const auto& b) {
    return a.value("building", std::string()) < b.value("building", std::string());
  });
  const nlohmann::ordered_json totals = complex_totals(all);
  out["buildings"] = all.size();
  out["buildings_run"] = summaries.size();
  out["components"] = totals["components"];
  out["components_computed"] = rows_written;
  out["placed"] = totals["placed"];
  out["rejected"] = totals["rejected"];
  out["skipped"] = totals["skipped"];
  out["components_per_second"] = secs > 0 ? double(progress.components_done) / secs : 0.0;
  out["component_seconds_mean"] = rows_written ? component_seconds / double(rows_written) : 0.0;
  out["template_models"] = store.models();
  if (totals.contains("accuracy")) out["accuracy"] = totals["accuracy"];
  out["per_building"] = all;
  return out;
}

nlohmann::ordered_json run_status(const fs::path& out) {
  Ledger ledger(out, false);
  nlohmann::ordered_json j;
  j["out"] = out.string();
  j["runs"] = nlohmann::json::array();
  for (const auto& r : ledger.runs())
    j["runs"].push_back({{"id", r.id}, {"status", r.status}, {"started", r.started}, {"finished", r.finished},
                         {"threads", r.threads}, {"resumed", r.resumed}, {"command", r.command}});
  int done = 0, pending = 0, failed = 0, comps = 0, placed = 0, rejected = 0, skipped = 0, rows = 0;
  j["buildings"] = nlohmann::json::array();
  for (const auto& b : ledger.buildings()) {
    const auto rows_b = ledger.components(b.id);
    rows += int(rows_b.size());
    if (b.status == "done") ++done;
    else if (b.status == "failed") ++failed;
    else ++pending;
    comps += b.components;
    int p = 0, rj = 0, sk = 0;
    for (const auto& c : rows_b) {
      if (c.status == "placed") ++p;
      else if (c.status == "rejected") ++rj;
      else ++sk;
    }
    placed += p, rejected += rj, skipped += sk;
    j["buildings"].push_back({{"id", b.id}, {"status", b.status}, {"components", b.components},
                              {"finished_components", rows_b.size()}, {"placed", p}, {"rejected", rj},
                              {"skipped", sk}, {"seconds", b.seconds}});
  }
  j["summary"] = {{"buildings_done", done}, {"buildings_failed", failed}, {"buildings_pending", pending},
                  {"components", comps}, {"components_finished", rows}, {"placed", placed},
                  {"rejected", rejected}, {"skipped", skipped}};
  return j;
}

}  // namespace jishou
