#include "tests/test_support.hpp"

#include "tests/fixtures.hpp"
#include "synth/starter_library.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <fstream>

namespace jishou::test {

const Library& starter() {
  static const Library lib = starter_library();
  return lib;
}

std::string first_code(Category c) {
  for (const auto& e : starter().entries)
    if (e.category == c) return e.code;
  return "";
}

namespace fs = std::filesystem;

TempDir::TempDir() {
  static std::atomic<int> n{0};
  path_ = fs::temp_directory_path() /
          ("jishou-test-" + std::to_string(::getpid()) + "-" + std::to_string(n++));
  fs::remove_all(path_);
  fs::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

std::optional<fs::path> shared_dir() {
  if (const char* env = std::getenv("JISHOU_SHARED_DIR"); env && fs::is_directory(env)) return fs::path(env);
  const fs::path p = JISHOU_SHARED_DIR;
  if (fs::is_directory(p / "data") || fs::is_directory(p / "bench")) return fs::canonical(p);
  return std::nullopt;
}

const char* cli_path() { return JISHOU_CLI; }

CliResult run_cli(const std::string& args) {
  TempDir tmp;
  const std::string cmd = std::string("'") + JISHOU_CLI + "' " + args + " >'" + (tmp / "out").string() +
                          "' 2>'" + (tmp / "err").string() + "' </dev/null";
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = file_bytes(tmp / "out");
  r.err = file_bytes(tmp / "err");
  return r;
}

void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
}

}  // namespace jishou::test
