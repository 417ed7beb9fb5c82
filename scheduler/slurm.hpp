// Slurm from jishou: the sbatch array script of a cluster run (safe quoting, validated #SBATCH
// values), array specs split at the cluster's MaxArraySize, and sbatch / squeue / scontrol run
// through fork/exec with an argv (never a shell command line built from strings).
#pragma once
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace jishou {

// ---- processes -----------------------------------------------------------------------------------

struct ProcessResult {
  bool started = false;  // false: the program could not be run (not installed); `err` says why
  int exit_code = -1;    // exit status, 128 + signal when killed, 124 when it timed out
  std::string out, err;
};
// Runs argv[0] (looked up on PATH) with argv, stdin /dev/null, stdout and stderr captured; the
// child is killed after `timeout_s`. Never throws for the child's failures.
ProcessResult run_process(const std::vector<std::string>& argv, double timeout_s = 120);

// `s` as one POSIX shell word: single-quoted, each ' written as '\''.
std::string shell_quote(std::string_view s);
// The words of argv, each quoted where needed, joined by spaces (for printing commands).
std::string shell_join(const std::vector<std::string>& argv);

// ---- the array script ----------------------------------------------------------------------------

inline constexpr int kRequeueExit = 75;  // a task exiting 75 requeues itself (TemporaryFailure)
inline constexpr int kMaxRequeues = 5;   // … at most this many times (SLURM_RESTART_COUNT)

struct TaskScript {
  std::string job_name = "jishou";  // letters, digits, '_', '-', '.'
  std::string partition;            // empty: the cluster's default partition
  int cpus_per_task = 1;
  std::string time;                 // --time (e.g. 4:00:00 or 1-00:00:00); empty: the partition's
  std::filesystem::path jishou;     // the jishou binary the tasks run
  std::vector<std::string> run_args;  // arguments after the binary, e.g. {"run", MANIFEST, "--out", DIR, ...}
  int shards = 1;                   // N of --shard I/N
};
// The bash script of an array task: #SBATCH options (--open-mode=append, --signal=B:USR1@120,
// --requeue), shard I = $1 (the array job's offset) + SLURM_ARRAY_TASK_ID, USR1/TERM forwarded to
// jishou, `scontrol requeue` on exit 75 unless the job was terminated. UsageError for a bad value.
std::string sbatch_script(const TaskScript& t);

// An sbatch --array spec: indices (ascending, unique) as ranges "0-4,7,9-10", then "%throttle"
// when throttle > 0.
std::string array_spec(const std::vector<int>& indices, int throttle);

// Shards grouped into array jobs whose task ids stay below `max_array_size` (Slurm's
// MaxArraySize: the highest task id is one less): shard s goes to chunk s / M as task s % M.
struct ArrayChunk {
  int offset = 0;          // shard of task id 0
  std::vector<int> tasks;  // task ids (shard − offset), ascending
};
std::vector<ArrayChunk> split_array(std::vector<int> shards, int max_array_size);

// argv of one submission: sbatch --parsable --array=SPEC --output=LOGS/task-%A_%a.out SCRIPT OFFSET.
std::vector<std::string> sbatch_argv(const std::filesystem::path& script, const std::filesystem::path& log_dir,
                                     const ArrayChunk& chunk, int throttle);

// The job id of `sbatch --parsable` output ("123" or "123;cluster"); DataError otherwise.
std::string parse_sbatch_job_id(const std::string& out);
// MaxArraySize from `scontrol show config` output; 1001 (Slurm's default) when absent.
int parse_max_array_size(const std::string& show_config);

// ---- the queue -----------------------------------------------------------------------------------

// Array elements of `squeue -h -r --states=all -o %F|%K|%T` output: (array job id, task id) → state.
std::map<std::pair<std::string, int>, std::string> parse_squeue(const std::string& out);
// True for the states of a job that is still queued or running (PENDING, RUNNING, REQUEUED, …).
bool slurm_state_active(const std::string& state);

// Runs squeue for the given array job ids; nullopt-like: `ok` false when squeue is not there or fails.
struct QueueSnapshot {
  bool ok = false;
  std::string error;
  std::map<std::pair<std::string, int>, std::string> states;
};
QueueSnapshot query_queue(const std::vector<std::string>& job_ids);

}  // namespace jishou
