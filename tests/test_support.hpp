// Helpers shared by the test executables: temp folders, ../shared lookup, running the CLI.
#pragma once
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "library/catalogue.hpp"

namespace jishou::test {

// The starter library (generated once per test executable) and the first code of a category in it.
const Library& starter();
std::string first_code(Category c);

// A fresh empty folder under the system temp dir, removed when the object dies.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// ../shared beside the project, or nullopt (callers GTEST_SKIP with a message).
std::optional<std::filesystem::path> shared_dir();

struct CliResult {
  int exit_code;
  std::string out;  // stdout
  std::string err;  // stderr
};
// Path of the built `jishou` binary.
const char* cli_path();
// Runs the built `jishou` binary with `args` (a shell-quoted string).
CliResult run_cli(const std::string& args);

// A folder that `make` fills once and every test process of this build then shares by `name`:
// CTest runs each test in its own process, so a suite's SetUpTestSuite would otherwise redo its
// synth and run per test. Kept under the build folder (or $JISHOU_TEST_FIXTURES) in a folder keyed
// by `name` and the identity (size, mtime) of the CLI, the imaging module and this test binary,
// so a rebuild never sees an older one; made under a lock and published by rename. `make`
// returns "" or what went wrong (then nothing is kept and the error comes back). Tests only
// read it: anything a test writes goes into its own TempDir.
struct SharedFixture {
  std::filesystem::path dir;
  std::string error;  // empty when dir holds the finished fixture
};
SharedFixture shared_fixture(const std::string& name, const std::function<std::string(const std::filesystem::path&)>& make);

// How much slower this build runs than Release, for the few wall-time bounds in the suite: 1, or
// 10 under AddressSanitizer (UBSan adds little at -O2; the suite under both takes ~10x Release CPU).
#if defined(__SANITIZE_ADDRESS__)
inline constexpr double kSanitizerSlowdown = 10;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
inline constexpr double kSanitizerSlowdown = 10;
#else
inline constexpr double kSanitizerSlowdown = 1;
#endif
#else
inline constexpr double kSanitizerSlowdown = 1;
#endif

// Runs the CLI as one step of a shared_fixture's make: "" when it exits 0 (its stdout written to
// `stdout_file` when one is given), else the arguments and what it said on stderr.
std::string run_cli_step(const std::string& args, const std::filesystem::path& stdout_file = {});

// Writes bytes to a file (for crafting bad inputs).
void write_bytes(const std::filesystem::path& p, const std::string& bytes);

}  // namespace jishou::test

// Skips the current test when ../shared is absent.
#define JISHOU_REQUIRE_SHARED(var)                                                   \
  auto var##_opt = ::jishou::test::shared_dir();                                    \
  if (!var##_opt) GTEST_SKIP() << "../shared not found beside the project; skipped"; \
  const std::filesystem::path var = *var##_opt
