// Cluster runs without a Slurm: sharding, the array script (its text, its quoting run through bash
// with hostile paths, USR1 forwarding and requeue on exit 75), array specs and MaxArraySize splits,
// sbatch/squeue/scontrol through fake programs on PATH, gather of hand-made task files, and a
// complex run as shards by hand (with a USR1 mid-task) equal to a local run.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "library/atomic_file.hpp"
#include "library/error.hpp"
#include "scheduler/cluster_run.hpp"
#include "scheduler/ledger.hpp"
#include "scheduler/shard.hpp"
#include "scheduler/slurm.hpp"
#include "tests/cluster_support.hpp"
#include "tests/test_support.hpp"

namespace jishou {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using test::run_cli;
using test::TempDir;

// ---- sharding ------------------------------------------------------------------------------------

TEST(Shards, GreedyLargestFirstBalancedAndDeterministic) {
  const std::vector<ShardItem> items = {{"a", 10}, {"b", 70}, {"c", 30}, {"d", 30}, {"e", 50}, {"f", 20}, {"g", 40}};
  const auto s = balance_shards(items, 3);
  // Largest first, each to the lightest shard: b70→0, e50→1, g40→2, c30→2, d30→1, f20→0 (70 = 70,
  // fewer buildings), a10→2: loads 90 / 80 / 80.
  EXPECT_EQ(s, (std::vector<std::vector<std::size_t>>{{1, 5}, {3, 4}, {0, 2, 6}}));
  std::set<std::size_t> seen;
  for (const auto& shard : s)
    for (auto i : shard) EXPECT_TRUE(seen.insert(i).second) << "building in two shards";
  EXPECT_EQ(seen.size(), items.size());
  EXPECT_EQ(balance_shards(items, 3), s);  // deterministic
  // Ties by id, whatever the input order: w→0, x→1, y→0, z→1 (equal loads: fewer buildings, lower index).
  const std::vector<ShardItem> equal = {{"z", 5}, {"x", 5}, {"y", 5}, {"w", 5}};
  const auto e = balance_shards(equal, 2);
  EXPECT_EQ(e[0], (std::vector<std::size_t>{2, 3}));
  EXPECT_EQ(e[1], (std::vector<std::size_t>{0, 1}));
  EXPECT_THROW(balance_shards(items, 0), UsageError);
  EXPECT_THROW(balance_shards(items, 8), UsageError);
  EXPECT_EQ(balance_shards(items, 7).size(), 7u);
  for (const auto& one : balance_shards(items, 7)) EXPECT_EQ(one.size(), 1u);
}

TEST(Shards, ParseShard) {
  const ShardSpec s = parse_shard("2/5");
  EXPECT_EQ(s.index, 2);
  EXPECT_EQ(s.count, 5);
  EXPECT_EQ(parse_shard("0/1").count, 1);
  for (const char* bad : {"5/5", "-1/3", "1", "/3", "1/", "a/3", "1/3x", "1/0", " 1/3"})
    EXPECT_THROW(parse_shard(bad), UsageError) << bad;
}

// ---- array specs, parsing ------------------------------------------------------------------------

TEST(Slurm, ArraySpecsAndMaxArraySizeSplits) {
  EXPECT_EQ(array_spec({0, 1, 2}, 0), "0-2");
  EXPECT_EQ(array_spec({0, 1, 2, 5, 7, 8}, 4), "0-2,5,7-8%4");
  EXPECT_EQ(array_spec({3}, 0), "3");
  // MaxArraySize 4: task ids 0..3, shard s in chunk s / 4 as task s % 4.
  std::vector<int> all(10);
  for (int i = 0; i < 10; ++i) all[std::size_t(i)] = i;
  const auto chunks = split_array(all, 4);
  ASSERT_EQ(chunks.size(), 3u);
  EXPECT_EQ(chunks[0].offset, 0);
  EXPECT_EQ(chunks[1].offset, 4);
  EXPECT_EQ(chunks[2].offset, 8);
  EXPECT_EQ(chunks[2].tasks, (std::vector<int>{0, 1}));
  for (const auto& c : chunks)
    for (int t : c.tasks) EXPECT_LT(t, 4);
  const auto some = split_array({9, 1, 5, 5, 6}, 4);  // resubmission: unsorted, duplicated
  ASSERT_EQ(some.size(), 3u);
  EXPECT_EQ(some[0].tasks, (std::vector<int>{1}));
  EXPECT_EQ(some[1].tasks, (std::vector<int>{1, 2}));
  EXPECT_EQ(some[2].tasks, (std::vector<int>{1}));
  EXPECT_EQ(split_array(all, 1001).size(), 1u);
  const auto argv = sbatch_argv("/s/job.sbatch", "/o/cluster/logs", some[1], 2);
  EXPECT_EQ(argv, (std::vector<std::string>{"sbatch", "--parsable", "--array=1-2%2", "--output=/o/cluster/logs/task-%A_%a.out",
                                            "/s/job.sbatch", "4"}));
}

TEST(Slurm, ParsesSbatchScontrolAndSqueueOutput) {
  EXPECT_EQ(parse_sbatch_job_id("4242\n"), "4242");
  EXPECT_EQ(parse_sbatch_job_id("77;cluster\n"), "77");
  EXPECT_THROW(parse_sbatch_job_id("sbatch: error: Batch job submission failed\n"), DataError);
  EXPECT_THROW(parse_sbatch_job_id(""), DataError);
  EXPECT_EQ(parse_max_array_size("AccountingStorageType   = accounting_storage/none\nMaxArraySize            = 5\nMaxJobCount = 10000\n"), 5);
  EXPECT_EQ(parse_max_array_size("MaxJobCount = 10000\n"), 1001);
  EXPECT_THROW(parse_max_array_size("MaxArraySize = none\n"), DataError);
  const auto q = parse_squeue("12|0|RUNNING\n12|1|PENDING\n12|2|COMPLETED\n13|N/A|RUNNING\n14|4|CANCELLED\n");
  ASSERT_EQ(q.size(), 4u);
  EXPECT_EQ(q.at({"12", 0}), "RUNNING");
  EXPECT_EQ(q.at({"14", 4}), "CANCELLED");
  EXPECT_TRUE(slurm_state_active("PENDING"));
  EXPECT_TRUE(slurm_state_active("REQUEUED"));
  EXPECT_TRUE(slurm_state_active("COMPLETING"));
  for (const char* ended : {"COMPLETED", "CANCELLED", "FAILED", "TIMEOUT", "NODE_FAIL", "OUT_OF_MEMORY", "PREEMPTED", ""})
    EXPECT_FALSE(slurm_state_active(ended)) << ended;
}

TEST(Slurm, RunProcessCapturesAndTimesOut) {
  const auto r = run_process({"sh", "-c", "printf 'out'; printf 'err' >&2; exit 7"});
  EXPECT_TRUE(r.started);
  EXPECT_EQ(r.exit_code, 7);
  EXPECT_EQ(r.out, "out");
  EXPECT_EQ(r.err, "err");
  // The argv reaches the program as given: no shell in between.
  const auto a = run_process({"printf", "%s|", "a b", "it's", "$(echo no)", "\"q\""});
  EXPECT_EQ(a.out, "a b|it's|$(echo no)|\"q\"|");
  const auto missing = run_process({"jishou-no-such-program-here"});
  EXPECT_FALSE(missing.started);
  EXPECT_NE(missing.err.find("jishou-no-such-program-here"), std::string::npos);
  const auto t0 = std::chrono::steady_clock::now();
  const auto slow = run_process({"sleep", "30"}, 0.3);
  EXPECT_EQ(slow.exit_code, 124);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
  const auto big = run_process({"head", "-c", "300000", "/dev/zero"});  // more than a pipe buffer
  EXPECT_EQ(big.out.size(), 300000u);
}

TEST(Slurm, ShellQuote) {
  EXPECT_EQ(shell_quote("a b"), "'a b'");
  EXPECT_EQ(shell_quote("it's"), "'it'\\''s'");
  EXPECT_EQ(shell_join({"sbatch", "--array=0-2%2", "/a b/c"}), "sbatch --array=0-2%2 '/a b/c'");
}

// ---- the script ----------------------------------------------------------------------------------

// A hostile folder name: spaces, quotes, $( ), backquotes, a semicolon and a newline.
const char* kHostile = "out dir 'q' \"dq\" $(touch PWNED) `touch PWNED2`; x\nline";

TEST(Script, TextHasTheSlurmOptionsAndRefusesBadValues) {
  TaskScript t;
  t.job_name = "jishou-site";
  t.partition = "cpu";
  t.cpus_per_task = 16;
  t.time = "4:00:00";
  t.jishou = "/opt/jishou/bin/jishou";
  t.run_args = {"run", "/data/site/complex.toml", "--out", "/shared/res"};
  t.shards = 12;
  const std::string s = sbatch_script(t);
  EXPECT_EQ(s.rfind("#!/bin/bash\n", 0), 0u);
  for (const char* line : {"#SBATCH --job-name=jishou-site\n", "#SBATCH --cpus-per-task=16\n", "#SBATCH --partition=cpu\n",
                           "#SBATCH --time=4:00:00\n", "#SBATCH --open-mode=append\n", "#SBATCH --signal=B:USR1@120\n",
                           "#SBATCH --requeue\n", "shard=$((offset + SLURM_ARRAY_TASK_ID))\n",
                           "'/opt/jishou/bin/jishou' 'run' '/data/site/complex.toml' '--out' '/shared/res' --shard \"$shard/12\" &\n",
                           "scontrol requeue \"${SLURM_JOB_ID:-}\"\n"})
    EXPECT_NE(s.find(line), std::string::npos) << line << "\n" << s;
  // #SBATCH lines must end before the first command (sbatch stops reading them there).
  EXPECT_LT(s.rfind("#SBATCH"), s.find("set -u"));
  t.partition = "cpu\n#SBATCH --uid=0";
  EXPECT_THROW(sbatch_script(t), UsageError);
  t.partition = "cpu";
  t.time = "1:00; rm -rf /";
  EXPECT_THROW(sbatch_script(t), UsageError);
  t.time = "";
  t.job_name = "a b";
  EXPECT_THROW(sbatch_script(t), UsageError);
  t.job_name = "x";
  t.cpus_per_task = 0;
  EXPECT_THROW(sbatch_script(t), UsageError);
}

// Runs `script` with bash as an array task would (SLURM_* set, the offset as $1); returns its pid.
pid_t spawn_script(const fs::path& script, const std::string& offset, const fs::path& log) {
  return test::spawn({"/bin/bash", script.string(), offset}, log);
}

int wait_status(pid_t pid) {
  int status = 0;
  EXPECT_EQ(::waitpid(pid, &status, 0), pid);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

TEST(Script, HostilePathsReachJishouIntactAndUsr1RequeuesOnExit75) {
  TempDir t;
  test::FakeBin bin(t / "bin");
  // A stand-in for jishou: records its argv (NUL-separated), then waits for USR1 and exits 75.
  bin.add("fake-jishou", "printf '%s\\0' \"$@\" > \"$ARGV_FILE\"\ntrap 'exit 75' USR1\n"
                         "echo started > \"$ARGV_FILE.started\"\nwhile :; do sleep 0.05; done\n");
  bin.add("scontrol", "printf '%s\\n' \"$*\" >> \"$SCONTROL_LOG\"\n");
  TaskScript ts;
  ts.jishou = bin.dir() / "fake-jishou";
  const std::string hostile_out = (t.path() / kHostile).string();
  ts.run_args = {"run", "/m/complex.toml", "--out", hostile_out, "--seed", "7"};
  ts.shards = 9;
  write_text_atomic(t / "job.sbatch", sbatch_script(ts));
  test::ScopedEnv env({{"ARGV_FILE", (t / "argv").string()},
                       {"SCONTROL_LOG", (t / "scontrol.log").string()},
                       {"SLURM_ARRAY_TASK_ID", "2"},
                       {"SLURM_JOB_ID", "991"},
                       {"SLURM_ARRAY_JOB_ID", "989"},
                       {"SLURM_RESTART_COUNT", "0"}});
  const pid_t pid = spawn_script(t / "job.sbatch", "5", t / "task.log");
  ASSERT_TRUE(test::wait_for([&] { return fs::exists(t / "argv.started"); }, 20)) << read_file(t / "task.log");
  ASSERT_EQ(::kill(pid, SIGUSR1), 0);  // what --signal=B:USR1@120 sends to the batch shell
  EXPECT_EQ(wait_status(pid), 75) << read_file(t / "task.log");
  std::vector<std::string> got;
  std::stringstream ss(read_file(t / "argv"));
  for (std::string a; std::getline(ss, a, '\0');) got.push_back(a);
  EXPECT_EQ(got, (std::vector<std::string>{"run", "/m/complex.toml", "--out", hostile_out, "--seed", "7", "--shard", "7/9"}));
  EXPECT_FALSE(fs::exists(t / "PWNED"));
  EXPECT_FALSE(fs::exists(t / "PWNED2"));
  EXPECT_FALSE(fs::exists(fs::current_path() / "PWNED"));
  EXPECT_EQ(read_file(t / "scontrol.log"), "requeue 991\n");  // exit 75 after USR1: requeued
  EXPECT_NE(read_file(t / "task.log").find("jishou task: shard 7/9 job 991 (989_2)"), std::string::npos);

  // TERM (scancel): forwarded to jishou, which exits 75, but the task does not requeue itself.
  bin.add("fake-jishou", "trap 'exit 75' TERM\necho started > \"$ARGV_FILE.started\"\nwhile :; do sleep 0.05; done\n");
  fs::remove(t / "argv.started");
  const pid_t p2 = spawn_script(t / "job.sbatch", "5", t / "task.log");
  ASSERT_TRUE(test::wait_for([&] { return fs::exists(t / "argv.started"); }, 20));
  ASSERT_EQ(::kill(p2, SIGTERM), 0);
  EXPECT_EQ(wait_status(p2), 75);
  EXPECT_EQ(read_file(t / "scontrol.log"), "requeue 991\n") << "a terminated task must not requeue itself";
  // USR1 again, but the task was already requeued kMaxRequeues times: exit 75, no requeue.
  bin.add("fake-jishou", "trap 'exit 75' USR1\necho started > \"$ARGV_FILE.started\"\nwhile :; do sleep 0.05; done\n");
  fs::remove(t / "argv.started");
  {
    test::ScopedEnv more({{"SLURM_RESTART_COUNT", std::to_string(kMaxRequeues)}});
    const pid_t p3 = spawn_script(t / "job.sbatch", "0", t / "task.log");
    ASSERT_TRUE(test::wait_for([&] { return fs::exists(t / "argv.started"); }, 20));
    ASSERT_EQ(::kill(p3, SIGUSR1), 0);
    EXPECT_EQ(wait_status(p3), 75);
  }
  EXPECT_EQ(read_file(t / "scontrol.log"), "requeue 991\n");
}

// ---- submit, status, gather with fake Slurm commands -----------------------------------------------

// n tiny buildings (a cloud of `sizes[i]` bytes each) and a manifest listing them.
fs::path tiny_complex(const fs::path& dir, const std::vector<int>& sizes) {
  std::string list;
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    const std::string id = fmt::format("b{}", i);
    fs::create_directories(dir / id);
    std::string cloud;
    while (int(cloud.size()) < sizes[i]) cloud += "0 0 0\n";
    test::write_bytes(dir / id / "scan.xyz", cloud.substr(0, std::size_t(sizes[i])));
    test::write_bytes(dir / id / "building.toml", "name = \"x\"\nroof_type = \"SH\"\ngrade = 1\ncloud = \"scan.xyz\"\n");
    list += "\"" + id + "\", ";
  }
  test::write_bytes(dir / "complex.toml", "name = \"tiny\"\nbuildings = [" + list + "]\n");
  return dir / "complex.toml";
}

// A fake sbatch recording each call's argv (NUL-separated, one file per call) and printing a job id.
void add_fake_sbatch(test::FakeBin& bin, const fs::path& calls) {
  bin.add("sbatch", "n=$(ls \"" + calls.string() + "\" | wc -l)\nprintf '%s\\0' \"$@\" > \"" + calls.string() +
                        "/call$n\"\necho \"$((500 + n));cluster\"\n");
}

std::vector<std::string> nul_split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string a; std::getline(ss, a, '\0');) out.push_back(a);
  return out;
}

