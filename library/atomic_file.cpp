#include "library/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

#include "library/error.hpp"

namespace jishou {
namespace fs = std::filesystem;

namespace {
void fsync_path(const fs::path& p, bool directory) {
  int fd = ::open(p.c_str(), directory ? (O_RDONLY | O_DIRECTORY) : O_RDONLY);
  if (fd < 0) return;  // best effort for directories on filesystems that refuse it
  ::fsync(fd);
  ::close(fd);
}

fs::path parent_of(const fs::path& path) { return path.has_parent_path() ? path.parent_path() : fs::path("."); }

// A fresh temp name beside `path` (the parent folder made when missing).
fs::path temp_beside(const fs::path& path) {
  static std::atomic<unsigned> counter{0};
  const fs::path parent = parent_of(path);
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw TemporaryFailure(parent.string() + ": cannot create folder: " + ec.message());
  // Built by appending: GCC 12 -O3 reports a false -Wrestrict on `"." + std::string&&`.
  std::string tmp_name = ".";
  tmp_name += path.filename().string();
  tmp_name += ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
  return parent / tmp_name;
}

void write_temp(const fs::path& tmp, const fs::path& path, const std::function<void(std::ostream&)>& write) {
  std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
  if (!out) throw TemporaryFailure(tmp.string() + ": cannot create: " + std::strerror(errno));
  write(out);
  out.flush();
  if (!out) throw TemporaryFailure(path.string() + ": write failed (disk full?)");
}

}  // namespace

void write_file_atomic(const fs::path& path, const std::function<void(std::ostream&)>& write) {
  const fs::path parent = parent_of(path), tmp = temp_beside(path);
  std::error_code ec;
  try {
    write_temp(tmp, path, write);
    fsync_path(tmp, false);
    fs::rename(tmp, path, ec);
    if (ec) throw TemporaryFailure(path.string() + ": cannot rename temp file: " + ec.message());
    fsync_path(parent, true);
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
}

void write_files_atomic(const std::vector<std::pair<fs::path, std::string>>& files) {
  std::vector<fs::path> temps;
  std::error_code ec;
  try {
    for (const auto& file : files) {
      const std::string& bytes = file.second;
      temps.push_back(temp_beside(file.first));
      write_temp(temps.back(), file.first, [&](std::ostream& out) { out.write(bytes.data(), std::streamsize(bytes.size())); });
    }
    // One flush of the file system for every temp (syncfs), where one fsync each would cost a
    // disk round trip per file; then the renames, and each folder's entry flushed once.
    if (!files.empty()) {
      const int fd = ::open(parent_of(files.front().first).c_str(), O_RDONLY | O_DIRECTORY);
      if (fd >= 0) {
        if (::syncfs(fd) != 0) for (const auto& t : temps) fsync_path(t, false);
        ::close(fd);
      }
    }
    std::set<fs::path> parents;
    for (std::size_t i = 0; i < files.size(); ++i) {
      fs::rename(temps[i], files[i].first, ec);
      if (ec) throw TemporaryFailure(files[i].first.string() + ": cannot rename temp file: " + ec.message());
      parents.insert(parent_of(files[i].first));
    }
    for (const auto& p : parents) fsync_path(p, true);
  } catch (...) {
    for (const auto& t : temps) fs::remove(t, ec);
    throw;
  }
}

void write_text_atomic(const fs::path& path, std::string_view content) {
  write_file_atomic(path, [&](std::ostream& out) { out.write(content.data(), std::streamsize(content.size())); });
}

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw MissingInput(path, fs::exists(path) ? "cannot open for reading" : "no such file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return std::move(ss).str();
}

}  // namespace jishou
