#include "scheduler/cluster_run.hpp"
#include "scheduler/run_exports.hpp"
#include "kernels/opencl_runtime.hpp"
#include "library/json_io.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <fmt/format.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <map>
#include <set>
#include <thread>

#include "library/atomic_file.hpp"
#include "library/cpus.hpp"
#include "library/error.hpp"
#include "library/log.hpp"
#include "scheduler/building_input.hpp"
#include "scheduler/ledger.hpp"
#include "scheduler/summary.hpp"

namespace jishou {
namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;

namespace {

constexpr const char* kPlanFormat = "jishou-cluster-plan-1";
constexpr const char* kTaskFormat = "jishou-cluster-task-1";
constexpr const char* kJobsFormat = "jishou-cluster-jobs-1";

fs::path plan_path(const fs::path& out) { return out / kClusterDir / "plan.json"; }
fs::path script_path(const fs::path& out) { return out / kClusterDir / "job.sbatch"; }
fs::path jobs_path(const fs::path& out) { return out / kClusterDir / "jobs.json"; }
fs::path logs_path(const fs::path& out) { return out / kClusterDir / "logs"; }

double unix_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

fs::path absolute_path(const fs::path& p) {
  std::error_code ec;
  const fs::path c = fs::weakly_canonical(fs::absolute(p), ec);
  return ec ? fs::absolute(p).lexically_normal() : c;
}

ojson read_json(const fs::path& file) { return read_ordered_json_file(file); }

// A field of a JSON file, DataError naming the file and the key when absent or of another type.
template <typename T> T field(const ojson& j, const char* key, const fs::path& file) {
  if (!j.is_object() || !j.contains(key)) throw DataError(file, fmt::format("missing '{}'", key));
  try {
    return j.at(key).get<T>();
  } catch (const nlohmann::json::exception&) {
    throw DataError(file, fmt::format("'{}' has the wrong type", key));
  }
}

std::string env_or(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::string(v) : fallback;
}

double env_number(const char* name, double fallback) {
  const char* v = std::getenv(name);
  if (!v || !*v) return fallback;
  char* end = nullptr;
  const double d = std::strtod(v, &end);
  return end != v && *end == '\0' && d >= 0 ? d : fallback;
}

// ---- the ledger as JSON (task files) -------------------------------------------------------------

ojson export_ledger(const fs::path& ledger_dir) {
  if (!Ledger::exists(ledger_dir)) return {{"runs", ojson::array()}, {"buildings", ojson::array()}};
  Ledger l(ledger_dir, false);
  ojson runs = ojson::array();
  for (const auto& r : l.runs())
    runs.push_back({{"id", r.id}, {"started", r.started}, {"finished", r.finished}, {"status", to_string(r.status)},
                    {"command", r.command}, {"config_hash", r.config_hash}, {"threads", r.threads},
                    {"resumed", r.resumed}});
  ojson buildings = ojson::array();
  for (const auto& b : l.buildings()) {
    ojson rows = ojson::array();
    for (const auto& c : l.components(b.id))
      rows.push_back({{"index", c.index}, {"detection", c.detection}, {"code", c.code}, {"status", to_string(c.status)},
                      {"reason", c.reason}, {"result", c.result}, {"seconds", c.seconds}, {"run_id", c.run_id}});
    buildings.push_back({{"id", b.id}, {"dir", b.dir}, {"input_hash", b.input_hash}, {"config_hash", b.config_hash},
                         {"status", to_string(b.status)}, {"components", b.components}, {"placed", b.placed},
                         {"rejected", b.rejected}, {"skipped", b.skipped}, {"seconds", b.seconds},
                         {"error", b.error}, {"summary", b.summary}, {"rows", rows}});
  }
  return {{"runs", runs}, {"buildings", buildings}};
}

// A status field of a task file, parsed; DataError naming the file for a word this version does not know.
template <typename Parse>
auto status_field(Parse parse, const ojson& j, const char* what, const fs::path& file) {
  const std::string text = field<std::string>(j, "status", file);
  const auto v = parse(text);
  if (!v) throw DataError(file, fmt::format("unknown {} status '{}'", what, text));
  return *v;
}

LedgerRun run_from_json(const ojson& r, const fs::path& file) {
  LedgerRun lr;
  lr.id = field<long long>(r, "id", file);
  lr.started = field<double>(r, "started", file);
  lr.finished = field<double>(r, "finished", file);
  lr.status = status_field(parse_run_status, r, "run", file);
  lr.command = field<std::string>(r, "command", file);
  lr.config_hash = field<std::string>(r, "config_hash", file);
  lr.threads = field<int>(r, "threads", file);
  lr.resumed = field<bool>(r, "resumed", file);
  return lr;
}

LedgerBuilding building_from_json(const ojson& b, const fs::path& file) {
  LedgerBuilding lb;
  lb.id = field<std::string>(b, "id", file);
  lb.dir = field<std::string>(b, "dir", file);
  lb.input_hash = field<std::string>(b, "input_hash", file);
  lb.config_hash = field<std::string>(b, "config_hash", file);
  lb.status = status_field(parse_building_status, b, "building", file);
  lb.components = field<int>(b, "components", file);
  lb.placed = field<int>(b, "placed", file);
  lb.rejected = field<int>(b, "rejected", file);
  lb.skipped = field<int>(b, "skipped", file);
  lb.seconds = field<double>(b, "seconds", file);
  lb.error = field<std::string>(b, "error", file);
  lb.summary = field<std::string>(b, "summary", file);
  return lb;
}

LedgerComponent component_from_json(const ojson& c, const std::string& building, const fs::path& file) {
  LedgerComponent lc;
  lc.building = building;
  lc.index = field<int>(c, "index", file);
  lc.detection = field<std::string>(c, "detection", file);
  lc.code = field<std::string>(c, "code", file);
  lc.status = status_field(parse_component_status, c, "component", file);
  lc.reason = field<std::string>(c, "reason", file);
  lc.result = field<std::string>(c, "result", file);
  lc.seconds = field<double>(c, "seconds", file);
  lc.run_id = field<long long>(c, "run_id", file);
  return lc;
}

// Adds a task file's buildings (with their component rows) to `l`; run ids through `run_id`.
template <typename RunMap>
void import_buildings(const ojson& task, const fs::path& file, Ledger& l, const RunMap& run_id) {
  for (const auto& b : field<ojson>(task, "buildings", file)) {
    const LedgerBuilding lb = building_from_json(b, file);
    l.plan_building(lb, false);
    for (const auto& c : field<ojson>(b, "rows", file)) {
      LedgerComponent lc = component_from_json(c, lb.id, file);
      lc.run_id = run_id(lc.run_id);
      l.add_component(lc);
    }
    if (lb.status != BuildingStatus::pending) l.finish_building(lb);
  }
}

ojson read_task(const fs::path& file, int shard, int shards) {
  ojson t = read_json(file);
  if (field<std::string>(t, "format", file) != kTaskFormat)
    throw DataError(file, fmt::format("not a jishou task file (format {})", t["format"].dump()));
  if (field<int>(t, "shard", file) != shard || field<int>(t, "shards", file) != shards)
    throw DataError(file, fmt::format("holds shard {}/{}, expected {}/{}", t["shard"].dump(), t["shards"].dump(), shard, shards));
  field<ojson>(t, "runs", file);
  field<ojson>(t, "buildings", file);
  return t;
}

std::optional<ojson> read_task_if_any(const fs::path& out, int shard, int shards) {
  const fs::path f = task_file(out, shard);
  std::error_code ec;
  if (!fs::exists(f, ec)) return std::nullopt;
  return read_task(f, shard, shards);
}

// ---- submissions (DIR/cluster/jobs.json) ---------------------------------------------------------

ojson read_jobs(const fs::path& out) {
  std::error_code ec;
  if (!fs::exists(jobs_path(out), ec)) return ojson();
  ojson j = read_json(jobs_path(out));
  if (field<std::string>(j, "format", jobs_path(out)) != kJobsFormat) throw DataError(jobs_path(out), "not a jishou jobs file");
  field<ojson>(j, "submissions", jobs_path(out));
  return j;
}

void write_jobs(const fs::path& out, const ojson& jobs) { write_text_atomic(jobs_path(out), jobs.dump(1) + "\n"); }

// The latest submitted array element of each shard: shard → (array job id, task id).
std::map<int, std::pair<std::string, int>> latest_elements(const ojson& jobs, const fs::path& out) {
  std::map<int, std::pair<std::string, int>> m;
  if (jobs.is_null()) return m;
  for (const auto& s : jobs["submissions"]) {
    const std::string job = field<std::string>(s, "job", jobs_path(out));
    const int offset = field<int>(s, "offset", jobs_path(out));
    for (const auto& t : field<ojson>(s, "tasks", jobs_path(out))) m[offset + t.get<int>()] = {job, t.get<int>()};
  }
  return m;
}

int max_array_size(std::string& note) {
  const ProcessResult r = run_process({"scontrol", "show", "config"}, 60);
  if (!r.started || r.exit_code != 0) {
    note = fmt::format("scontrol show config failed ({}): MaxArraySize 1001 (Slurm's default) assumed",
                       r.started ? r.err.substr(0, r.err.find('\n')) : r.err);
    return 1001;
  }
  return parse_max_array_size(r.out);
}

// Submits each command; records each job in jobs.json as soon as sbatch accepted it.
void submit_commands(const fs::path& out, SubmitResult& res, const std::vector<ArrayChunk>& chunks, int throttle,
                     bool resubmit) {
  ojson jobs = read_jobs(out);
  if (jobs.is_null()) jobs = {{"format", kJobsFormat}, {"submissions", ojson::array()}};
  for (std::size_t i = 0; i < res.commands.size(); ++i) {
    const ProcessResult r = run_process(res.commands[i], 120);
    if (!r.started) throw TemporaryFailure(fmt::format("cannot submit: {} (is Slurm installed here?)", r.err));
    if (r.exit_code != 0)
      throw TemporaryFailure(fmt::format("sbatch exited {}: {}{}", r.exit_code, r.err.empty() ? r.out : r.err,
                                         i > 0 ? " (the tasks not submitted: jishou submit --resubmit-failed)" : ""));
    const std::string id = parse_sbatch_job_id(r.out);
    res.job_ids.push_back(id);
    jobs["submissions"].push_back({{"job", id},
                                   {"offset", chunks[i].offset},
                                   {"tasks", chunks[i].tasks},
                                   {"array", array_spec(chunks[i].tasks, throttle)},
                                   {"resubmit", resubmit},
                                   {"submitted", unix_now()}});
    write_jobs(out, jobs);
  }
}

fs::path scratch_folder(int shard) {
  fs::path base = env_or("SLURM_TMPDIR", env_or("TMPDIR", "/tmp"));
  const std::string job = std::getenv("SLURM_JOB_ID") ? "job" + env_or("SLURM_JOB_ID", "") : fmt::format("local-{}", ::getpid());
  return base / fmt::format("jishou-{}-shard{}", job, shard);
}

std::string hostname() {
  char buf[256] = {};
  if (::gethostname(buf, sizeof buf - 1) != 0) return "?";
  return buf;
}

const char* task_state(const std::optional<ojson>& task, const QueueSnapshot& q, bool submitted,
                       const std::string& slurm_state) {
  if (task && task->value("status", "") == "done") return "done";
  if (!q.ok) return task && task->value("status", "") == "failed" ? "failed" : "unknown";
  if (!submitted) return "failed";  // never accepted by sbatch (a submission cut short): submit it again
  if (slurm_state_active(slurm_state)) {
    if (slurm_state == "RUNNING" || slurm_state == "COMPLETING" || slurm_state == "CONFIGURING" ||
        slurm_state == "SIGNALING" || slurm_state == "STAGE_OUT")
      return "running";
    return "pending";
  }
  return "failed";  // left the queue without finishing: killed, cancelled, out of time, bad input
}

}  // namespace

// ---- the plan ------------------------------------------------------------------------------------

std::vector<std::string> ClusterPlan::buildings_of(int shard) const {
  std::vector<std::string> ids;
  for (const auto& b : buildings)
    if (b.shard == shard) ids.push_back(b.id);
  return ids;
}

fs::path task_file(const fs::path& out, int shard) { return out / kClusterDir / fmt::format("task-{}.json", shard); }

bool is_cluster_run(const fs::path& out) {
  std::error_code ec;
  return fs::exists(plan_path(out), ec);
}

ClusterPlan make_plan(const fs::path& manifest, int shards) {
  ClusterPlan p;
  p.manifest = absolute_path(manifest);
  const RunInputs in = resolve_run_inputs(p.manifest);
  p.name = in.name;
  std::vector<ShardItem> items;
  for (const auto& dir : in.buildings) {
    const BuildingInput b = load_building(dir);
    std::error_code ec;
    const auto bytes = fs::file_size(b.cloud, ec);
    if (ec) throw MissingInput(b.cloud, "cannot read the cloud's size: " + ec.message());
    p.buildings.push_back({b.id, absolute_path(b.dir), bytes, 0});
    items.push_back({b.id, bytes});
  }
  p.shards = shards > 0 ? shards : int(items.size());
  const auto groups = balance_shards(items, p.shards);
  for (std::size_t s = 0; s < groups.size(); ++s)
    for (const std::size_t i : groups[s]) p.buildings[i].shard = int(s);
  return p;
}

void write_plan(const fs::path& out, const ClusterPlan& plan) {
  ojson j;
  j["format"] = kPlanFormat;
  j["manifest"] = plan.manifest.string();
  j["name"] = plan.name;
  j["shards"] = plan.shards;
  j["run_args"] = plan.run_args;
  j["buildings"] = ojson::array();
  for (const auto& b : plan.buildings)
    j["buildings"].push_back({{"id", b.id}, {"dir", b.dir.string()}, {"cloud_bytes", b.cloud_bytes}, {"shard", b.shard}});
  j["shard_buildings"] = ojson::array();
  for (int s = 0; s < plan.shards; ++s) j["shard_buildings"].push_back(plan.buildings_of(s));
  write_text_atomic(plan_path(out), j.dump(1) + "\n");
}

ClusterPlan read_plan(const fs::path& out) {
  const fs::path f = plan_path(out);
  std::error_code ec;
  if (!fs::exists(f, ec)) throw MissingInput(f, "no cluster plan here (not a `jishou submit` output folder)");
  const ojson j = read_json(f);
  if (field<std::string>(j, "format", f) != kPlanFormat) throw DataError(f, "not a jishou cluster plan");
  ClusterPlan p;
  p.manifest = field<std::string>(j, "manifest", f);
  p.name = field<std::string>(j, "name", f);
  p.shards = field<int>(j, "shards", f);
  p.run_args = field<std::vector<std::string>>(j, "run_args", f);
  if (p.shards < 1) throw DataError(f, "'shards' must be at least 1");
  std::set<std::string> ids;
  for (const auto& b : field<ojson>(j, "buildings", f)) {
    ClusterBuilding cb;
    cb.id = field<std::string>(b, "id", f);
    cb.dir = field<std::string>(b, "dir", f);
    cb.cloud_bytes = field<std::uintmax_t>(b, "cloud_bytes", f);
    cb.shard = field<int>(b, "shard", f);
    if (cb.shard < 0 || cb.shard >= p.shards) throw DataError(f, fmt::format("building {}: shard {} out of range", cb.id, cb.shard));
    if (!ids.insert(cb.id).second) throw DataError(f, fmt::format("building {} listed twice", cb.id));
    p.buildings.push_back(std::move(cb));
  }
  return p;
}

// ---- submit --------------------------------------------------------------------------------------

SubmitResult submit_cluster_run(const SubmitSettings& s) {
  const fs::path out = absolute_path(s.out);
  if (out.string().find_first_of("%\\") != std::string::npos)
    throw UsageError(fmt::format("--out {}: Slurm's --output file patterns give '%' and '\\' a meaning; "
                                 "choose a folder without them", out.string()));
  if (!s.dry_run && is_cluster_run(out))
    throw UsageError(fmt::format("{} already holds a cluster run ({}): `jishou gather` it, resubmit its failed "
                                 "tasks with `jishou submit --resubmit-failed`, or give a new --out",
                                 out.string(), plan_path(out).string()));
  if (!s.dry_run && Ledger::exists(out))
    throw UsageError(fmt::format("{} already holds a local run ledger; give a new --out", out.string()));
  if (s.throttle < 0) throw UsageError("--throttle must be at least 0");
  SubmitResult r;
  r.plan = make_plan(s.manifest, s.shards);
  r.plan.run_args = {"run", r.plan.manifest.string(), "--out", out.string()};
  r.plan.run_args.insert(r.plan.run_args.end(), s.run_flags.begin(), s.run_flags.end());
  TaskScript t = s.script;
  t.run_args = r.plan.run_args;
  t.shards = r.plan.shards;
  if (t.jishou.empty()) t.jishou = fs::read_symlink("/proc/self/exe");
  r.script = sbatch_script(t);
  r.max_array_size = max_array_size(r.note);
  std::vector<int> all(std::size_t(r.plan.shards));
  for (int i = 0; i < r.plan.shards; ++i) all[std::size_t(i)] = i;
  r.shards = all;
  const auto chunks = split_array(all, r.max_array_size);
  for (const auto& c : chunks) r.commands.push_back(sbatch_argv(script_path(out), logs_path(out), c, s.throttle));
  if (s.dry_run) return r;
  write_plan(out, r.plan);
  write_text_atomic(script_path(out), r.script);
  write_jobs(out, {{"format", kJobsFormat}, {"submissions", ojson::array()}});
  std::error_code ec;
  fs::create_directories(logs_path(out), ec);
  if (ec) throw TemporaryFailure(fmt::format("{}: cannot create: {}", logs_path(out).string(), ec.message()));
  submit_commands(out, r, chunks, s.throttle, false);
  return r;
}

SubmitResult resubmit_failed(const fs::path& out_dir, int throttle, bool dry_run) {
  const fs::path out = absolute_path(out_dir);
  SubmitResult r;
  r.plan = read_plan(out);
  std::error_code ec;
  if (!fs::exists(script_path(out), ec)) throw MissingInput(script_path(out), "the run's array script is missing");
  r.script = read_file(script_path(out));
  const ojson st = cluster_status(out);
  if (st["queue"] != "ok")
    throw TemporaryFailure(fmt::format("cannot tell which tasks failed: {}", st["queue"].get<std::string>()));
  for (const auto& t : st["tasks"])
    if (t["state"] == "failed") r.shards.push_back(t["shard"].get<int>());
  if (r.shards.empty()) {
    r.note = "no failed tasks to resubmit";
    return r;
  }
  r.max_array_size = max_array_size(r.note);
  const auto chunks = split_array(r.shards, r.max_array_size);
  for (const auto& c : chunks) r.commands.push_back(sbatch_argv(script_path(out), logs_path(out), c, throttle));
  if (dry_run) return r;
  submit_commands(out, r, chunks, throttle, true);
  return r;
}

// ---- a task --------------------------------------------------------------------------------------

ShardRunResult run_shard(const fs::path& input, RunSettings st, const ShardSpec& shard) {
  st.out = absolute_path(st.out);
  const ClusterPlan plan = read_plan(st.out);
  const fs::path pf = plan_path(st.out);
  if (shard.count != plan.shards)
    throw DataError(pf, fmt::format("the plan has {} shards, the task was given --shard {}/{}", plan.shards, shard.index, shard.count));
  const fs::path manifest = absolute_path(input);
  if (manifest != plan.manifest)
    throw DataError(pf, fmt::format("planned for {}, the task was given {}", plan.manifest.string(), manifest.string()));
  std::vector<fs::path> listed, planned;
  for (const auto& d : resolve_run_inputs(manifest).buildings) listed.push_back(absolute_path(d));
  for (const auto& b : plan.buildings) planned.push_back(b.dir);
  if (listed != planned)
    throw DataError(manifest, fmt::format("lists other buildings than the plan {} (changed since submit?)", pf.string()));
  RunInputs inputs;
  inputs.name = plan.name;
  for (const auto& b : plan.buildings)
    if (b.shard == shard.index) inputs.buildings.push_back(b.dir);

  const fs::path tf = task_file(st.out, shard.index);
  const std::optional<ojson> prev = read_task_if_any(st.out, shard.index, plan.shards);
  const fs::path scratch = scratch_folder(shard.index);
  std::error_code ec;
  fs::remove_all(scratch, ec);
  fs::create_directories(scratch, ec);
  if (ec) throw TemporaryFailure(fmt::format("{}: cannot create the task's scratch folder: {}", scratch.string(), ec.message()));
  const int threads = st.threads > 0 ? st.threads : granted_cpus();
  st.threads = threads;
  cl::use_pocl_scratch(scratch / "pocl", threads);
  if (prev) {  // the earlier attempts' rows: done buildings and finished components are not redone
    Ledger l(scratch, true);
    for (const auto& r : (*prev)["runs"]) l.add_run(run_from_json(r, tf));
    import_buildings(*prev, tf, l, [](long long id) { return id; });
  }
  ojson task = {{"format", kTaskFormat}, {"shard", shard.index}, {"shards", plan.shards}, {"status", "running"}};
  task["buildings_planned"] = plan.buildings_of(shard.index);
  task["attempts"] = prev && prev->contains("attempts") ? (*prev)["attempts"] : ojson::array();
  task["attempts"].push_back({{"job", env_or("SLURM_JOB_ID", "")},
                              {"array_job", env_or("SLURM_ARRAY_JOB_ID", "")},
                              {"array_task", env_or("SLURM_ARRAY_TASK_ID", "")},
                              {"restart", env_or("SLURM_RESTART_COUNT", "0")},
                              {"host", hostname()},
                              {"pid", ::getpid()},
                              {"threads", threads},
                              {"started", unix_now()}});
  auto flush = [&](const std::string& status) {
    ojson j = task;
    j["status"] = status;
    const ojson rows = export_ledger(scratch);
    j["runs"] = rows["runs"];
    j["buildings"] = rows["buildings"];
    write_text_atomic(tf, j.dump(1) + "\n");
  };
  auto finish_attempt = [&](const std::string& status, int exit_code, const std::string& error) {
    auto& a = task["attempts"].back();
    a["finished"] = unix_now();
    a["status"] = status;
    a["exit_code"] = exit_code;
    if (!error.empty()) a["error"] = error;
    task["exit_code"] = exit_code;
    if (!error.empty()) task["error"] = error;
    else task.erase("error");
  };
  flush("running");

  st.ledger_dir = scratch;
  st.resume = prev.has_value();
  const auto user_progress = st.progress;
  const double slow_ms = env_number("JISHOU_TEST_SLOW_MS", 0);
  const double flush_s = env_number("JISHOU_TASK_FLUSH_S", 30);
  auto last_flush = std::chrono::steady_clock::now();
  st.progress = [&](const RunProgress& p) {
    if (user_progress) user_progress(p);
    if (slow_ms > 0) std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(slow_ms));
    const auto now = std::chrono::steady_clock::now();
    if (!p.last_building.empty() || std::chrono::duration<double>(now - last_flush).count() >= flush_s) {
      flush("running");
      last_flush = now;
    }
  };
  ShardRunResult res;
  auto record_error = [&](const std::string& status, int code, const std::string& what) {
    finish_attempt(status, code, what);
    try {
      flush(status);
    } catch (const std::exception& e) {
      log_error("{}: cannot write the task file: {}", tf.string(), e.what());
    }
    fs::remove_all(scratch, ec);
  };
  try {
    res.summary = run_buildings(inputs, st);
  } catch (const Error& e) {
    const int code = int(e.code());
    record_error(code == int(ExitCode::temp_fail) ? "retry" : "failed", code, e.what());
    throw;
  } catch (const std::exception& e) {
    record_error("failed", int(ExitCode::internal), e.what());
    throw;
  }
  const bool done = res.summary["status"] == "finished";
  res.exit_code = done ? 0 : kRequeueExit;
  finish_attempt(done ? "done" : "cancelled", res.exit_code, "");
  task["attempts"].back()["components_computed"] = res.summary["components_computed"];
  task["summary"] = res.summary;
  flush(done ? "done" : "cancelled");
  fs::remove_all(scratch, ec);
  return res;
}

