#include "scheduler/run.hpp"

#include <malloc.h>

#include <fmt/format.h>
#include <oneapi/tbb/flow_graph.h>
#include <oneapi/tbb/task_arena.h>
#include <oneapi/tbb/task_group.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <memory>
#include <optional>
#include <thread>

#include "engine/backend_choice.hpp"
#include "detection/imaging_module.hpp"
#include "engine/cloud_io.hpp"
#include "library/atomic_file.hpp"
#include "library/cpus.hpp"
#include "library/log.hpp"
#include "library/error.hpp"
#include "library/fault_injection.hpp"
#include "scheduler/building_outputs.hpp"
#include "scheduler/component_fit.hpp"
#include "scheduler/ledger.hpp"
#include "scheduler/run_lock.hpp"
#include "scheduler/run_plan.hpp"
#include "scheduler/run_exports.hpp"
#include "scheduler/summary.hpp"
#include "scheduler/template_store.hpp"

namespace jishou {
namespace fs = std::filesystem;
namespace flow = tbb::flow;
using Clock = std::chrono::steady_clock;

namespace {

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// How often the cancel watcher looks at RunSettings::cancel.
constexpr auto kCancelPoll = std::chrono::milliseconds(50);

struct BuildingState {
  const BuildingPlan* plan = nullptr;
  std::shared_ptr<const Cloud> cloud;  // null when loading failed
  std::string error;
  ExitCode error_code = ExitCode::ok;  // the load error's exit class (65 bad data, 75 retryable, …)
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

// The run's shared state and the bodies of its graph nodes (run_buildings wires them). Only the
// writer, a serial node, touches the ledger, the counters and the summaries.
class RunNodes {
 public:
  RunNodes(const RunSettings& st, const Library& lib, TemplateStore& store, Ledger& ledger, long long run_id,
           tbb::task_group_context& ctx, Clock::time_point t_run)
      : st_(st), lib_(lib), store_(store), ledger_(ledger), run_id_(run_id), ctx_(ctx), t_run_(t_run) {}

  bool cancel_requested() const { return st_.cancel && st_.cancel->load(); }

  // Load: the building's cloud (also when every component finished earlier: the outputs need the
  // offset and the preview); a failure, or a cloud without a usable point, is kept as the
  // building's error with its exit class.
  std::shared_ptr<BuildingState> load(BuildingPlan* p) const {
    auto state = std::make_shared<BuildingState>();
    state->plan = p;
    state->start = Clock::now();
    if (!p->error.empty()) {  // failed at plan time (the roof stage found no roof, …)
      state->error = p->error;
      state->error_code = p->error_code;
      return state;
    }
    try {
      auto cloud = std::make_shared<const Cloud>(read_cloud(p->input.cloud));
      if (cloud->points.empty()) throw DataError(p->input.cloud, "the survey cloud holds no usable point");
      state->cloud = std::move(cloud);
    } catch (const Error& e) {
      state->error = e.what();
      state->error_code = e.code();
    } catch (const std::exception& e) {
      state->error = e.what();
      state->error_code = ExitCode::internal;
    }
    return state;
  }

  // Compute: a component from the ledger (resume), or fitted; exceptions become its reason.
  ComponentResult compute(const ComponentTask& t) const {
    ComponentResult r;
    r.seq = t.seq;
    r.b = t.b;
    r.index = t.index;
    const auto t0 = Clock::now();
    if (t.index >= 0) fill_outcome(t, r);
    r.seconds = since(t0);
    return r;
  }

  // Writer: a component's ledger row, or at a building's end marker its outputs. Returns true
  // when a building is finished (its slot in the building limiter is free again).
  bool write(const ComponentResult& r) {
    if (r.index >= 0) {
      write_component(r);
      return false;
    }
    if (building_incomplete_ || cancel_requested()) {
      cancelled = true;
    } else {
      const BuildingState& b = *r.b;
      BuildingResult br{*b.plan, b.cloud.get(), b.error, b.error_code, b.start, current_};
      auto s = finish_building(br, st_, lib_, store_, ledger_, [&] { return ctx_.is_group_execution_cancelled(); },
                               buildings_written_);
      if (!s) {
        cancelled = true;
        return false;
      }
      (*s)["finished_at_s"] = since(t_run_);  // the complex report's throughput plot
      summaries.push_back(*s);
      ++progress.buildings_done;
      progress.last_building = b.plan->input.id;
      report_progress();
    }
    current_.clear();
    building_incomplete_ = false;
    return true;
  }

