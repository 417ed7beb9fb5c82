#include "scheduler/slurm.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <sstream>

#include "library/error.hpp"

extern char** environ;

namespace jishou {
namespace fs = std::filesystem;

ProcessResult run_process(const std::vector<std::string>& argv, double timeout_s) {
  ProcessResult r;
  if (argv.empty()) {
    r.err = "no program given";
    return r;
  }
  int out_pipe[2], err_pipe[2];
  if (::pipe2(out_pipe, O_CLOEXEC) != 0) {
    r.err = std::string("pipe: ") + std::strerror(errno);
    return r;
  }
  if (::pipe2(err_pipe, O_CLOEXEC) != 0) {
    r.err = std::string("pipe: ") + std::strerror(errno);
    ::close(out_pipe[0]);
    ::close(out_pipe[1]);
    return r;
  }
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&fa, out_pipe[1], 1);
  posix_spawn_file_actions_adddup2(&fa, err_pipe[1], 2);
  std::vector<std::string> copy = argv;
  std::vector<char*> args;
  for (auto& a : copy) args.push_back(a.data());
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = ::posix_spawnp(&pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  if (rc != 0) {
    r.err = fmt::format("cannot run {}: {}", argv[0], std::strerror(rc));
    ::close(out_pipe[0]);
    ::close(err_pipe[0]);
    return r;
  }
  r.started = true;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  std::string* sinks[2] = {&r.out, &r.err};
  int open_fds = 2;
  bool timed_out = false;
  char buf[65536];
  while (open_fds > 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      timed_out = true;
      break;
    }
    const int n = ::poll(fds, 2, int(std::min<long long>(left.count(), 1000)));
    if (n < 0 && errno != EINTR) break;
    for (int i = 0; i < 2; ++i) {
      if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      const ssize_t got = ::read(fds[i].fd, buf, sizeof buf);
      if (got > 0) {
        sinks[i]->append(buf, std::size_t(got));
      } else if (got == 0 || errno != EINTR) {
        ::close(fds[i].fd);
        fds[i].fd = -1;
        --open_fds;
      }
    }
  }
  for (auto& f : fds)
    if (f.fd >= 0) ::close(f.fd);
  if (timed_out) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (timed_out) {
    r.exit_code = 124;
    r.err += fmt::format("\n{} timed out after {:.0f} s", argv[0], timeout_s);
  } else {
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  return r;
}

std::string shell_quote(std::string_view s) {
  std::string q = "'";
  for (const char c : s) {
    if (c == '\'') q += "'\\''";
    else q += c;
  }
  return q + "'";
}

std::string shell_join(const std::vector<std::string>& argv) {
  std::string out;
  for (const auto& a : argv) {
    if (!out.empty()) out += ' ';
    const bool plain = !a.empty() && std::all_of(a.begin(), a.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || std::strchr("_-./=:,%+@", c);
    });
    out += plain ? a : shell_quote(a);
  }
  return out;
}

namespace {

// A value for an #SBATCH line: only the characters `allowed` (besides letters and digits), so no
// newline or shell syntax can reach the script.
void check_value(const char* option, const std::string& v, const char* allowed) {
  for (const char c : v)
    if (!std::isalnum(static_cast<unsigned char>(c)) && !std::strchr(allowed, c))
      throw UsageError(fmt::format("{} '{}': only letters, digits and '{}' are allowed", option, v, allowed));
}

}  // namespace

