#include "library/cache_dir.hpp"

#include <unistd.h>

#include <cstdlib>
#include <string>

namespace jishou {
namespace fs = std::filesystem;

fs::path cache_root() {
  if (const char* d = std::getenv("JISHOU_CACHE_DIR"); d && *d) return fs::path(d);
  if (const char* d = std::getenv("XDG_CACHE_HOME"); d && *d) return fs::path(d) / "jishou";
  if (const char* d = std::getenv("HOME"); d && *d) return fs::path(d) / ".cache" / "jishou";
  return fs::temp_directory_path() / ("jishou-cache-" + std::to_string(::getuid()));
}

}  // namespace jishou
