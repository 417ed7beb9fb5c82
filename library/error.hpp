// Errors of jishou: exceptions that carry the process exit code the CLI returns for them.
// Library code throws these at API boundaries; it never prints, aborts or returns a silent false.
#pragma once
#include <filesystem>
#include <stdexcept>
#include <string>

namespace jishou {

// Exit codes of the CLI (sysexits.h values).
enum class ExitCode : int { ok = 0, usage = 2, data = 65, no_input = 66, internal = 70, cant_create = 73, temp_fail = 75 };

// Base of every jishou error; `code` is the exit status the CLI maps it to.
class Error : public std::runtime_error {
 public:
  Error(ExitCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ExitCode code() const noexcept { return code_; }

 private:
  ExitCode code_;
};

// Bad input data: "FILE: problem" (exit 65).
class DataError : public Error {
 public:
  explicit DataError(const std::string& message) : Error(ExitCode::data, message) {}
  DataError(const std::filesystem::path& file, const std::string& problem)
      : Error(ExitCode::data, file.string() + ": " + problem) {}
};

// A required input file or folder does not exist or cannot be opened (exit 66).
class MissingInput : public Error {
 public:
  MissingInput(const std::filesystem::path& file, const std::string& problem)
      : Error(ExitCode::no_input, file.string() + ": " + problem) {}
};

// Bad arguments or settings given by the caller (exit 2).
class UsageError : public Error {
 public:
  explicit UsageError(const std::string& message) : Error(ExitCode::usage, message) {}
};

// A fault worth retrying later: disk full, interrupted, resource busy (exit 75).
class TemporaryFailure : public Error {
 public:
  explicit TemporaryFailure(const std::string& message) : Error(ExitCode::temp_fail, message) {}
};

// An output that cannot be made and will not be on a retry: no permission, a file where a folder
// must be, a read-only file system (exit 73).
class OutputError : public Error {
 public:
  OutputError(const std::filesystem::path& file, const std::string& problem)
      : Error(ExitCode::cant_create, file.string() + ": " + problem) {}
};

// The error for writing `file` failing with errno `err`: TemporaryFailure saying "disk full" for
// ENOSPC/EDQUOT, TemporaryFailure for other passing faults (EIO, EINTR, EAGAIN, ENOMEM, EBUSY),
// OutputError for the rest. "FILE: WHAT: strerror".
[[noreturn]] void throw_output_error(const std::filesystem::path& file, const std::string& what, int err);
// The exit code of that error for errno `err` (75 or 73).
ExitCode output_exit_code(int err);

}  // namespace jishou
