// Cloud file dispatch, origin choice and the PLY writer; format readers in cloud_io_*.cpp.
#include "engine/cloud_io.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>

#include "engine/cloud_io_detail.hpp"
#include "library/error.hpp"
#include "library/ply.hpp"

namespace jishou {
namespace fs = std::filesystem;
using cloud_io_detail::RawCloud;

namespace {

constexpr const char* kAccepted = ".ply, .pcd, .xyz, .txt, .pts, .las";

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Format named by the file's magic, or "" when the content does not say.
std::string sniff(std::string_view bytes) {
  if (bytes.starts_with("ply\n") || bytes.starts_with("ply\r\n")) return "ply";
  if (bytes.starts_with("LASF")) return "las";
  if (bytes.starts_with("ASTM-E57")) return "e57";
  // PCD: optional '#' comment lines, then a VERSION or FIELDS line.
  std::size_t pos = 0;
  for (int lines = 0; lines < 16 && pos < bytes.size(); ++lines) {
    const std::size_t nl = std::min(bytes.find('\n', pos), bytes.size());
    const std::string_view line = bytes.substr(pos, nl - pos);
    if (line.starts_with("VERSION") || line.starts_with("FIELDS")) return "pcd";
    if (!line.starts_with("#")) break;
    pos = nl + 1;
  }
  return "";
}

// A whole input file in memory: mapped read-only when it is a regular file, else read.
// (A file truncated by another process while mapped would fault; survey inputs are not live files.)
class InputFile {
 public:
  explicit InputFile(const fs::path& path) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) {
      const int err = errno;
      std::error_code ec;
      throw MissingInput(path, fs::exists(path, ec) ? std::string("cannot open for reading: ") + std::strerror(err)
                                                    : std::string("no such file"));
    }
    struct stat st {};
    if (::fstat(fd_, &st) != 0) fail_read(path);
    if (S_ISDIR(st.st_mode)) {
      ::close(fd_);
      throw MissingInput(path, "is a folder, not a cloud file");
    }
    if (S_ISREG(st.st_mode) && st.st_size > 0) {
      void* m = ::mmap(nullptr, std::size_t(st.st_size), PROT_READ, MAP_PRIVATE, fd_, 0);
      if (m != MAP_FAILED) {
        map_ = m;
        size_ = std::size_t(st.st_size);
        ::madvise(map_, size_, MADV_SEQUENTIAL);
        return;
      }
    }
    char buf[65536];  // pipes, empty files, or no mmap
    for (;;) {
      const ssize_t n = ::read(fd_, buf, sizeof buf);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) fail_read(path);
      if (n == 0) break;
      copy_.append(buf, std::size_t(n));
    }
  }
  ~InputFile() {
    if (map_) ::munmap(map_, size_);
    if (fd_ >= 0) ::close(fd_);
  }
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;
  std::string_view bytes() const { return map_ ? std::string_view(static_cast<const char*>(map_), size_) : copy_; }

 private:
  [[noreturn]] void fail_read(const fs::path& path) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw MissingInput(path, std::string("read error: ") + std::strerror(err));
  }
  int fd_ = -1;
  void* map_ = nullptr;
  std::size_t size_ = 0;
  std::string copy_;
};

// float32 local coordinates must stay finite (and no survey is 1e30 m wide).
void check_span(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const std::string& name) {
  const Eigen::Vector3d half = 0.5 * hi - 0.5 * lo;
  if (!half.allFinite() || half.maxCoeff() > 1e30)
    throw DataError(name + ": " + fmt::format("coordinates span [{}, {}] x [{}, {}] x [{}, {}], too large for a cloud",
                                              lo.x(), hi.x(), lo.y(), hi.y(), lo.z(), hi.z()));
}

void fill_info(CloudFileInfo* info, std::size_t finite, std::size_t total, std::vector<std::string>&& props,
               std::string&& coord_type, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  if (!info) return;
  info->points = finite;
  info->dropped_nonfinite = total - finite;
  info->properties = std::move(props);
  info->coord_type = std::move(coord_type);
  info->bbox_min = finite > 0 ? lo : Eigen::Vector3d::Zero();
  info->bbox_max = finite > 0 ? hi : Eigen::Vector3d::Zero();
}

// Drops non-finite points, puts the origin at the centre of the double bounding box and
// stores float32 offsets from it.
Cloud to_cloud(RawCloud&& raw, const std::string& name, CloudFileInfo* info) {
  const std::size_t n = raw.positions.size();
  const bool with_normals = raw.normals.size() == n && n > 0;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  std::size_t finite = 0;
  for (const auto& p : raw.positions) {
    if (!p.allFinite()) continue;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
    ++finite;
  }
  Cloud cloud;
  if (finite > 0) {
    check_span(lo, hi, name);
    cloud.origin = 0.5 * lo + 0.5 * hi;  // halves first: no overflow near the double range
  }
  cloud.points.reserve(finite);
  if (with_normals) cloud.normals.reserve(finite);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& p = raw.positions[i];
    if (!p.allFinite()) continue;
    cloud.points.push_back((p - cloud.origin).cast<float>());
    if (with_normals) cloud.normals.push_back(raw.normals[i]);
  }
  fill_info(info, finite, n, std::move(raw.properties), std::move(raw.coord_type), lo, hi);
  return cloud;
}

