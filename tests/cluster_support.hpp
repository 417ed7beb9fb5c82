// Helpers of the cluster tests (cluster_test without Slurm, slurm_test with a real one): fake
// programs on PATH, scoped environment variables, polling, background processes, a small synthetic
// complex, and the comparison of a cluster run with a local run of the same complex.
#pragma once
#include <fcntl.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/stat.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "library/atomic_file.hpp"
#include "scheduler/cluster_run.hpp"
#include "scheduler/ledger.hpp"
#include "tests/test_support.hpp"

extern char** environ;

namespace jishou::test {

// Sets environment variables for its lifetime, restoring the previous values after.
class ScopedEnv {
 public:
  explicit ScopedEnv(const std::vector<std::pair<std::string, std::string>>& vars) {
    for (const auto& [k, v] : vars) {
      const char* old = std::getenv(k.c_str());
      saved_.push_back({k, old ? std::optional<std::string>(old) : std::nullopt});
      ::setenv(k.c_str(), v.c_str(), 1);
    }
  }
  ~ScopedEnv() {
    for (auto it = saved_.rbegin(); it != saved_.rend(); ++it) {
      if (it->second) ::setenv(it->first.c_str(), it->second->c_str(), 1);
      else ::unsetenv(it->first.c_str());
    }
  }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  std::vector<std::pair<std::string, std::optional<std::string>>> saved_;
};

// A folder of executable bash scripts put first on PATH for its lifetime.
class FakeBin {
 public:
  explicit FakeBin(const std::filesystem::path& dir)
      : dir_(dir), path_({{"PATH", dir.string() + ":" + (std::getenv("PATH") ? std::getenv("PATH") : "/usr/bin:/bin")}}) {
    std::filesystem::create_directories(dir_);
  }
  // (Re)writes DIR/name as `#!/bin/bash` + body, executable.
  void add(const std::string& name, const std::string& body) const {
    write_text_atomic(dir_ / name, "#!/bin/bash\n" + body);
    ::chmod((dir_ / name).c_str(), 0755);
  }
  const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_;
  ScopedEnv path_;
};

// Polls `ready` every 50 ms for up to `seconds`; true once it holds.
inline bool wait_for(const std::function<bool()>& ready, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (ready()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return ready();
}

// Starts argv in the background (stdin /dev/null, stdout and stderr appended to `log`); its pid.
inline pid_t spawn(const std::vector<std::string>& args, const std::filesystem::path& log = "/dev/null") {
  std::vector<std::string> copy = args;
  std::vector<char*> argv;
  for (auto& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  pid_t pid = 0;
  EXPECT_EQ(posix_spawnp(&pid, argv[0], &fa, nullptr, argv.data(), environ), 0) << args[0];
  posix_spawn_file_actions_destroy(&fa);
  return pid;
}
inline pid_t spawn_cli(const std::vector<std::string>& args, const std::filesystem::path& log = "/dev/null") {
  std::vector<std::string> all = {cli_path()};
  all.insert(all.end(), args.begin(), args.end());
  return spawn(all, log);
}

// Component rows in DIR/cluster/task-I.json (0 while there is none).
inline int task_rows(const std::filesystem::path& out, int shard) {
  try {
    const auto j = nlohmann::json::parse(read_file(task_file(out, shard)));
    int n = 0;
    for (const auto& b : j["buildings"]) n += int(b["rows"].size());
    return n;
  } catch (const std::exception&) {
    return 0;
  }
}

// A synthetic complex of n small buildings (no tile ends, one false detection each).
class SmallComplex {
 public:
  SmallComplex(const std::filesystem::path& dir, int n, int seed) : dir_(dir) {
    const auto r = run_cli("synth --complex " + std::to_string(n) + " --seed " + std::to_string(seed) +
                           " --no-tile-ends --false-positives 1 --out '" + dir.string() + "'");
    EXPECT_EQ(r.exit_code, 0) << r.err;
  }
  std::filesystem::path manifest() const { return dir_ / "complex.toml"; }

 private:
  std::filesystem::path dir_;
};

// A cluster run in `out` equals the local run in `ref`: per building placements.json (codes,
// status, T to 1e-9) and the ledger rows; the gathered summary's counts equal the local summary's.
inline void expect_same_as_local(const std::filesystem::path& out, const std::filesystem::path& ref,
                                 const nlohmann::json& local, const nlohmann::json& gathered) {
  for (const char* k : {"components", "placed", "rejected", "skipped"}) EXPECT_EQ(gathered[k], local[k]) << k;
  EXPECT_EQ(gathered["buildings"], local["buildings"]);
  ASSERT_EQ(gathered.contains("accuracy"), local.contains("accuracy"));
  if (local.contains("accuracy")) {
    for (const char* k : {"truth_components", "placed_within_lod300", "misplaced", "false_placements", "missed"}) {
      EXPECT_EQ(gathered["accuracy"][k], local["accuracy"][k]) << k;
    }
  }
  Ledger lr(ref, false), lo(out, false);
  const auto rb = lr.buildings();
  ASSERT_EQ(lo.buildings().size(), rb.size());
  for (const auto& b : rb) {
    SCOPED_TRACE(b.id);
    const auto p = nlohmann::json::parse(read_file(ref / b.id / "placements.json"));
    const auto q = nlohmann::json::parse(read_file(out / b.id / "placements.json"));
    EXPECT_EQ(q["status"], p["status"]);
    ASSERT_EQ(q["components"].size(), p["components"].size());
    for (std::size_t i = 0; i < p["components"].size(); ++i) {
      const auto &a = p["components"][i], &c = q["components"][i];
      EXPECT_EQ(c["code"], a["code"]) << i;
      EXPECT_EQ(c["status"], a["status"]) << i;
      ASSERT_EQ(c["T"].is_null(), a["T"].is_null()) << i;
      if (a["T"].is_null()) continue;
      for (std::size_t r = 0; r < 4; ++r)
        for (std::size_t k = 0; k < 4; ++k) EXPECT_NEAR(c["T"][r][k].get<double>(), a["T"][r][k].get<double>(), 1e-9);
    }
    const auto ob = lo.building(b.id);
    ASSERT_TRUE(ob);
    EXPECT_EQ(ob->status, b.status);
    EXPECT_EQ(ob->input_hash, b.input_hash);
    EXPECT_EQ(ob->config_hash, b.config_hash);
    EXPECT_EQ(ob->placed, b.placed);
    EXPECT_EQ(ob->rejected, b.rejected);
    EXPECT_EQ(ob->skipped, b.skipped);
    EXPECT_EQ(nlohmann::json::parse(ob->summary), nlohmann::json::parse(b.summary));
    const auto rc = lr.components(b.id), oc = lo.components(b.id);
    ASSERT_EQ(oc.size(), rc.size());
    for (std::size_t i = 0; i < rc.size(); ++i) {
      EXPECT_EQ(oc[i].index, rc[i].index);
      EXPECT_EQ(oc[i].detection, rc[i].detection);
      EXPECT_EQ(oc[i].code, rc[i].code);
      EXPECT_EQ(oc[i].status, rc[i].status);
      EXPECT_EQ(oc[i].reason, rc[i].reason);
      EXPECT_EQ(oc[i].result, rc[i].result) << "row " << i << " differs";
    }
  }
}

}  // namespace jishou::test
