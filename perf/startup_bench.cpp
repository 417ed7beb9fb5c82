// Start-up of the jishou CLI (issue 14, item 14): the median wall time of commands that read no
// image — `jishou --version` and `jishou cloud info` on a 3-point PLY — against, measured in the
// same run, a process that only starts (/bin/true, the floor) and this benchmark re-run with
// --load-module (its own start-up, as light as the CLI's, plus loading the imaging module: the
// ~250 libraries every command loaded when the CLI linked OpenCV imgcodecs/dnn and OpenImageIO,
// i.e. the old cost). Goal: ≤ 0.1 s for the commands.
#include <dlfcn.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

extern char** environ;

namespace {
namespace fs = std::filesystem;

constexpr int kRepeats = 21;           // runs per command (the median is reported)
constexpr double kGoalSeconds = 0.1;   // issue 14: commands that do not detect start in ≤ 0.1 s

// Wall seconds of one run of `argv` with stdout and stderr to /dev/null; -1 when it fails.
double run_once(const std::vector<std::string>& argv) {
  std::vector<char*> a;
  for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
  a.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  const auto t0 = std::chrono::steady_clock::now();
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, a[0], &fa, nullptr, a.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return -1;
  int status = 0;
  if (waitpid(pid, &status, 0) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) return -1;
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double median_seconds(const std::vector<std::string>& argv) {
  std::vector<double> t;
  for (int i = 0; i < kRepeats; ++i) {
    const double s = run_once(argv);
    if (s < 0) return -1;
    t.push_back(s);
  }
  std::nth_element(t.begin(), t.begin() + kRepeats / 2, t.end());
  return t[kRepeats / 2];
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 2 && std::strcmp(argv[1], "--load-module") == 0)
    return dlopen(JISHOU_IMAGING_MODULE_PATH, RTLD_NOW | RTLD_LOCAL) ? 0 : 3;
  const fs::path self = fs::read_symlink("/proc/self/exe");
  const fs::path dir = fs::temp_directory_path() / ("jishou-startup-bench-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "p.ply") << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                  "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
  const std::string cli = JISHOU_CLI;
  const double floor = median_seconds({"/bin/true"});
  const double module = median_seconds({self.string(), "--load-module"});
  const double version = median_seconds({cli, "--version"});
  const double info = median_seconds({cli, "cloud", "info", (dir / "p.ply").string()});
  fs::remove_all(dir);
  if (floor < 0 || module < 0 || version < 0 || info < 0) {
    std::fprintf(stderr, "startup_bench: a command failed (is %s built?)\n", JISHOU_CLI);
    return 1;
  }
  std::printf("median of %d runs each\n", kRepeats);
  std::printf("  /bin/true (process start, the floor)        %.4f s\n", floor);
  std::printf("  start + load the imaging module (old cost)   %.4f s\n", module);
  std::printf("  jishou --version                             %.4f s  = %.2f x the module load, %.1f x the floor\n",
              version, version / module, version / floor);
  std::printf("  jishou cloud info (3 points)                 %.4f s  = %.2f x the module load, %.1f x the floor\n", info,
              info / module, info / floor);
  const bool met = version <= kGoalSeconds && info <= kGoalSeconds;
  std::printf("goal: both <= %.1f s: %s\n", kGoalSeconds, met ? "met" : "NOT met");
  return met ? 0 : 2;
}
