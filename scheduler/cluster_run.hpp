// A run of a complex on a Slurm cluster: `jishou submit` writes the shard plan (DIR/cluster/plan.json)
// and the array script and submits it; each array task runs `jishou run MANIFEST --out DIR --shard I/N`
// with its ledger in node-local scratch and its results in DIR/cluster/task-I.json (atomic, rewritten
// after each finished building, every flush interval and on a signal, so a requeued task resumes
// from it); `jishou gather DIR` builds DIR/ledger.sqlite (one writer, on local disk, then moved in)
// and DIR/summary.json from the task files. No SQLite file is ever shared between nodes.
#pragma once
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "scheduler/run.hpp"
#include "scheduler/shard.hpp"
#include "scheduler/slurm.hpp"

namespace jishou {

inline constexpr const char* kClusterDir = "cluster";  // DIR/cluster/: plan, script, jobs, task files, logs

struct ClusterBuilding {
  std::string id;
  std::filesystem::path dir;   // absolute
  std::uintmax_t cloud_bytes = 0;
  int shard = 0;
};

// What every task and gather read: the manifest, the shards and their buildings, the task command.
struct ClusterPlan {
  std::filesystem::path manifest;           // absolute
  std::string name;                         // complex name
  int shards = 1;
  std::vector<ClusterBuilding> buildings;   // manifest order
  std::vector<std::string> run_args;        // every task: jishou <run_args> --shard I/N
  std::vector<std::string> buildings_of(int shard) const;  // ids, manifest order
};

// Shards the complex (manifest or building folder) by cloud file size; shards 0 = one per building.
ClusterPlan make_plan(const std::filesystem::path& manifest, int shards);
void write_plan(const std::filesystem::path& out, const ClusterPlan& plan);
// DIR/cluster/plan.json; MissingInput when absent, DataError when malformed.
ClusterPlan read_plan(const std::filesystem::path& out);
bool is_cluster_run(const std::filesystem::path& out);
std::filesystem::path task_file(const std::filesystem::path& out, int shard);

// ---- submit --------------------------------------------------------------------------------------

struct SubmitSettings {
  std::filesystem::path manifest, out;
  int shards = 0;                      // 0: one per building
  int throttle = 0;                    // %K: tasks of one array job running at once (0: no limit)
  TaskScript script;                   // job name, partition, cpus, time, binary (run_args filled here)
  std::vector<std::string> run_flags;  // result-changing run options (--seed 3 …) passed to every task
  bool dry_run = false;                // write nothing, submit nothing: the script and commands only
};

struct SubmitResult {
  ClusterPlan plan;
  std::string script;                             // the sbatch script text
  std::vector<std::vector<std::string>> commands; // sbatch argv, one per array job
  std::vector<std::string> job_ids;               // submitted (empty on a dry run)
  std::vector<int> shards;                        // shards submitted
  int max_array_size = 0;
  std::string note;                               // e.g. "scontrol not found: MaxArraySize 1001 assumed"
};

// Plans, writes DIR/cluster/{plan.json, job.sbatch, jobs.json}, submits with `sbatch --parsable`
// (one array job per MaxArraySize chunk). UsageError when DIR already holds a cluster run or the
// out path holds a character Slurm's --output patterns interpret; TemporaryFailure when sbatch fails.
SubmitResult submit_cluster_run(const SubmitSettings& s);

// Resubmits the shards whose tasks failed (ended without finishing; not pending or running) as
// `--array=<list>`. TemporaryFailure when the queue cannot be read.
SubmitResult resubmit_failed(const std::filesystem::path& out, int throttle, bool dry_run);

// ---- a task --------------------------------------------------------------------------------------

struct ShardRunResult {
  nlohmann::ordered_json summary;  // run_buildings' summary of the shard
  int exit_code = 0;               // 0 done, 75 cancelled (signal) and worth running again
};
// `jishou run INPUT --out DIR --shard I/N`: the buildings of shard I of DIR's plan, threads from the
// CPUs granted (SLURM_CPUS_PER_TASK), ledger and PoCL cache in node-local scratch
// ($SLURM_TMPDIR, $TMPDIR or /tmp), results in DIR/cluster/task-I.json. Errors are recorded in the
// task file and rethrown (DataError: exit 65, not retried; TemporaryFailure: 75).
// JISHOU_TASK_FLUSH_S (default 30) is the longest time between two task-file writes;
// JISHOU_TEST_SLOW_MS delays every component row (tests).
ShardRunResult run_shard(const std::filesystem::path& input, RunSettings settings, const ShardSpec& shard);

// ---- status and gather ---------------------------------------------------------------------------

// Tasks pending, running, done, failed (unknown when the queue cannot be read), each with its
// buildings, attempts and the Slurm job of its latest submission.
nlohmann::ordered_json cluster_status(const std::filesystem::path& out);

// Ingests every task file into DIR/ledger.sqlite (built in a local temp folder, moved in atomically),
// writes DIR/summary.json (the counts of a local run's summary, per building, failed buildings and
// tasks) and returns it.
nlohmann::ordered_json gather_cluster_run(const std::filesystem::path& out);

}  // namespace jishou
