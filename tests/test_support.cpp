#include "tests/test_support.hpp"

#include "tests/fixtures.hpp"
#include "synth/starter_library.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <vector>

#include "library/atomic_file.hpp"
#include "library/sha256.hpp"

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

std::string run_cli_step(const std::string& args, const fs::path& stdout_file) {
  const CliResult r = run_cli(args);
  if (r.exit_code != 0) return args + ": exit " + std::to_string(r.exit_code) + ": " + r.err;
  if (!stdout_file.empty()) write_text_atomic(stdout_file, r.out);
  return "";
}

namespace {

// Size and modification time of each file that decides a fixture's contents.
std::string build_identity() {
  const fs::path cli = JISHOU_CLI;
  std::string id;
  for (const fs::path& f : {cli, cli.parent_path() / "libjishou_imaging.so", fs::read_symlink("/proc/self/exe")}) {
    std::error_code ec;
    const auto size = fs::file_size(f, ec);
    const auto mtime = ec ? fs::file_time_type{} : fs::last_write_time(f, ec);
    id += f.string() + ":" + (ec ? "absent" : std::to_string(size) + "@" + std::to_string(mtime.time_since_epoch().count())) + "\n";
  }
  return id;
}

// An exclusive flock on `path` for the object's life (released by the kernel if the process dies).
class FileLock {
 public:
  explicit FileLock(const fs::path& path) : fd_(::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644)) {
    if (fd_ < 0) throw std::runtime_error("cannot open the fixture lock " + path.string());
    while (::flock(fd_, LOCK_EX) != 0)
      if (errno != EINTR) throw std::runtime_error("cannot lock " + path.string());
  }
  ~FileLock() { ::close(fd_); }
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  int fd_;
};

}  // namespace

SharedFixture shared_fixture(const std::string& name, const std::function<std::string(const fs::path&)>& make) {
  const char* env = std::getenv("JISHOU_TEST_FIXTURES");
  const fs::path root = env && *env ? fs::path(env) : fs::path(JISHOU_CLI).parent_path() / "test-fixtures";
  fs::create_directories(root);
  const std::string prefix = name + "-";
  const fs::path dir = root / (prefix + sha256_hex(name + "\n" + build_identity()).substr(0, 16));
  const FileLock lock(root / (name + ".lock"));
  if (fs::is_directory(dir)) return {dir, ""};
  // A new build: the same name's folders of older builds go, and half-made ones of processes that
  // died making it (the lock is held while making).
  std::vector<fs::path> stale;
  for (const auto& e : fs::directory_iterator(root)) {
    const std::string f = e.path().filename().string();
    const bool older = f.rfind(prefix, 0) == 0 && f.find('-', prefix.size()) == std::string::npos;
    if (e.is_directory() && (older || f.rfind(name + ".making.", 0) == 0)) stale.push_back(e.path());
  }
  for (const auto& p : stale) fs::remove_all(p);
  const fs::path tmp = root / (name + ".making." + std::to_string(::getpid()));
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  std::string error;
  try {
    error = make(tmp);
  } catch (const std::exception& e) {
    error = e.what();
  }
  if (!error.empty()) {
    fs::remove_all(tmp);
    return {dir, "fixture " + name + ": " + error};
  }
  fs::rename(tmp, dir);
  return {dir, ""};
}

void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
}

}  // namespace jishou::test
