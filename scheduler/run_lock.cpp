#include "scheduler/run_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fmt/format.h>
#include <string>

#include "library/error.hpp"

namespace jishou {
namespace fs = std::filesystem;

namespace {

// The pid written in an open lock file (nullopt when it holds none).
std::optional<long> pid_in(int fd) {
  char buf[32] = {};
  const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  if (n <= 0) return std::nullopt;
  char* end = nullptr;
  const long pid = std::strtol(buf, &end, 10);
  return pid > 0 ? std::optional<long>(pid) : std::nullopt;
}

}  // namespace

RunLock::RunLock(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw_output_error(dir, "cannot create the output folder", ec.value());
  const fs::path file = dir / kRunLockFile;
  fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw_output_error(file, "cannot create the run lock", errno);
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    const std::optional<long> pid = pid_in(fd_);
    ::close(fd_);
    fd_ = -1;
    if (err == EWOULDBLOCK)
      throw TemporaryFailure(fmt::format("{}: another jishou run (pid {}) is writing this folder; wait for it to end or give "
                                         "another --out", dir.string(), pid ? std::to_string(*pid) : "unknown"));
    throw_output_error(file, "cannot lock", err);
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) != ssize_t(pid.size())) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw_output_error(file, "cannot write the run lock", err);
  }
}

RunLock::~RunLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the lock; the file stays (a later run reuses it)
}

std::optional<long> RunLock::holder(const fs::path& dir) {
  const int fd = ::open((dir / kRunLockFile).c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::nullopt;
  std::optional<long> pid;
  if (::flock(fd, LOCK_SH | LOCK_NB) != 0) pid = pid_in(fd).value_or(0);
  ::close(fd);
  return pid;
}

}  // namespace jishou