// ---- status and gather ---------------------------------------------------------------------------

ojson cluster_status(const fs::path& out_dir) {
  const fs::path out = absolute_path(out_dir);
  const ClusterPlan plan = read_plan(out);
  const ojson jobs = read_jobs(out);
  const auto latest = latest_elements(jobs, out);
  QueueSnapshot q;
  if (jobs.is_null()) {
    q.error = "no jobs.json: the tasks were not submitted with `jishou submit`";
  } else {
    std::set<std::string> ids;
    for (const auto& [shard, el] : latest) ids.insert(el.first);
    q = query_queue(std::vector<std::string>(ids.begin(), ids.end()));
  }
  ojson j;
  j["out"] = out.string();
  j["cluster"] = true;
  j["name"] = plan.name;
  j["shards"] = plan.shards;
  j["queue"] = q.ok ? std::string("ok") : q.error;
  j["tasks"] = ojson::array();
  std::map<std::string, int> counts = {{"pending", 0}, {"running", 0}, {"done", 0}, {"failed", 0}, {"unknown", 0}};
  for (int s = 0; s < plan.shards; ++s) {
    const auto task = read_task_if_any(out, s, plan.shards);
    const auto el = latest.find(s);
    std::string slurm_state;
    if (el != latest.end()) {
      const auto it = q.states.find(el->second);
      slurm_state = it != q.states.end() ? it->second : "";
    }
    const std::string state = task_state(task, q, el != latest.end(), slurm_state);
    ++counts[state];
    ojson t = {{"shard", s}, {"state", state}, {"buildings", plan.buildings_of(s)}};
    t["job"] = el != latest.end() ? fmt::format("{}_{}", el->second.first, el->second.second) : "";
    t["slurm_state"] = slurm_state;
    int done = 0, rows = 0;
    if (task) {
      t["task_status"] = (*task)["status"];
      t["attempts"] = task->contains("attempts") ? (*task)["attempts"].size() : 0;
      for (const auto& b : (*task)["buildings"]) {
        if (b.value("status", "") != "pending") ++done;
        rows += int(b.value("rows", ojson::array()).size());
      }
      if (task->contains("error")) t["error"] = (*task)["error"];
    } else {
      t["task_status"] = "not started";
      t["attempts"] = 0;
    }
    t["buildings_finished"] = done;
    t["components_finished"] = rows;
    j["tasks"].push_back(t);
  }
  j["summary"] = counts;
  return j;
}

