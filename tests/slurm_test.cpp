// A real single-node Slurm (Debian's slurm-wlm and munge, started here in a temp folder, stopped by
// PID afterwards even when the test fails): a 3-building synthetic complex submitted as an array
// (MaxArraySize 2, so two array jobs), one task requeued mid-run (`scontrol requeue`) and another
// killed (kill -9) then resubmitted with --resubmit-failed; gather; the results equal a local run.
// Skipped, saying why, where Slurm is not installed or cannot start; CI installs it and runs it.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "library/atomic_file.hpp"
#include "scheduler/cluster_run.hpp"
#include "scheduler/slurm.hpp"
#include "tests/cluster_support.hpp"
#include "tests/test_support.hpp"

namespace jishou {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using test::run_cli;

// The first process (other than ours) whose name is one of Slurm's or munge's daemons, or 0.
pid_t running_daemon(std::string& name) {
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string pid = e.path().filename().string();
    if (pid.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream in(e.path() / "comm");
    std::string comm;
    std::getline(in, comm);
    if (comm == "slurmctld" || comm == "slurmd") {
      name = comm;
      return pid_t(std::stol(pid));
    }
  }
  return 0;
}

std::string tail_of(const fs::path& file, std::size_t n = 600) {
  std::error_code ec;
  if (!fs::exists(file, ec)) return "";
  const std::string s = read_file(file);
  return s.size() > n ? s.substr(s.size() - n) : s;
}

// munged, slurmctld and slurmd with their own key, socket, ports, state and logs under `dir`, each
// wrapped in `timeout` so that none outlives a killed test by more than a few minutes.
class LocalSlurm {
 public:
  explicit LocalSlurm(const fs::path& dir) : dir_(dir), env_({{"SLURM_CONF", (dir / "slurm.conf").string()}}) {
    for (const char* p : {"/usr/sbin/munged", "/usr/sbin/slurmctld", "/usr/sbin/slurmd", "/usr/bin/sbatch",
                          "/usr/bin/squeue", "/usr/bin/scontrol", "/usr/bin/sinfo", "/usr/bin/scancel"})
      if (!fs::exists(p)) {
        error = std::string(p) + " is not installed (scripts/setup.sh installs slurm-wlm and munge)";
        return;
      }
    std::string other;
    if (const pid_t p = running_daemon(other)) {
      error = fmt::format("a {} is already running here (pid {}); not starting a test Slurm beside it", other, p);
      return;
    }
    start();
    if (!error.empty()) stop();
  }
  ~LocalSlurm() { stop(); }
  LocalSlurm(const LocalSlurm&) = delete;
  LocalSlurm& operator=(const LocalSlurm&) = delete;

  std::string error;  // why Slurm is not usable here (then the test skips)
  std::string logs() const {
    return fmt::format("slurmctld: {}\nslurmd: {}\nmunged: {}", tail_of(dir_ / "slurmctld.log"),
                       tail_of(dir_ / "slurmd.log"), tail_of(dir_ / "munged.out"));
  }

