// Helpers shared by the test executables: temp folders, ../shared lookup, running the CLI.
#pragma once
#include <filesystem>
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

// Writes bytes to a file (for crafting bad inputs).
void write_bytes(const std::filesystem::path& p, const std::string& bytes);

}  // namespace jishou::test

// Skips the current test when ../shared is absent.
#define JISHOU_REQUIRE_SHARED(var)                                                   \
  auto var##_opt = ::jishou::test::shared_dir();                                    \
  if (!var##_opt) GTEST_SKIP() << "../shared not found beside the project; skipped"; \
  const std::filesystem::path var = *var##_opt
