// The overhead of the cluster path against the run it serves, in one process on this machine: a
// synthetic complex (JISHOU_CLUSTER_BENCH_BUILDINGS, default 20) run locally with `run_buildings`
// (the baseline), then the cluster path: submit's own work (plan by cloud size, plan.json, the
// array script, jobs.json; sbatch itself excluded), every shard run as its array task would
// (`run_shard`: scratch ledger, task-file flushes), and gather (task files → ledger.sqlite and
// summary.json). Prints (submit + gather) / local run time, the task overhead, the measured cost
// per component, and from it a paper estimate of nodes × hours for a 1,000-building complex.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "synth/truth_scoring.hpp"
#include "library/atomic_file.hpp"
#include "library/cpus.hpp"
#include "synth/starter_library.hpp"
#include "scheduler/cluster_run.hpp"
#include "scheduler/run.hpp"
#include "synth/synth.hpp"

namespace {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

int env_int(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::max(1, std::atoi(v)) : fallback;
}

}  // namespace

int main() {
  using namespace jishou;
  const int n = env_int("JISHOU_CLUSTER_BENCH_BUILDINGS", 20);
  const int shards = env_int("JISHOU_CLUSTER_BENCH_SHARDS", 4);
  const int threads = env_int("JISHOU_CLUSTER_BENCH_THREADS", 2);
  std::printf("cores: %d granted; %d buildings, %d shards, %d threads per run\n", granted_cpus(), n, shards, threads);
  const fs::path root = fs::temp_directory_path() / "jishou-cluster-bench";
  fs::remove_all(root);
  const Library lib = starter_library();
  synth_complex(lib, n, 2024, root / "site");
  const fs::path manifest = root / "site" / "complex.toml";

  // Baseline: the local run.
  RunSettings st;
  st.library = lib.dir;
  st.scorer = truth_scorer_factory();
  st.threads = threads;
  st.out = root / "local";
  auto t = Clock::now();
  const auto local = run_buildings(resolve_run_inputs(manifest), st);
  const double t_local = since(t);
  const int components = local["components"];

  // Submit's work (no sbatch): plan, plan.json, script, jobs.json.
  const fs::path out = root / "cluster";
  t = Clock::now();
  SubmitSettings ss;
  ss.manifest = manifest;
  ss.out = out;
  ss.shards = shards;
  ss.dry_run = true;
  ss.script.cpus_per_task = threads;
  SubmitResult sub = submit_cluster_run(ss);
  write_plan(out, sub.plan);
  write_text_atomic(out / kClusterDir / "job.sbatch", sub.script);
  const double t_submit = since(t);

  // The array tasks, one after the other.
  double t_tasks = 0, t_task_max = 0;
  for (int i = 0; i < shards; ++i) {
    RunSettings ts;
    ts.library = lib.dir;
    ts.scorer = truth_scorer_factory();
    ts.threads = threads;
    ts.out = out;
    t = Clock::now();
    run_shard(manifest, ts, ShardSpec{i, shards});
    const double s = since(t);
    t_tasks += s;
    t_task_max = std::max(t_task_max, s);
  }
  t = Clock::now();
  const auto gathered = gather_cluster_run(out);
  const double t_gather = since(t);
  if (gathered["placed"] != local["placed"] || gathered["components"] != local["components"]) {
    std::fprintf(stderr, "cluster_bench: the gathered counts differ from the local run\n");
    return 1;
  }

  const double core_s_per_component = t_local * threads / std::max(1, components);
  std::printf("local run:        %.2f s  (%d components, %.3f s/component at %d threads = %.3f core-s/component)\n",
              t_local, components, t_local / components, threads, core_s_per_component);
  std::printf("submit (no sbatch): %.4f s   gather: %.4f s\n", t_submit, t_gather);
  std::printf("overhead (submit + gather) / local run: %.3f %%  (goal < 5 %%)\n", 100 * (t_submit + t_gather) / t_local);
  std::printf("tasks run in turn: %.2f s = %.2f x the local run (same work; on a shared machine the load differs "
              "between the two); slowest task %.2f s = the wall time with %d nodes\n",
              t_tasks, t_tasks / t_local, t_task_max, shards);
  // Paper estimate for 1,000 buildings of the same mix, on 32-core nodes at the measured cost per
  // core (assumes it holds at 32 threads per node, as it did from 1 to 2 threads here).
  const double per_building = double(components) / n;
  const double comps_1000 = 1000 * per_building;
  const double core_hours = comps_1000 * core_s_per_component / 3600;
  const double node_hours = core_hours / 32;
  std::printf("1,000 buildings ≈ %.0f components ≈ %.1f core-hours ≈ %.2f node-hours on 32-core nodes "
              "(one node: %.0f min; 10 nodes: %.0f min)\n",
              comps_1000, core_hours, node_hours, node_hours * 60, node_hours * 6);
  fs::remove_all(root);
  return 0;
}