// PLY: decoded straight into float offsets from the bounding-box centre (no double copy).
Cloud ply_cloud(std::string_view bytes, const std::string& name, CloudFileInfo* info) {
  PlyLocalData ply = read_ply_local_bytes(bytes, name);
  const std::size_t n = ply.local.size();
  if (ply.finite > 0) check_span(ply.bbox_min, ply.bbox_max, name);
  Cloud cloud;
  cloud.origin = ply.origin;
  cloud.points = std::move(ply.local);
  if (ply.data.normals.size() == n) cloud.normals = std::move(ply.data.normals);
  if (ply.finite != n) {  // within the checked span, a finite double gives a finite float offset
    std::size_t k = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!cloud.points[i].allFinite()) continue;
      cloud.points[k] = cloud.points[i];
      if (!cloud.normals.empty()) cloud.normals[k] = cloud.normals[i];
      ++k;
    }
    cloud.points.resize(k);
    if (!cloud.normals.empty()) cloud.normals.resize(k);
  }
  fill_info(info, ply.finite, n, std::move(ply.data.vertex_properties), std::move(ply.data.position_type),
            ply.bbox_min, ply.bbox_max);
  return cloud;
}

[[noreturn]] void unsupported(const std::string& name, const std::string& what) {
  throw DataError(name + ": " + what + " is not supported, export as PLY or LAS");
}

Cloud read_view(std::string_view bytes, const std::string& name, const std::string& format, CloudFileInfo* info) {
  std::string fmt_name = format.empty() ? sniff(bytes) : format;
  if (fmt_name.empty()) fmt_name = "xyz";
  if (fmt_name == "laz") unsupported(name, "LAZ (compressed LAS)");
  if (fmt_name == "e57") unsupported(name, "E57");
  Cloud cloud;
  if (fmt_name == "ply") {
    cloud = ply_cloud(bytes, name, info);
  } else {
    RawCloud raw;
    if (fmt_name == "pcd") raw = cloud_io_detail::read_pcd(bytes, name);
    else if (fmt_name == "las") raw = cloud_io_detail::read_las(bytes, name);
    else if (fmt_name == "xyz") raw = cloud_io_detail::read_text(bytes, name, false);
    else if (fmt_name == "pts") raw = cloud_io_detail::read_text(bytes, name, true);
    else throw UsageError(fmt::format("{}: unknown cloud format '{}' (ply, pcd, xyz, pts, las)", name, fmt_name));
    cloud = to_cloud(std::move(raw), name, info);
  }
  if (info) info->format = fmt_name;
  return cloud;
}

}  // namespace

Cloud read_cloud_bytes(const std::string& bytes, const std::string& name, const std::string& format,
                       CloudFileInfo* info) {
  return read_view(bytes, name, format, info);
}

Cloud read_cloud(const fs::path& path, CloudFileInfo* info) {
  const std::string ext = lower(path.extension().string());
  const std::string name = path.string();
  std::string by_ext;
  if (ext == ".ply") by_ext = "ply";
  else if (ext == ".pcd") by_ext = "pcd";
  else if (ext == ".xyz" || ext == ".txt") by_ext = "xyz";
  else if (ext == ".pts") by_ext = "pts";
  else if (ext == ".las") by_ext = "las";
  else if (ext == ".laz") unsupported(name, "LAZ (compressed LAS)");
  else if (ext == ".e57") unsupported(name, "E57");
  else
    throw DataError(path, fmt::format("unknown cloud file extension '{}'; accepted: {} (LAZ/E57: export as PLY or LAS)",
                                      ext, kAccepted));
  const InputFile file(path);
  // The content wins when its magic names another format (a PLY saved as .xyz, say).
  const std::string by_content = sniff(file.bytes());
  return read_view(file.bytes(), name, by_content.empty() ? by_ext : by_content, info);
}

void write_cloud_ply(const fs::path& path, const Cloud& cloud, const CloudWriteSettings& s) {
  if (!cloud.normals.empty() && cloud.normals.size() != cloud.size())
    throw UsageError(fmt::format("{}: cloud has {} normals for {} points", path.string(), cloud.normals.size(),
                                 cloud.size()));
  std::vector<Eigen::Vector3d> full(cloud.size());
  bool need_double = s.force_double;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    full[i] = cloud.point(i);
    for (int k = 0; k < 3 && !need_double; ++k) {
      const double v = full[i][k];
      // float32 spacing is 7.8 mm at 1e5 m; the second test keeps every coordinate within 0.5 mm.
      if (std::abs(v) >= 1e5 || std::abs(double(float(v)) - v) > 5e-4) need_double = true;
    }
  }
  PlyWriteSettings ps;
  ps.double_positions = need_double;
  ps.comment = "written by jishou";
  write_ply(path, full, cloud.normals, {}, ps);
}

}  // namespace jishou