TEST(Submit, PlansWritesAndSubmitsSplitAtMaxArraySize) {
  TempDir t;
  const fs::path manifest = tiny_complex(t / "site", {600, 100, 300, 500, 200});
  test::FakeBin bin(t / "bin");
  fs::create_directories(t / "calls");
  add_fake_sbatch(bin, t / "calls");
  bin.add("scontrol", "echo 'MaxArraySize            = 2'\n");
  const fs::path out = t / "res 'q' dir";
  // Dry run: the script and the commands on stdout, nothing written, nothing submitted.
  const auto dry = run_cli("submit '" + manifest.string() + "' --out \"" + out.string() +
                           "\" --shards 3 --throttle 2 --cpus-per-task 2 --time 1:00:00 --seed 5 --dry-run");
  ASSERT_EQ(dry.exit_code, 0) << dry.err;
  EXPECT_NE(dry.out.find("#SBATCH --cpus-per-task=2\n"), std::string::npos) << dry.out;
  EXPECT_NE(dry.out.find("'--seed' '5' --shard \"$shard/3\""), std::string::npos) << dry.out;
  EXPECT_NE(dry.out.find("# sbatch --parsable --array=0-1%2"), std::string::npos) << dry.out;
  EXPECT_NE(dry.out.find("# sbatch --parsable --array=0%2"), std::string::npos) << dry.out;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(fs::is_empty(t / "calls"));

  const auto r = run_cli("submit '" + manifest.string() + "' --out \"" + out.string() + "\" --shards 3 --throttle 2 --cpus-per-task 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "500\n501\n");  // two array jobs: MaxArraySize 2 → shards 0-1, then 2
  const auto c0 = nul_split(read_file(t / "calls" / "call0"));
  const auto c1 = nul_split(read_file(t / "calls" / "call1"));
  const std::string script = (out / "cluster" / "job.sbatch").string();
  EXPECT_EQ(c0, (std::vector<std::string>{"--parsable", "--array=0-1%2", "--output=" + (out / "cluster/logs/task-%A_%a.out").string(),
                                          script, "0"}));
  EXPECT_EQ(c1[1], "--array=0%2");
  EXPECT_EQ(c1.back(), "2");
  // The plan: balanced by cloud size (600 | 500+100 | 300+200), manifest order within a shard.
  const ClusterPlan plan = read_plan(out);
  EXPECT_EQ(plan.shards, 3);
  EXPECT_EQ(plan.buildings_of(0), (std::vector<std::string>{"b0"}));
  EXPECT_EQ(plan.buildings_of(1), (std::vector<std::string>{"b1", "b3"}));
  EXPECT_EQ(plan.buildings_of(2), (std::vector<std::string>{"b2", "b4"}));
  EXPECT_EQ(plan.run_args, (std::vector<std::string>{"run", fs::canonical(manifest).string(), "--out", out.string()}));
  const auto jobs = json::parse(read_file(out / "cluster" / "jobs.json"));
  ASSERT_EQ(jobs["submissions"].size(), 2u);
  EXPECT_EQ(jobs["submissions"][1]["job"], "501");
  EXPECT_EQ(jobs["submissions"][1]["offset"], 2);
  // The script runs under bash with the quoted out folder intact (syntax check).
  EXPECT_EQ(run_process({"bash", "-n", script}).exit_code, 0);
  // A second submit to the same folder is refused (exit 2); a '%' in the folder too.
  EXPECT_EQ(run_cli("submit '" + manifest.string() + "' --out \"" + out.string() + "\"").exit_code, 2);
  EXPECT_EQ(run_cli("submit '" + manifest.string() + "' --out '" + (t / "a%jb").string() + "'").exit_code, 2);
  EXPECT_EQ(run_cli("submit --out x").exit_code, 2);  // no manifest
  {  // Without Slurm's commands on PATH: exit 75, saying so.
    fs::create_directories(t / "empty");
    test::ScopedEnv path({{"PATH", (t / "empty").string()}});
    const auto nos = run_cli("submit '" + manifest.string() + "' --out '" + (t / "o2").string() + "'");
    EXPECT_EQ(nos.exit_code, 75) << nos.err;
    EXPECT_NE(nos.err.find("cannot run sbatch"), std::string::npos) << nos.err;
  }
  // That submission was cut short (plan written, no job accepted): every shard counts as failed and
  // --resubmit-failed submits them all, split at MaxArraySize 2.
  bin.add("squeue", "exit 0\n");
  EXPECT_EQ(cluster_status(t / "o2")["summary"]["failed"], 5);
  const auto again = run_cli("submit --resubmit-failed '" + (t / "o2").string() + "'");
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(again.out, "502\n503\n504\n");
  EXPECT_EQ(nul_split(read_file(t / "calls" / "call4"))[1], "--array=0");
  EXPECT_EQ(nul_split(read_file(t / "calls" / "call4")).back(), "4");
}

// A task file as a task writes it: `rows` component rows per building, each building done or pending.
json hand_task(int shard, int shards, const std::vector<std::pair<std::string, std::string>>& buildings, int rows,
               const std::string& status) {
  json t = {{"format", "jishou-cluster-task-1"}, {"shard", shard}, {"shards", shards}, {"status", status}};
  t["attempts"] = json::array({{{"job", "9"}, {"host", "n1"}, {"pid", 1}, {"started", 100.0}}});
  t["runs"] = json::array({{{"id", 1}, {"started", 100.0 + shard}, {"finished", 110.0 + shard}, {"status", "finished"},
                            {"command", "jishou run --shard"}, {"config_hash", "cfg"}, {"threads", 4}, {"resumed", false}}});
  t["buildings"] = json::array();
  for (const auto& [id, st] : buildings) {
    json b = {{"id", id}, {"dir", "/d/" + id}, {"input_hash", "h" + id}, {"config_hash", "cfg"}, {"status", st},
              {"components", rows}, {"placed", st == "pending" ? 0 : rows - 1}, {"rejected", st == "pending" ? 0 : 1},
              {"skipped", 0}, {"seconds", 2.5}, {"error", ""}};
    json summary = {{"building", id}, {"status", st}, {"components", rows}, {"placed", rows - 1}, {"rejected", 1},
                    {"skipped", 0}, {"ridge_ok", true},
                    {"accuracy", {{"truth_components", rows}, {"placed_within_lod300", rows - 2}, {"misplaced", 1},
                                  {"false_placements", 0}, {"missed", 1}}}};
    b["summary"] = st == "pending" ? "" : summary.dump();
    b["rows"] = json::array();
    for (int i = 0; i < (st == "pending" ? rows / 2 : rows); ++i)
      b["rows"].push_back({{"index", i}, {"detection", fmt::format("d{}", i)}, {"code", "SHRDECS01"},
                           {"status", i == 0 ? "rejected" : "placed"}, {"reason", "r"},
                           {"result", json({{"index", i}, {"status", i == 0 ? "rejected" : "placed"}}).dump()},
                           {"seconds", 0.5}, {"run_id", 1}});
    t["buildings"].push_back(b);
  }
  return t;
}

TEST(Gather, HandMadeTaskFilesIntoTheLedgerSummaryAndResubmit) {
  TempDir t;
  const fs::path manifest = tiny_complex(t / "site", {300, 200, 100});
  test::FakeBin bin(t / "bin");
  fs::create_directories(t / "calls");
  add_fake_sbatch(bin, t / "calls");
  bin.add("scontrol", "exit 1\n");  // MaxArraySize unknown: the default
  // squeue: shard 2's element (job 500, task 2) still running; the others gone from the queue.
  bin.add("squeue", "echo '500|2|RUNNING'\n");
  const fs::path out = t / "out";
  ASSERT_EQ(run_cli("submit '" + manifest.string() + "' --out '" + out.string() + "' --shards 3").exit_code, 0);
  // Shard 0 done (b0), shard 1 killed mid-building (b1 pending, half its rows), shard 2 running (no file yet).
  write_text_atomic(task_file(out, 0), hand_task(0, 3, {{"b0", "done"}}, 6, "done").dump());
  write_text_atomic(task_file(out, 1), hand_task(1, 3, {{"b1", "pending"}}, 6, "running").dump());
  const auto st = cluster_status(out);
  EXPECT_EQ(st["queue"], "ok");
  EXPECT_EQ(st["tasks"][0]["state"], "done");
  EXPECT_EQ(st["tasks"][1]["state"], "failed");  // its file says running, but it left the queue
  EXPECT_EQ(st["tasks"][2]["state"], "running");
  EXPECT_EQ(st["summary"]["failed"], 1);
  const auto cli_st = run_cli("status '" + out.string() + "'");
  ASSERT_EQ(cli_st.exit_code, 0) << cli_st.err;
  EXPECT_NE(cli_st.out.find("3 tasks: 0 pending, 1 running, 1 done, 1 failed"), std::string::npos) << cli_st.out;

  const auto g = run_cli("gather '" + out.string() + "' --json");
  ASSERT_EQ(g.exit_code, 0) << g.err;
  const auto s = json::parse(g.out);
  EXPECT_EQ(s["status"], "incomplete");
  EXPECT_EQ(s["buildings"], 3);
  EXPECT_EQ(s["buildings_finished"], 1);
  EXPECT_EQ(s["components"], 6);  // the finished building's
  EXPECT_EQ(s["placed"], 5);
  EXPECT_EQ(s["rejected"], 1);
  EXPECT_EQ(s["components_computed"], 6 + 3);  // every row, the killed task's too
  EXPECT_EQ(s["accuracy"]["placed_within_lod300"], 4);
  ASSERT_EQ(s["failed_buildings"].size(), 1u);
  EXPECT_EQ(s["failed_buildings"][0]["id"], "b1");
  EXPECT_EQ(s["failed_buildings"][0]["shard"], 1);
  EXPECT_EQ(json::parse(read_file(out / "summary.json")), s);
  {
    Ledger l(out, false);
    ASSERT_EQ(l.runs().size(), 2u);  // one per task attempt
    EXPECT_EQ(l.building("b0")->status, BuildingStatus::done);
    EXPECT_EQ(l.building("b0")->placed, 5);
    EXPECT_EQ(l.building("b1")->status, BuildingStatus::pending);
    EXPECT_EQ(l.components("b1").size(), 3u);
    EXPECT_EQ(l.building("b2")->status, BuildingStatus::pending);  // never started
    for (const auto& c : l.components("b1")) EXPECT_EQ(c.run_id, l.runs()[1].id);  // ids remapped
  }
  // Gather again: the same ledger from scratch, no stale rows or -wal file.
  ASSERT_EQ(run_cli("gather '" + out.string() + "'").exit_code, 0);
  EXPECT_EQ(Ledger(out, false).runs().size(), 2u);

  // Resubmit only the failed task: --array=1.
  const auto rs = run_cli("submit --resubmit-failed '" + out.string() + "'");
  ASSERT_EQ(rs.exit_code, 0) << rs.err;
  EXPECT_EQ(rs.out, "501\n");
  EXPECT_EQ(nul_split(read_file(t / "calls" / "call1"))[1], "--array=1");
  // Now shard 1's latest element is job 501 task 1, which squeue does not list: failed again until it runs.
  bin.add("squeue", "echo '500|2|RUNNING'\necho '501|1|PENDING'\n");
  EXPECT_EQ(cluster_status(out)["tasks"][1]["state"], "pending");
  EXPECT_EQ(run_cli("submit --resubmit-failed '" + out.string() + "'").out, "");  // nothing failed
  // A task file of another shard, or malformed, is bad input (65), named.
  write_text_atomic(task_file(out, 0), hand_task(1, 3, {{"b0", "done"}}, 6, "done").dump());
  const auto bad = run_cli("gather '" + out.string() + "'");
  EXPECT_EQ(bad.exit_code, 65);
  EXPECT_NE(bad.err.find("task-0.json"), std::string::npos) << bad.err;
  // squeue failing: states unknown, resubmit refuses (75).
  write_text_atomic(task_file(out, 0), hand_task(0, 3, {{"b0", "done"}}, 6, "done").dump());
  bin.add("squeue", "echo 'slurm_load_jobs error: Unable to contact slurm controller' >&2\nexit 1\n");
  EXPECT_EQ(cluster_status(out)["tasks"][1]["state"], "unknown");
  EXPECT_EQ(cluster_status(out)["tasks"][0]["state"], "done");
  EXPECT_EQ(run_cli("submit --resubmit-failed '" + out.string() + "'").exit_code, 75);
}

// ---- a real complex as shards by hand (no Slurm): equal to a local run ----------------------------

TEST(ShardRuns, ShardsByHandWithAUsr1MidTaskEqualALocalRun) {
  TempDir t;
  test::SmallComplex site(t / "site", 2, 21);
  const fs::path ref = t / "ref";
  const auto local = run_cli("run '" + site.manifest().string() + "' --out '" + ref.string() + "' --threads 2 --json");
  ASSERT_EQ(local.exit_code, 0) << local.err;
  const fs::path out = t / "out";
  write_plan(out, [&] {
    ClusterPlan p = make_plan(site.manifest(), 2);
    p.run_args = {"run", p.manifest.string(), "--out", out.string()};
    return p;
  }());
  // Shard 0 slowed down and stopped by USR1 once a few rows are flushed: exit 75, results kept.
  {
    test::ScopedEnv env({{"JISHOU_TEST_SLOW_MS", "150"}, {"JISHOU_TASK_FLUSH_S", "0.2"}, {"SLURM_CPUS_PER_TASK", "2"}});
    const pid_t pid = test::spawn_cli({"run", site.manifest().string(), "--out", out.string(), "--shard", "0/2"});
    ASSERT_TRUE(test::wait_for([&] { return test::task_rows(out, 0) >= 3; }, 60));
    ASSERT_EQ(::kill(pid, SIGUSR1), 0);
    EXPECT_EQ(wait_status(pid), 75);
  }
  const auto first = json::parse(read_file(task_file(out, 0)));
  EXPECT_EQ(first["status"], "cancelled");
  const int flushed = test::task_rows(out, 0);
  EXPECT_GE(flushed, 3);
  EXPECT_EQ(first["attempts"][0]["threads"], 2);  // from SLURM_CPUS_PER_TASK
  // The status without a queue: the cancelled task is not done; its state is unknown (no jobs.json).
  EXPECT_EQ(cluster_status(out)["tasks"][0]["state"], "unknown");
  for (const char* shard : {"0/2", "1/2"}) {
    const auto r = run_cli("run '" + site.manifest().string() + "' --out '" + out.string() + "' --shard " + shard + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const auto second = json::parse(read_file(task_file(out, 0)));
  EXPECT_EQ(second["status"], "done");
  ASSERT_EQ(second["attempts"].size(), 2u);
  const int shard0_components = second["summary"]["components"];
  EXPECT_EQ(second["attempts"][1]["components_computed"].get<int>(), shard0_components - flushed)
      << "the rows flushed before USR1 are not recomputed";
  const auto g = run_cli("gather '" + out.string() + "' --json");
  ASSERT_EQ(g.exit_code, 0) << g.err;
  const auto gs = json::parse(g.out);
  test::expect_same_as_local(out, ref, json::parse(local.out), gs);
  EXPECT_EQ(gs["status"], "finished");
  EXPECT_TRUE(gs["failed_buildings"].empty());
  // A task given another shard count or manifest than the plan's: bad input (65), not retried.
  EXPECT_EQ(run_cli("run '" + site.manifest().string() + "' --out '" + out.string() + "' --shard 0/3").exit_code, 65);
  fs::copy_file(site.manifest(), t / "other.toml");
  const auto other = run_cli("run '" + (t / "other.toml").string() + "' --out '" + out.string() + "' --shard 0/2");
  EXPECT_EQ(other.exit_code, 65);
  EXPECT_NE(other.err.find("planned for"), std::string::npos) << other.err;
}

}  // namespace
}  // namespace jishou