  RunProgress progress;
  std::vector<std::pair<double, std::size_t>> throughput;  // (run seconds, components done) at each one computed
  std::vector<nlohmann::ordered_json> summaries;
  std::size_t rows_written = 0;
  double component_seconds = 0;
  bool cancelled = false;

 private:
  void fill_outcome(const ComponentTask& t, ComponentResult& r) const {
    const BuildingPlan& p = *t.b->plan;
    const Detection& d = p.detections[std::size_t(t.index)];
    if (auto it = p.done.find(t.index); it != p.done.end()) {
      r.outcome = it->second;
      r.from_ledger = true;
      return;
    }
    if (cancel_requested()) {
      r.cancelled = true;
      return;
    }
    try {
      const LoadedBuilding lb{p.input, t.b->cloud.get(), t.b->error};
      tbb::this_task_arena::isolate([&] { r.outcome = fit_component(lb, d, t.index, st_, lib_, store_); });
      // A cancelled context may have cut the registration's parallel loops short: discard.
      if (ctx_.is_group_execution_cancelled() || cancel_requested()) r.cancelled = true;
    } catch (const std::exception& e) {
      r.outcome = ComponentOutcome{};
      r.outcome.index = t.index;
      r.outcome.detection = d.id;
      r.outcome.code = d.code;
      r.outcome.cls = d.label;
      r.outcome.confidence = d.confidence;
      r.outcome.reason = std::string("error: ") + e.what();
    }
  }

  void write_component(const ComponentResult& r) {
    if (r.cancelled) {
      building_incomplete_ = true;
      return;
    }
    if (!r.from_ledger) {
      LedgerComponent lc;
      lc.building = r.b->plan->input.id;
      lc.index = r.index;
      lc.detection = r.outcome.detection;
      lc.code = r.outcome.code;
      lc.status = r.outcome.status;
      lc.reason = r.outcome.reason;
      lc.result = outcome_to_json(r.outcome).dump();
      lc.seconds = r.seconds;
      lc.run_id = run_id_;
      ledger_.add_component(lc);
      component_seconds += r.seconds;
      maybe_test_crash("component", ++rows_written);
    }
    current_.push_back(r.outcome);
    ++progress.components_done;
    if (!r.from_ledger) throughput.push_back({since(t_run_), progress.components_done});
    progress.last_building.clear();
    report_progress();
  }

  void report_progress() {
    progress.seconds = since(t_run_);
    if (st_.progress) st_.progress(progress);
  }