 private:
  void start() {
    for (const char* d : {"state", "spool", "munge", "sock"}) fs::create_directories(dir_ / d);
    ::chmod((dir_ / "munge").c_str(), 0700);
    ::chmod((dir_ / "sock").c_str(), 0755);
    std::string key;
    std::ifstream rnd("/dev/urandom", std::ios::binary);
    key.resize(1024);
    rnd.read(key.data(), std::streamsize(key.size()));
    test::write_bytes(dir_ / "munge" / "key", key);
    ::chmod((dir_ / "munge" / "key").c_str(), 0400);
    const fs::path sock = dir_ / "sock" / "munge.sock";
    pids_.push_back(test::spawn({"timeout", "-k", "5", "420", "/usr/sbin/munged", "-F", "-f", fmt::format("--socket={}", sock.string()),
                                 fmt::format("--key-file={}", (dir_ / "munge" / "key").string()),
                                 fmt::format("--pid-file={}", (dir_ / "munge" / "pid").string()),
                                 fmt::format("--log-file={}", (dir_ / "munge" / "log").string()),
                                 fmt::format("--seed-file={}", (dir_ / "munge" / "seed").string())},
                                dir_ / "munged.out"));
    if (!test::wait_for([&] { return fs::exists(sock); }, 10)) {
      error = fmt::format("munged did not start: {}", tail_of(dir_ / "munged.out"));
      return;
    }
    char host[256] = {};
    ::gethostname(host, sizeof host - 1);
    std::string h = host;
    h = h.substr(0, h.find('.'));
    const std::string d = dir_.string();
    std::string conf = fmt::format(
        "ClusterName=jishoutest\nSlurmctldHost={0}(127.0.0.1)\nSlurmctldPort=16817\nSlurmdPort=16818\n"
        "SlurmUser=root\nSlurmdUser=root\nAuthType=auth/munge\nCredType=cred/munge\nAuthInfo=socket={1}\n"
        "StateSaveLocation={2}/state\nSlurmdSpoolDir={2}/spool\nSlurmctldPidFile={2}/slurmctld.pid\n"
        "SlurmdPidFile={2}/slurmd.pid\nSlurmctldLogFile={2}/slurmctld.log\nSlurmdLogFile={2}/slurmd.log\n"
        "ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nJobAcctGatherType=jobacct_gather/none\n"
        "AccountingStorageType=accounting_storage/none\nJobCompType=jobcomp/none\nSchedulerType=sched/backfill\n"
        "SelectType=select/cons_tres\nSelectTypeParameters=CR_Core\nSlurmdParameters=config_overrides\n"
        "ReturnToService=2\nMaxArraySize=2\nMinJobAge=600\nKillWait=20\n"
        "NodeName={0} NodeAddr=127.0.0.1 CPUs=4 RealMemory=2000 State=UNKNOWN\n"
        "PartitionName=debug Nodes={0} Default=YES MaxTime=INFINITE State=UP\n",
        h, sock.string(), d);
    // No cgroup.conf: with CgroupPlugin=disabled slurmd 22.05 refuses to start (see shared notes).
    test::write_bytes(dir_ / "slurm.conf", conf);
    pids_.push_back(test::spawn({"timeout", "-k", "5", "400", "/usr/sbin/slurmctld", "-D", "-i", "-f", d + "/slurm.conf"},
                                dir_ / "slurmctld.out"));
    std::this_thread::sleep_for(std::chrono::seconds(1));
    pids_.push_back(test::spawn({"timeout", "-k", "5", "400", "/usr/sbin/slurmd", "-D", "-f", d + "/slurm.conf", "-N", h},
                                dir_ / "slurmd.out"));
    const bool idle = test::wait_for(
        [] {
          const auto r = run_process({"sinfo", "-h", "-o", "%T"}, 10);
          return r.exit_code == 0 && r.out.find("idle") != std::string::npos;
        },
        40);
    if (!idle) error = fmt::format("the node did not become idle within 40 s:\n{}", logs());
  }

  void stop() {
    if (pids_.empty()) return;
    if (pids_.size() == 3) {  // cancel what is left of the test's jobs, let slurmd clean them up
      run_process({"scancel", "--full", "-u", "root"}, 20);
      test::wait_for([] { return run_process({"squeue", "-h", "-t", "PD,R,CG", "-o", "%i"}, 10).out.empty(); }, 20);
    }
    for (auto it = pids_.rbegin(); it != pids_.rend(); ++it) {
      ::kill(*it, SIGTERM);
      int status = 0;
      const bool gone = test::wait_for([&] { return ::waitpid(*it, &status, WNOHANG) == *it; }, 15);
      if (!gone) {
        ::kill(*it, SIGKILL);
        ::waitpid(*it, &status, 0);
      }
    }
    pids_.clear();
  }

