#include "library/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <set>
#include <streambuf>
#include <vector>
#include <sstream>

#include <fmt/format.h>

#include "library/error.hpp"
#include "library/fault_injection.hpp"

namespace jishou {
namespace fs = std::filesystem;

namespace {
// Flushes a file (its failure, where a full disk or a bad device often shows first, is an
// error) or a folder's entries (best effort: some file systems refuse it).
void fsync_path(const fs::path& p, bool directory) {
  int fd = ::open(p.c_str(), directory ? (O_RDONLY | O_DIRECTORY | O_CLOEXEC) : (O_RDONLY | O_CLOEXEC));
  if (fd < 0) {
    if (!directory) throw_output_error(p, "cannot reopen to flush", errno);
    return;
  }
  const int rc = ::fsync(fd), err = errno;
  ::close(fd);
  if (rc != 0 && !directory) throw_output_error(p, "flush failed", err);
}

fs::path parent_of(const fs::path& path) { return path.has_parent_path() ? path.parent_path() : fs::path("."); }

// A fresh temp name beside `path` (the parent folder made when missing).
fs::path temp_beside(const fs::path& path) {
  static std::atomic<unsigned> counter{0};
  const fs::path parent = parent_of(path);
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw_output_error(parent, "cannot create folder", ec.value());
  // Built by appending: GCC 12 -O3 reports a false -Wrestrict on `"." + std::string&&`.
  std::string tmp_name = ".";
  tmp_name += path.filename().string();
  tmp_name += ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
  return parent / tmp_name;
}

// Bytes this process may still write (tests): JISHOU_TEST_DISK_BYTES=N makes the disk full after
// N bytes of atomic writes, as a full disk would (write fails with ENOSPC).
std::atomic<long long>* disk_room() {
  static std::atomic<long long> room = [] {
    const char* env = std::getenv("JISHOU_TEST_DISK_BYTES");
    return env ? std::atoll(env) : -1;
  }();
  return room.load() < 0 ? nullptr : &room;
}

// write(2) of all of `bytes`, errno kept; false on failure.
bool write_all(int fd, std::string_view bytes) {
  std::atomic<long long>* room = disk_room();
  while (!bytes.empty()) {
    std::size_t n = bytes.size();
    if (room) {
      const long long left = room->fetch_sub(static_cast<long long>(n));
      if (left < static_cast<long long>(n)) {
        errno = ENOSPC;
        return false;
      }
    }
    const ssize_t w = ::write(fd, bytes.data(), n);
    if (w < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    bytes.remove_prefix(std::size_t(w));
  }
  return true;
}

void write_temp(const fs::path& tmp, const fs::path& path, std::string_view bytes) {
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw_output_error(path, "cannot create a temp file beside it", errno);
  const bool ok = write_all(fd, bytes);
  const int err = errno;
  if (::close(fd) != 0 && ok) throw_output_error(path, "write failed", errno);
  if (!ok) throw_output_error(path, "write failed", err);
}

// A stream buffer over a file descriptor that keeps the errno of a failed write (an ofstream
// loses it), so that a full disk is told from a missing permission; streams, holds 64 KiB.
class FdStreamBuf : public std::streambuf {
 public:
  explicit FdStreamBuf(int fd) : fd_(fd), buf_(std::size_t(1) << 16) { setp(buf_.data(), buf_.data() + buf_.size()); }
  int error() const { return error_; }

 protected:
  int_type overflow(int_type ch) override {
    if (!drain()) return traits_type::eof();
    if (!traits_type::eq_int_type(ch, traits_type::eof())) sputc(traits_type::to_char_type(ch));
    return traits_type::not_eof(ch);
  }
  int sync() override { return drain() ? 0 : -1; }

 private:
  bool drain() {
    if (error_) return false;
    if (!write_all(fd_, std::string_view(pbase(), std::size_t(pptr() - pbase())))) {
      error_ = errno ? errno : EIO;
      return false;
    }
    setp(buf_.data(), buf_.data() + buf_.size());
    return true;
  }
  int fd_;
  std::vector<char> buf_;
  int error_ = 0;
};

// `write` streamed into a new temp file (errno-classified errors naming `path`).
void write_temp_stream(const fs::path& tmp, const fs::path& path, const std::function<void(std::ostream&)>& write) {
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw_output_error(path, "cannot create a temp file beside it", errno);
  FdStreamBuf buf(fd);
  std::ostream out(&buf);
  try {
    write(out);
  } catch (...) {
    ::close(fd);
    throw;
  }
  out.flush();
  const int err = buf.error();
  const bool ok = bool(out) && err == 0;
  if (::close(fd) != 0 && ok) throw_output_error(path, "write failed", errno);
  if (err) throw_output_error(path, "write failed", err);
  if (!ok) throw OutputError(path, "the text to write could not be made");
}

}  // namespace

void write_file_atomic(const fs::path& path, const std::function<void(std::ostream&)>& write) {
  const fs::path parent = parent_of(path), tmp = temp_beside(path);
  std::error_code ec;
  try {
    write_temp_stream(tmp, path, write);
    fsync_path(tmp, false);
    fs::rename(tmp, path, ec);
    if (ec) throw_output_error(path, "cannot rename the temp file onto it", ec.value());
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
      write_temp(temps.back(), file.first, bytes);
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
    static std::atomic<std::size_t> writes{0};
    maybe_test_crash("write", ++writes);
    std::set<fs::path> parents;
    for (std::size_t i = 0; i < files.size(); ++i) {
      fs::rename(temps[i], files[i].first, ec);
      if (ec) throw_output_error(files[i].first, "cannot rename the temp file onto it", ec.value());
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

std::size_t remove_stale_temps(const fs::path& dir) {
  std::error_code ec;
  std::size_t removed = 0;
  const std::string mine = ".tmp." + std::to_string(::getpid()) + ".";
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    // ".NAME.tmp.PID.N" as temp_beside makes them, of another process.
    if (name.size() < 2 || name[0] != '.' || name.find(".tmp.") == std::string::npos || name.find(mine) != std::string::npos)
      continue;
    std::error_code rm;
    if (it->is_regular_file(rm) && fs::remove(it->path(), rm)) ++removed;
  }
  return removed;
}

void refuse_non_empty_folder(const fs::path& dir, bool force, const std::string& force_flag) {
  std::error_code ec;
  if (force || !fs::exists(dir, ec)) return;
  if (!fs::is_directory(dir, ec)) throw OutputError(dir, "exists and is not a folder");
  fs::directory_iterator it(dir, ec);
  if (ec) throw_output_error(dir, "cannot read the folder", ec.value());
  if (it == fs::directory_iterator()) return;
  throw UsageError(fmt::format("{}: the output folder is not empty (it holds {}); give a new or empty folder, or {} to "
                               "write over what is there", dir.string(), it->path().filename().string(), force_flag));
}

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw MissingInput(path, fs::exists(path) ? "cannot open for reading" : "no such file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return std::move(ss).str();
}

}  // namespace jishou