namespace {

// What gather collects from the task files beside the ledger it builds.
struct Gathered {
  std::vector<ojson> per_building, failed_buildings, tasks;
  std::set<std::string> config_hashes;
  int threads = 0;
  double first = 0, last = 0, task_seconds = 0, component_seconds = 0;
  std::size_t rows_total = 0;
};

// One shard's task file (when there is one) into the ledger `l` and the totals; its buildings
// that did not finish are planned as pending (failed when the task failed).
void gather_shard(const fs::path& out, const ClusterPlan& plan, int s, const ojson& st,
                  const std::map<std::string, int>& shard_of, Ledger& l, Gathered& g) {
  const auto task = read_task_if_any(out, s, plan.shards);
  std::set<std::string> finished;
  if (task) {
    const fs::path tf = task_file(out, s);
    std::map<long long, long long> run_ids;
    for (const auto& r : (*task)["runs"]) {
      LedgerRun lr = run_from_json(r, tf);
      const long long old = lr.id;
      lr.id = 0;
      run_ids[old] = l.add_run(lr);
      g.config_hashes.insert(lr.config_hash);
      g.threads = std::max(g.threads, lr.threads);
      if (g.first == 0 || lr.started < g.first) g.first = lr.started;
      if (lr.finished > 0) {
        g.last = std::max(g.last, lr.finished);
        g.task_seconds += lr.finished - lr.started;
      }
    }
    for (const auto& b : (*task)["buildings"]) {
      const std::string id = field<std::string>(b, "id", tf);
      const auto it = shard_of.find(id);
      if (it == shard_of.end() || it->second != s)
        throw DataError(tf, fmt::format("building {} is not in shard {} of the plan", id, s));
    }
    import_buildings(*task, tf, l, [&](long long id) {
      const auto it = run_ids.find(id);
      if (it == run_ids.end()) throw DataError(tf, fmt::format("a component row names run {}, which is not in the file", id));
      return it->second;
    });
    for (const auto& b : (*task)["buildings"]) {
      for (const auto& c : b["rows"]) g.component_seconds += c.value("seconds", 0.0);
      g.rows_total += b["rows"].size();
      const std::string bstatus = b["status"];
      if (bstatus == "pending") continue;
      finished.insert(b["id"].get<std::string>());
      ojson sum = b["summary"].get<std::string>().empty() ? ojson::object() : ojson::parse(b["summary"].get<std::string>());
      sum["seconds"] = b["seconds"];
      sum["shard"] = s;
      g.per_building.push_back(sum);
      if (bstatus == "failed")
        g.failed_buildings.push_back({{"id", b["id"]}, {"shard", s}, {"reason", "could not be loaded: " + b["error"].get<std::string>()}});
    }
  }
  for (const auto& id : plan.buildings_of(s)) {
    if (finished.count(id)) continue;
    if (!l.building(id)) {  // never started: pending, without hashes (a local --resume redoes it)
      LedgerBuilding lb;
      lb.id = id;
      for (const auto& b : plan.buildings)
        if (b.id == id) lb.dir = b.dir.string();
      l.plan_building(lb, false);
    }
    g.per_building.push_back({{"building", id}, {"status", "pending"}, {"shard", s}});
    if (st["state"] == "failed") {
      std::string why = st.contains("error") ? st["error"].get<std::string>()
                                             : "the task ended without finishing (killed, cancelled or out of time)";
      g.failed_buildings.push_back({{"id", id}, {"shard", s}, {"reason", "task failed: " + why}});
    }
  }
  g.tasks.push_back({{"shard", s}, {"state", st["state"]}, {"job", st["job"]}, {"attempts", st["attempts"]}});
}

// The gathered ledger (closed, WAL checkpointed) moved in as OUT/ledger.sqlite: copied beside it,
// fsynced, renamed over it, never leaving a stale -wal beside it.
void install_gathered_ledger(const fs::path& tmp, const fs::path& out) {
  std::error_code ec;
  const fs::path staged = out / ".ledger.sqlite.gather";
  fs::copy_file(tmp / kLedgerFile, staged, fs::copy_options::overwrite_existing, ec);
  if (ec) {
    fs::remove_all(tmp, ec);
    throw TemporaryFailure(fmt::format("{}: cannot copy the gathered ledger: {}", staged.string(), ec.message()));
  }
  fs::remove_all(tmp, ec);
  if (const int fd = ::open(staged.c_str(), O_RDONLY); fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
  for (const char* side : {"ledger.sqlite-wal", "ledger.sqlite-shm"}) fs::remove(out / side, ec);
  fs::rename(staged, out / kLedgerFile, ec);
  if (ec) throw TemporaryFailure(fmt::format("{}: cannot move the gathered ledger in: {}", (out / kLedgerFile).string(), ec.message()));
}

ojson gather_summary(const fs::path& out, const ClusterPlan& plan, const ojson& status, Gathered& g) {
  std::sort(g.per_building.begin(), g.per_building.end(), [](const ojson& a, const ojson& b) {
    return a.value("building", std::string()) < b.value("building", std::string());
  });
  const ojson totals = complex_totals(g.per_building);
  const auto& counts = status["summary"];
  ojson s;
  s["out"] = out.string();
  s["name"] = plan.name;
  s["cluster"] = true;
  s["status"] = counts["done"].get<int>() == plan.shards ? "finished" : "incomplete";
  s["shards"] = plan.shards;
  s["tasks"] = counts;
  s["threads"] = g.threads;
  const double wall = g.last > g.first ? g.last - g.first : 0.0;
  s["seconds"] = wall;
  s["task_seconds"] = g.task_seconds;
  int finished_buildings = 0;
  for (const auto& b : g.per_building)
    if (b["status"] != "pending") ++finished_buildings;
  s["buildings"] = plan.buildings.size();
  s["buildings_finished"] = finished_buildings;
  s["components"] = totals["components"];
  s["components_computed"] = g.rows_total;
  s["placed"] = totals["placed"];
  s["rejected"] = totals["rejected"];
  s["skipped"] = totals["skipped"];
  s["components_per_second"] = wall > 0 ? double(totals["components"].get<int>()) / wall : 0.0;
  s["component_seconds_mean"] = g.rows_total ? g.component_seconds / double(g.rows_total) : 0.0;
  if (totals.contains("accuracy")) s["accuracy"] = totals["accuracy"];
  s["failed_buildings"] = g.failed_buildings;
  s["task_list"] = g.tasks;
  s["per_building"] = g.per_building;
  return s;
}

}  // namespace

ojson gather_cluster_run(const fs::path& out_dir) {
  const fs::path out = absolute_path(out_dir);
  const ClusterPlan plan = read_plan(out);
  const ojson status = cluster_status(out);
  static std::atomic<int> counter{0};
  const fs::path tmp = fs::temp_directory_path() / fmt::format("jishou-gather-{}-{}", ::getpid(), counter++);
  std::error_code ec;
  fs::remove_all(tmp, ec);
  std::map<std::string, int> shard_of;
  for (const auto& b : plan.buildings) shard_of[b.id] = b.shard;
  Gathered g;
  try {
    Ledger l(tmp, true);
    for (int s = 0; s < plan.shards; ++s) gather_shard(out, plan, s, status["tasks"][std::size_t(s)], shard_of, l, g);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  if (g.config_hashes.size() > 1)
    log_warn("the tasks of {} ran with {} different settings (config hashes); the ledger holds them all",
             out.string(), g.config_hashes.size());
  install_gathered_ledger(tmp, out);
  const ojson s = gather_summary(out, plan, status, g);
  write_text_atomic(out / "summary.json", s.dump(1) + "\n");
  write_run_exports(out, s, ExportSettings{});  // the complex's report and CityJSON over every task's buildings
  return s;
}

}  // namespace jishou