std::string sbatch_script(const TaskScript& t) {
  if (t.job_name.empty()) throw UsageError("the job name is empty");
  check_value("job name", t.job_name, "_-.");
  check_value("--partition", t.partition, "_-.,");
  check_value("--time", t.time, ":-");
  if (t.cpus_per_task < 1) throw UsageError(fmt::format("--cpus-per-task {}: give at least 1", t.cpus_per_task));
  if (t.shards < 1) throw UsageError("a cluster run needs at least one shard");
  std::vector<std::string> cmd = {t.jishou.string()};
  cmd.insert(cmd.end(), t.run_args.begin(), t.run_args.end());
  std::string quoted;
  for (const auto& a : cmd) quoted += shell_quote(a) + " ";
  std::string s = "#!/bin/bash\n";
  s += "# A jishou cluster task, written by `jishou submit`: shard I of N, I = $1 (this array job's\n";
  s += "# offset) + SLURM_ARRAY_TASK_ID. jishou writes DIR/cluster/task-I.json; gather with `jishou gather DIR`.\n";
  s += fmt::format("#SBATCH --job-name={}\n", t.job_name);
  s += "#SBATCH --ntasks=1\n";
  s += fmt::format("#SBATCH --cpus-per-task={}\n", t.cpus_per_task);
  if (!t.partition.empty()) s += fmt::format("#SBATCH --partition={}\n", t.partition);
  if (!t.time.empty()) s += fmt::format("#SBATCH --time={}\n", t.time);
  s += "#SBATCH --open-mode=append\n";
  s += "#SBATCH --signal=B:USR1@120\n";
  s += "#SBATCH --requeue\n";
  s += "set -u\n";
  s += "offset=${1:-0}\n";
  s += "shard=$((offset + SLURM_ARRAY_TASK_ID))\n";
  s += fmt::format(
      "echo \"jishou task: shard $shard/{} job ${{SLURM_JOB_ID:-}} (${{SLURM_ARRAY_JOB_ID:-}}_${{SLURM_ARRAY_TASK_ID}}) "
      "host $(hostname) restart ${{SLURM_RESTART_COUNT:-0}} $(date -u +%Y-%m-%dT%H:%M:%SZ)\"\n",
      t.shards);
  s += "# USR1 (the time limit is near) and TERM (scancel, requeue) go on to jishou, which finishes or\n";
  s += "# abandons the component in hand, writes its task file and exits 75.\n";
  s += "child= stop= nsig=0\n";
  s += "trap 'stop=USR1; nsig=$((nsig + 1)); [ -n \"$child\" ] && kill -USR1 \"$child\" 2>/dev/null' USR1\n";
  s += "trap 'stop=TERM; nsig=$((nsig + 1)); [ -n \"$child\" ] && kill -TERM \"$child\" 2>/dev/null' TERM\n";
  s += quoted + fmt::format("--shard \"$shard/{}\" &\n", t.shards);
  s += "child=$!\n";
  s += "[ -n \"$stop\" ] && kill -\"$stop\" \"$child\" 2>/dev/null\n";
  s += "while :; do  # a trapped signal interrupts wait: wait again for jishou's own status\n";
  s += "  before=$nsig\n";
  s += "  wait \"$child\"; rc=$?\n";
  s += "  [ \"$nsig\" = \"$before\" ] && break\n";
  s += "done\n";
  s += fmt::format(
      "# {}: a retryable fault or the time limit: run again (it resumes from its task file), unless the\n"
      "# job was terminated (scancel) or has been requeued {} times.\n",
      kRequeueExit, kMaxRequeues);
  s += fmt::format("if [ \"$rc\" -eq {} ] && [ \"$stop\" != TERM ] && [ \"${{SLURM_RESTART_COUNT:-0}}\" -lt {} ]; then\n",
                   kRequeueExit, kMaxRequeues);
  s += "  echo \"jishou task: exit $rc, requeueing job ${SLURM_JOB_ID:-}\"\n";
  s += "  scontrol requeue \"${SLURM_JOB_ID:-}\"\n";
  s += "fi\n";
  s += "exit \"$rc\"\n";
  return s;
}

std::string array_spec(const std::vector<int>& indices, int throttle) {
  std::string s;
  for (std::size_t i = 0; i < indices.size();) {
    std::size_t j = i;
    while (j + 1 < indices.size() && indices[j + 1] == indices[j] + 1) ++j;
    if (!s.empty()) s += ',';
    s += j == i ? std::to_string(indices[i]) : fmt::format("{}-{}", indices[i], indices[j]);
    i = j + 1;
  }
  if (throttle > 0) s += fmt::format("%{}", throttle);
  return s;
}