  fs::path dir_;
  test::ScopedEnv env_;
  std::vector<pid_t> pids_;  // munged, slurmctld, slurmd (their `timeout` wrappers)
};

// The JSON a CLI command prints; a failure (naming the command and its stderr) when it fails.
json cli_json(const std::string& args) {
  const auto r = run_cli(args);
  EXPECT_EQ(r.exit_code, 0) << "jishou " << args << "\n" << r.err;
  try {
    return json::parse(r.out);
  } catch (const json::exception&) {
    ADD_FAILURE() << "jishou " << args << " printed no JSON:\n" << r.out << "\n" << r.err;
    return json::object();
  }
}

std::string q(const fs::path& p) { return shell_quote(p.string()); }

std::string task_element(const json& status, int shard) { return status["tasks"][std::size_t(shard)]["job"]; }
std::string task_state(const fs::path& out, int shard) {
  return cluster_status(out)["tasks"][std::size_t(shard)]["state"];
}

TEST(RealSlurm, ArrayWithRequeueAndKillThenResubmitEqualsALocalRun) {
  test::TempDir t;
  LocalSlurm slurm(t / "slurm");
  if (!slurm.error.empty()) GTEST_SKIP() << "no Slurm here, skipped: " << slurm.error;
  const auto t0 = std::chrono::steady_clock::now();
  // The tasks' node-local scratch (TMPDIR, kept in the jobs' environment) inside the test's folder:
  // the killed task cannot clean its own up.
  fs::create_directories(t / "scratch");
  test::ScopedEnv scratch({{"TMPDIR", (t / "scratch").string()}});
  test::SmallComplex site(t / "site", 3, 5);
  const fs::path out = t / "cluster out 'q'";  // a space and a quote all the way through sbatch
  std::vector<std::string> jobs;
  {
    // Slow tasks (each row waits 250 ms) flushing their task file every 0.5 s; sbatch keeps the
    // environment of the submission for every run of the tasks.
    test::ScopedEnv slow({{"JISHOU_TEST_SLOW_MS", "1000"}, {"JISHOU_TASK_FLUSH_S", "0.5"}});
    const auto r = run_cli("submit " + q(site.manifest()) + " --out " + q(out) +
                           " --cpus-per-task 1 --throttle 3 --time 10:00 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err << slurm.logs();
    const auto j = json::parse(r.out);
    ASSERT_EQ(j["job_ids"].size(), 2u) << "MaxArraySize 2: shards 0-1, then shard 2";
    EXPECT_EQ(j["max_array_size"], 2);
    jobs = j["job_ids"].get<std::vector<std::string>>();
  }
  const ClusterPlan plan = read_plan(out);
  ASSERT_EQ(plan.shards, 3);
  // Both tasks mid-run: some rows in their task files.
  ASSERT_TRUE(test::wait_for([&] { return test::task_rows(out, 0) >= 3 && test::task_rows(out, 1) >= 3; }, 120))
      << run_cli("status " + q(out)).out << slurm.logs();
  const json st = cluster_status(out);
  EXPECT_EQ(st["tasks"][0]["state"], "running");
  EXPECT_EQ(task_element(st, 0), jobs[0] + "_0");
  EXPECT_EQ(task_element(st, 2), jobs[1] + "_0");
  // Requeue task 0: SIGTERM, it flushes and is queued again (eligible after Slurm's ~120 s
  // BeginTime; the test then starts it at once with StartTime=now, as an operator may).
  const auto rq = run_process({"scontrol", "requeue", task_element(st, 0)});
  ASSERT_EQ(rq.exit_code, 0) << rq.err;
  // Kill task 1's jishou outright (kill -9 of the process it recorded, after checking it is jishou).
  const auto t1 = json::parse(read_file(task_file(out, 1)));
  const pid_t victim = t1["attempts"].back()["pid"].get<pid_t>();
  std::ifstream comm(fmt::format("/proc/{}/comm", victim));
  std::string name;
  std::getline(comm, name);
  ASSERT_EQ(name, "jishou");
  ASSERT_EQ(::kill(victim, SIGKILL), 0);
  ASSERT_TRUE(test::wait_for([&] { return task_state(out, 1) == "failed"; }, 30)) << cluster_status(out).dump(1);
  ASSERT_TRUE(test::wait_for([&] { return task_state(out, 0) == "pending"; }, 40)) << cluster_status(out).dump(1);
  const auto task0_after_term = json::parse(read_file(task_file(out, 0)));
  EXPECT_EQ(task0_after_term["status"], "cancelled") << "SIGTERM: finish or abandon the unit in hand, flush";
  ASSERT_TRUE(test::wait_for(
      [&] { return run_process({"scontrol", "update", fmt::format("JobId={}", task_element(st, 0)), "StartTime=now"}).exit_code == 0; }, 20));
  // Gather now: the killed task's building is listed failed; resubmit only that task.
  json g1 = cli_json("gather " + q(out) + " --json");
  ASSERT_EQ(g1["failed_buildings"].size(), plan.buildings_of(1).size()) << g1.dump(1);
  EXPECT_EQ(g1["failed_buildings"][0]["shard"], 1);
  EXPECT_EQ(g1["status"], "incomplete");
  const auto rs = run_cli("submit --resubmit-failed " + q(out) + " --json");
  ASSERT_EQ(rs.exit_code, 0) << rs.err;
  const auto rsj = json::parse(rs.out);
  ASSERT_EQ(rsj["job_ids"].size(), 1u);
  EXPECT_EQ(rsj["commands"][0][2], "--array=1");
  // The local reference meanwhile.
  const fs::path ref = t / "ref";
  const auto local = run_cli("run '" + site.manifest().string() + "' --out '" + ref.string() + "' --threads 2 --json");
  ASSERT_EQ(local.exit_code, 0) << local.err;
  ASSERT_TRUE(test::wait_for([&] { return cluster_status(out)["summary"]["done"] == 3; }, 150))
      << cluster_status(out).dump(1) << slurm.logs();
  const auto st_text = run_cli("status " + q(out));
  EXPECT_NE(st_text.out.find("3 tasks: 0 pending, 0 running, 3 done, 0 failed"), std::string::npos) << st_text.out;

  const auto g = run_cli("gather " + q(out) + " --json");
  ASSERT_EQ(g.exit_code, 0) << g.err;
  const auto gs = json::parse(g.out);
  EXPECT_EQ(gs["status"], "finished");
  EXPECT_TRUE(gs["failed_buildings"].empty());
  test::expect_same_as_local(out, ref, json::parse(local.out), gs);

  // Task 0: two attempts, the first cancelled by the requeue; nothing it finished was computed again.
  const auto a0 = json::parse(read_file(task_file(out, 0)));
  ASSERT_EQ(a0["attempts"].size(), 2u);
  EXPECT_EQ(a0["attempts"][0]["status"], "cancelled");
  EXPECT_EQ(a0["attempts"][0]["exit_code"], 75);
  EXPECT_EQ(a0["attempts"][1]["restart"], "1");  // SLURM_RESTART_COUNT on the rerun
  const int total0 = a0["summary"]["components"];
  EXPECT_EQ(a0["attempts"][0]["components_computed"].get<int>() + a0["attempts"][1]["components_computed"].get<int>(), total0);
  EXPECT_LT(a0["attempts"][1]["components_computed"].get<int>(), total0);
  // The scratch folder of the killed attempt is left (a real site's job_container/tmpfs clears it).
  std::size_t left = 0;
  for (const auto& e : fs::directory_iterator(t / "scratch")) left += e.path().filename().string().rfind("jishou-job", 0) == 0;
  EXPECT_EQ(left, 1u);
  // Task 1: killed (no finish recorded), then resubmitted as another job; the flushed rows were kept.
  const auto a1 = json::parse(read_file(task_file(out, 1)));
  ASSERT_EQ(a1["attempts"].size(), 2u);
  EXPECT_FALSE(a1["attempts"][0].contains("finished"));
  EXPECT_EQ(a1["attempts"][1]["array_job"], rsj["job_ids"][0]);
  EXPECT_LE(a1["attempts"][1]["components_computed"].get<int>(), a1["summary"]["components"].get<int>() - 3);
  // --open-mode=append: the requeued task's log holds both runs.
  const std::string log0 = read_file(out / "cluster" / "logs" / fmt::format("task-{}_0.out", jobs[0]));
  std::size_t starts = 0;
  for (std::size_t p = log0.find("jishou task: shard 0/3"); p != std::string::npos; p = log0.find("jishou task: shard 0/3", p + 1))
    ++starts;
  EXPECT_EQ(starts, 2u) << log0;
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(secs, 200.0) << "the real-Slurm test must stay well under 4 minutes";
}

}  // namespace
}  // namespace jishou