  const RunSettings& st_;
  const Library& lib_;
  TemplateStore& store_;
  Ledger& ledger_;
  const long long run_id_;
  tbb::task_group_context& ctx_;
  const Clock::time_point t_run_;
  std::vector<ComponentOutcome> current_;  // the building being written, in detection order
  bool building_incomplete_ = false;
  std::size_t buildings_written_ = 0;
};

// The flow graph: buildings in order → building limiter → load (emits its components and an end
// marker) → queue → component limiter → compute → sequencer (global order) → serial writer, whose
// building ends free the building limiter. Exceptions of the writer cancel the graph.
std::exception_ptr run_graph(RunPlan& plan, RunNodes& nodes, const RunSettings& st, int threads,
                             tbb::task_group_context& ctx) {
  const int comp_limit = st.components_in_flight > 0 ? st.components_in_flight : 2 * threads;
  std::exception_ptr writer_error;
  tbb::task_arena arena(threads);
  arena.execute([&] {
    flow::graph g(ctx);
    std::size_t next = 0;
    flow::input_node<BuildingPlan*> source(g, [&](tbb::flow_control& fc) -> BuildingPlan* {
      if (next >= plan.buildings.size() || nodes.cancel_requested()) {
        fc.stop();
        return nullptr;
      }
      return plan.buildings[next++].get();
    });
    flow::limiter_node<BuildingPlan*> building_limit(g, std::size_t(std::max(1, st.buildings_in_flight)));
    using LoadNode = flow::multifunction_node<BuildingPlan*, std::tuple<ComponentTask>>;
    LoadNode load(g, flow::unlimited, [&](BuildingPlan* p, LoadNode::output_ports_type& ports) {
      const std::shared_ptr<BuildingState> state = nodes.load(p);
      for (std::size_t i = 0; i <= p->detections.size(); ++i)
        std::get<0>(ports).try_put(ComponentTask{p->seq0 + i, state, i < p->detections.size() ? int(i) : -1});
    });
    flow::queue_node<ComponentTask> queue(g);
    flow::limiter_node<ComponentTask> comp_limit_node(g, std::size_t(comp_limit));
    using ComputeNode = flow::multifunction_node<ComponentTask, std::tuple<ComponentResult, flow::continue_msg>>;
    ComputeNode compute(g, flow::unlimited, [&](const ComponentTask& t, ComputeNode::output_ports_type& ports) {
      ComponentResult r = nodes.compute(t);
      std::get<1>(ports).try_put(flow::continue_msg());
      std::get<0>(ports).try_put(std::move(r));
    });
    flow::sequencer_node<ComponentResult> sequencer(g, [](const ComponentResult& r) { return r.seq; });
    using WriterNode = flow::multifunction_node<ComponentResult, std::tuple<flow::continue_msg>>;
    WriterNode writer(g, flow::serial, [&](const ComponentResult& r, WriterNode::output_ports_type& ports) {
      try {
        if (nodes.write(r)) std::get<0>(ports).try_put(flow::continue_msg());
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
  return writer_error;
}

constexpr std::size_t kThroughputSamples = 256;
constexpr int kMappedAllocationBytes = 1 << 20;  // allocations from 1 MiB on get their own mapping

nlohmann::ordered_json run_summary(const RunInputs& inputs, const RunSettings& st, const RunPlan& plan,
                                   const RunNodes& nodes, long long run_id, int threads, double secs,
                                   const TemplateStore::Stats& templates) {
  nlohmann::ordered_json out;
  out["out"] = st.out.string();
  out["name"] = inputs.name;
  out["run_id"] = run_id;
  out["status"] = nodes.cancelled ? "cancelled" : "finished";
  out["threads"] = threads;
  out["seconds"] = secs;
  std::vector<nlohmann::ordered_json> all = plan.finished_summaries;
  all.insert(all.end(), nodes.summaries.begin(), nodes.summaries.end());
  std::sort(all.begin(), all.end(), [](const auto& a, const auto& b) {
    return a.value("building", std::string()) < b.value("building", std::string());
  });
  const nlohmann::ordered_json totals = complex_totals(all);
  out["buildings"] = all.size();
  out["buildings_run"] = nodes.summaries.size();
  out["components"] = totals["components"];
  out["components_computed"] = nodes.rows_written;
  out["placed"] = totals["placed"];
  out["rejected"] = totals["rejected"];
  out["skipped"] = totals["skipped"];
  out["components_per_second"] = secs > 0 ? double(nodes.progress.components_done) / secs : 0.0;
  out["component_seconds_mean"] = nodes.rows_written ? nodes.component_seconds / double(nodes.rows_written) : 0.0;
  out["template_models"] = templates.built;
  out["template_models_evicted"] = templates.evicted;
  out["template_cache_peak_mb"] = double(templates.peak_bytes) / (1024.0 * 1024.0);
  if (totals.contains("accuracy")) out["accuracy"] = totals["accuracy"];
  nlohmann::ordered_json failed = nlohmann::json::array();
  for (const auto& b : all)
    if (b.value("status", std::string()) == to_string(BuildingStatus::failed))
      failed.push_back({{"building", b.value("building", std::string())},
                        {"error", b.value("error", std::string())},
                        {"exit_code", b.value("exit_code", int(ExitCode::data))}});
  out["failed_buildings"] = failed;
  out["per_building"] = all;
  // Components done against the run's time, at most kThroughputSamples points (the report's plot).
  nlohmann::ordered_json tp = nlohmann::ordered_json::array();
  const std::size_t n = nodes.throughput.size(), step = std::max<std::size_t>(1, (n + kThroughputSamples - 1) / kThroughputSamples);
  for (std::size_t i = 0; i < n; i += step) tp.push_back({nodes.throughput[i].first, nodes.throughput[i].second});
  if (n && (n - 1) % step) tp.push_back({nodes.throughput.back().first, nodes.throughput.back().second});
  out["throughput"] = tp;
  return out;
}

// A library with a missing, cut or changed mesh stops the run before any work (as `jishou library
// validate` would refuse it), rather than skipping that template's components one by one.
void refuse_broken_library(const Library& lib) {
  const std::vector<ValidationIssue> issues = check_library_files(lib);
  if (issues.empty()) return;
  throw DataError(lib.dir, fmt::format("library refused ({} problem{}; `jishou library validate` lists them): {}", issues.size(),
                                       issues.size() == 1 ? "" : "s", issues.front().message));
}

}  // namespace

nlohmann::ordered_json run_buildings(const RunInputs& inputs, const RunSettings& settings) {
  const auto t_run = Clock::now();
  // Clouds and crops of this size and more are mapped and unmapped, never kept in the heap: glibc's
  // moving threshold would otherwise rise to the largest freed cloud and let each building's
  // leftovers fragment the heap (a night run's peak grew with its number of buildings).
  mallopt(M_MMAP_THRESHOLD, kMappedAllocationBytes);
  RunSettings st = settings;
  // The viewer's assets before any work: a run without them would end without its viewers.
  if (st.exports.viewer && !st.exports.viewer_assets)
    st.exports.viewer_assets = std::make_shared<const ViewerAssets>(load_viewer_assets());
  const int threads = st.threads > 0 ? st.threads : granted_cpus();
  const fs::path ledger_dir = st.ledger_dir.empty() ? st.out : st.ledger_dir;
  if (Ledger::exists(ledger_dir) && !st.resume)
    throw UsageError(fmt::format("{} already holds a run ledger ({}); give --resume to continue it, or a new --out",
                                 st.out.string(), kLedgerFile));
  // The report's views and the preview are PNGs: load the imaging module now, so that a broken
  // install fails before any work rather than after it.
  if (st.preview || st.exports.report) (void)imaging();
  const Library lib = load_library(st.library);
  refuse_broken_library(lib);
  const std::unique_ptr<ComputeBackend> backend = make_backend(st.backend);
  TemplateStore store(lib, backend.get(), std::size_t(std::max(0.0, st.template_cache_mb) * 1024 * 1024));
  const std::string config_hash = run_config_hash(st, lib);
  // Only into a new or empty folder or one of ours (a cluster task writes beside its siblings).
  if (st.ledger_dir.empty() && !Ledger::exists(ledger_dir) && !fs::exists(ledger_dir / kRunLockFile))
    refuse_non_empty_folder(st.out, st.force);
  const RunLock lock(ledger_dir);  // held to the end: no second run writes here meanwhile
  Ledger ledger(ledger_dir, true);
  if (const int n = ledger.mark_interrupted())
    log_warn("{}: {} earlier run{} ended without closing (killed or crashed): marked interrupted", ledger_dir.string(), n,
             n == 1 ? "" : "s");
  const long long run_id = ledger.begin_run(st.command, config_hash, threads, st.resume);
  RunPlan plan;
  try {
    plan = plan_run(inputs, st, lib, config_hash, ledger);
  } catch (...) {
    ledger.end_run(run_id, RunStatus::failed);  // the inputs' error, not a run left "running"
    throw;
  }

  tbb::task_group_context ctx;
  RunNodes nodes(st, lib, store, ledger, run_id, ctx, t_run);
  nodes.progress.buildings_total = plan.buildings.size();
  nodes.progress.components_total = plan.components_total;
  std::atomic<bool> graph_done{false};
  std::thread watcher([&] {
    while (!graph_done.load()) {
      if (nodes.cancel_requested()) {
        ctx.cancel_group_execution();
        return;
      }
      std::this_thread::sleep_for(kCancelPoll);
    }
  });
  const std::exception_ptr writer_error = run_graph(plan, nodes, st, threads, ctx);
  graph_done = true;
  watcher.join();
  if (nodes.cancel_requested() || nodes.progress.buildings_done < plan.buildings.size()) nodes.cancelled = true;
  ledger.end_run(run_id, writer_error ? RunStatus::failed : nodes.cancelled ? RunStatus::cancelled : RunStatus::finished);
  if (writer_error) std::rethrow_exception(writer_error);
  nlohmann::ordered_json summary = run_summary(inputs, st, plan, nodes, run_id, threads, since(t_run), store.stats());
  // A cluster task (its ledger on node-local scratch) leaves the run-wide files to `jishou gather`.
  if (!nodes.cancelled && st.ledger_dir.empty()) write_run_exports(st.out, summary, st.exports);
  return summary;
}

int run_exit_code(const nlohmann::ordered_json& summary) {
  int code = 0;
  for (const auto& f : summary.value("failed_buildings", nlohmann::ordered_json::array())) {
    const int c = f.value("exit_code", int(ExitCode::data));
    if (c != int(ExitCode::temp_fail)) return c;
    code = c;
  }
  return code;
}

nlohmann::ordered_json run_status(const fs::path& out) {
  Ledger ledger(out, false);
  // Taking the lock tells a live run (its pid) from none; with none, a "running" row is an
  // abandoned one, marked under the lock so that a run starting meanwhile keeps its fresh row.
  std::optional<long> live;
  std::optional<RunLock> lock;
  try {
    lock.emplace(out);
  } catch (const TemporaryFailure&) {
    live = RunLock::holder(out).value_or(0);
  } catch (const OutputError&) {
    // a folder this user cannot write: reported as it stands
  }
  if (lock) ledger.mark_interrupted();
  nlohmann::ordered_json j;
  j["out"] = out.string();
  if (live) j["live_pid"] = *live;
  j["runs"] = nlohmann::json::array();
  for (const auto& r : ledger.runs())
    j["runs"].push_back({{"id", r.id}, {"status", to_string(r.status)}, {"started", r.started}, {"finished", r.finished},
                         {"threads", r.threads}, {"resumed", r.resumed}, {"command", r.command}});
  int done = 0, pending = 0, failed = 0, comps = 0, placed = 0, rejected = 0, skipped = 0, rows = 0;
  j["buildings"] = nlohmann::json::array();
  nlohmann::ordered_json failed_list = nlohmann::json::array();
  for (const auto& b : ledger.buildings()) {
    if (b.status == BuildingStatus::failed) {
      const auto s = nlohmann::ordered_json::parse(b.summary.empty() ? "{}" : b.summary);
      failed_list.push_back({{"building", b.id}, {"error", b.error}, {"exit_code", s.value("exit_code", int(ExitCode::data))}});
    }
    const auto rows_b = ledger.components(b.id);
    rows += int(rows_b.size());
    if (b.status == BuildingStatus::done) ++done;
    else if (b.status == BuildingStatus::failed) ++failed;
    else ++pending;
    comps += b.components;
    int p = 0, rj = 0, sk = 0;
    for (const auto& c : rows_b) {
      if (c.status == ComponentStatus::placed) ++p;
      else if (c.status == ComponentStatus::rejected) ++rj;
      else ++sk;
    }
    placed += p, rejected += rj, skipped += sk;
    j["buildings"].push_back({{"id", b.id}, {"status", to_string(b.status)}, {"components", b.components},
                              {"finished_components", rows_b.size()}, {"placed", p}, {"rejected", rj},
                              {"skipped", sk}, {"seconds", b.seconds}});
  }
  j["summary"] = {{"buildings_done", done}, {"buildings_failed", failed}, {"buildings_pending", pending},
                  {"components", comps}, {"components_finished", rows}, {"placed", placed},
                  {"rejected", rejected}, {"skipped", skipped}};
  j["failed_buildings"] = failed_list;
  return j;
}

}  // namespace jishou
