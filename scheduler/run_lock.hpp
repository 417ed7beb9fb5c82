// The run lock: OUT/.jishou-run.lock, held (flock) for a run's whole life and holding its pid, so
// that two runs never write one output folder at once and a run row still "running" without a
// holder is known to be abandoned (killed, crashed) rather than live.
#pragma once
#include <filesystem>
#include <optional>

namespace jishou {

inline constexpr const char* kRunLockFile = ".jishou-run.lock";

class RunLock {
 public:
  // Takes the lock of `dir` (made when missing); TemporaryFailure naming the holder's pid when
  // another run holds it, the output error (library/error.hpp) when the folder or the file cannot be made.
  explicit RunLock(const std::filesystem::path& dir);
  ~RunLock();
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;

  // The pid of the live run holding `dir`'s lock; nullopt when none does (no file, or a free lock).
  static std::optional<long> holder(const std::filesystem::path& dir);

 private:
  int fd_ = -1;
};

}  // namespace jishou