std::vector<ArrayChunk> split_array(std::vector<int> shards, int max_array_size) {
  if (max_array_size < 1) throw DataError(fmt::format("MaxArraySize {} is not a usable array size", max_array_size));
  std::sort(shards.begin(), shards.end());
  shards.erase(std::unique(shards.begin(), shards.end()), shards.end());
  std::vector<ArrayChunk> out;
  for (const int s : shards) {
    const int offset = s / max_array_size * max_array_size;
    if (out.empty() || out.back().offset != offset) out.push_back({offset, {}});
    out.back().tasks.push_back(s - offset);
  }
  return out;
}

std::vector<std::string> sbatch_argv(const fs::path& script, const fs::path& log_dir, const ArrayChunk& chunk,
                                     int throttle) {
  return {"sbatch",
          "--parsable",
          "--array=" + array_spec(chunk.tasks, throttle),
          "--output=" + (log_dir / "task-%A_%a.out").string(),
          script.string(),
          std::to_string(chunk.offset)};
}

std::string parse_sbatch_job_id(const std::string& out) {
  std::string id = out.substr(0, out.find_first_of(";\n"));
  while (!id.empty() && std::isspace(static_cast<unsigned char>(id.back()))) id.pop_back();
  if (id.empty() || !std::all_of(id.begin(), id.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); }))
    throw DataError(fmt::format("sbatch --parsable printed '{}', not a job id", out));
  return id;
}

int parse_max_array_size(const std::string& show_config) {
  std::istringstream in(show_config);
  std::string line;
  while (std::getline(in, line)) {
    const auto eq = line.find('=');
    if (eq == std::string::npos) continue;
    std::string key = line.substr(0, eq);
    while (!key.empty() && std::isspace(static_cast<unsigned char>(key.back()))) key.pop_back();
    if (key != "MaxArraySize") continue;
    const std::string v = line.substr(eq + 1);
    char* end = nullptr;
    const long n = std::strtol(v.c_str(), &end, 10);
    if (end == v.c_str() || n < 1) throw DataError(fmt::format("scontrol show config: MaxArraySize '{}'", v));
    return int(n);
  }
  return 1001;
}

std::map<std::pair<std::string, int>, std::string> parse_squeue(const std::string& out) {
  std::map<std::pair<std::string, int>, std::string> m;
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line)) {
    const auto a = line.find('|'), b = line.rfind('|');
    if (a == std::string::npos || a == b) continue;
    const std::string job = line.substr(0, a), task = line.substr(a + 1, b - a - 1);
    std::string state = line.substr(b + 1);
    while (!state.empty() && std::isspace(static_cast<unsigned char>(state.back()))) state.pop_back();
    char* end = nullptr;
    const long t = std::strtol(task.c_str(), &end, 10);
    if (end == task.c_str() || *end != '\0') continue;  // not an array element (N/A)
    m[{job, int(t)}] = state;
  }
  return m;
}

bool slurm_state_active(const std::string& state) {
  static const char* const active[] = {"PENDING",  "RUNNING",      "CONFIGURING",  "COMPLETING", "REQUEUED",
                                       "REQUEUE_FED", "REQUEUE_HOLD", "RESIZING", "SUSPENDED",  "SIGNALING",
                                       "STAGE_OUT", "RESV_DEL_HOLD", "STOPPED"};
  return std::any_of(std::begin(active), std::end(active), [&](const char* a) { return state == a; });
}

QueueSnapshot query_queue(const std::vector<std::string>& job_ids) {
  QueueSnapshot q;
  if (job_ids.empty()) {
    q.ok = true;
    return q;
  }
  std::string list;
  for (const auto& j : job_ids) {
    if (!list.empty()) list += ',';
    list += j;
  }
  const ProcessResult r = run_process({"squeue", "-h", "-r", "--states=all", "-j", list, "-o", "%F|%K|%T"}, 60);
  if (!r.started) {
    q.error = r.err;
    return q;
  }
  if (r.exit_code != 0) {
    // Jobs long finished are forgotten by slurmctld (MinJobAge): squeue then refuses the ids.
    if (r.err.find("Invalid job id") != std::string::npos) {
      q.ok = true;
      return q;
    }
    q.error = fmt::format("squeue exited {}: {}", r.exit_code, r.err);
    return q;
  }
  q.ok = true;
  q.states = parse_squeue(r.out);
  return q;
}

}  // namespace jishou
