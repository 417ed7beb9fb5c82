#include "library/error.hpp"

#include <cerrno>
#include <cstring>

namespace jishou {

ExitCode output_exit_code(int err) {
  switch (err) {
    case ENOSPC:
    case EDQUOT:
    case EIO:
    case EINTR:
    case EAGAIN:
    case ENOMEM:
    case EBUSY: return ExitCode::temp_fail;
    default: return ExitCode::cant_create;
  }
}

void throw_output_error(const std::filesystem::path& file, const std::string& what, int err) {
  const std::string reason = std::strerror(err);
  if (err == ENOSPC || err == EDQUOT) throw TemporaryFailure(file.string() + ": " + what + ": disk full (" + reason + ")");
  if (output_exit_code(err) == ExitCode::temp_fail) throw TemporaryFailure(file.string() + ": " + what + ": " + reason);
  throw OutputError(file, what + ": " + reason);
}

}  // namespace jishou
