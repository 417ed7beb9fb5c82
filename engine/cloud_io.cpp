// Cloud file dispatch, origin choice and the PLY writer; format readers in cloud_io_*.cpp.
#include "engine/cloud_io.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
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

bool starts_with(const std::string& s, std::string_view p) { return s.size() >= p.size() && s.compare(0, p.size(), p) == 0; }

// Format named by the file's magic, or "" when the content does not say.
std::string sniff(const std::string& bytes) {
  if (starts_with(bytes, "ply\n") || starts_with(bytes, "ply\r\n")) return "ply";
  if (starts_with(bytes, "LASF")) return "las";
  if (starts_with(bytes, "ASTM-E57")) return "e57";
  // PCD: optional '#' comment lines, then a VERSION or FIELDS line.
  std::size_t pos = 0;
  for (int lines = 0; lines < 16 && pos < bytes.size(); ++lines) {
    const std::size_t nl = std::min(bytes.find('\n', pos), bytes.size());
    const std::string_view line(bytes.data() + pos, nl - pos);
    if (line.starts_with("VERSION") || line.starts_with("FIELDS")) return "pcd";
    if (!line.starts_with("#")) break;
    pos = nl + 1;
  }
  return "";
}

std::string slurp(const fs::path& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    std::error_code ec;
    if (fs::is_directory(path, ec)) throw MissingInput(path, "is a folder, not a cloud file");
    throw MissingInput(path, fs::exists(path, ec) ? "cannot open for reading" : "no such file");
  }
  std::string bytes;
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (!ec && size > 0) {
    bytes.resize(size);
    bytes.resize(std::fread(bytes.data(), 1, size, f));
  }
  char buf[65536];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) bytes.append(buf, n);
  const bool err = std::ferror(f) != 0;
  std::fclose(f);
  if (err) throw MissingInput(path, "read error");
  return bytes;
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
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z())) continue;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
    ++finite;
  }
  Cloud cloud;
  if (finite > 0) {
    cloud.origin = 0.5 * lo + 0.5 * hi;  // halves first: no overflow near the double range
    // float32 local coordinates must stay finite (and a survey is never 1e30 m wide).
    if (!(0.5 * hi - 0.5 * lo).allFinite() || (0.5 * hi - 0.5 * lo).maxCoeff() > 1e30)
      throw DataError(name + ": " + fmt::format("coordinates span [{}, {}] x [{}, {}] x [{}, {}], too large for a cloud",
                                                lo.x(), hi.x(), lo.y(), hi.y(), lo.z(), hi.z()));
  }
  cloud.points.reserve(finite);
  if (with_normals) cloud.normals.reserve(finite);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& p = raw.positions[i];
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z())) continue;
    cloud.points.push_back((p - cloud.origin).cast<float>());
    if (with_normals) cloud.normals.push_back(raw.normals[i]);
  }
  if (info) {
    info->points = finite;
    info->dropped_nonfinite = n - finite;
    info->properties = std::move(raw.properties);
    info->coord_type = std::move(raw.coord_type);
    info->bbox_min = finite > 0 ? lo : Eigen::Vector3d::Zero();
    info->bbox_max = finite > 0 ? hi : Eigen::Vector3d::Zero();
  }
  return cloud;
}

RawCloud from_ply(PlyData&& ply) {
  RawCloud raw;
  raw.positions = std::move(ply.positions);
  raw.normals = std::move(ply.normals);
  raw.properties = std::move(ply.vertex_properties);
  raw.coord_type = ply.position_type;
  return raw;
}

[[noreturn]] void unsupported(const std::string& name, const std::string& what) {
  throw DataError(name + ": " + what + " is not supported, export as PLY or LAS");
}

}  // namespace

Cloud read_cloud_bytes(const std::string& bytes, const std::string& name, const std::string& format,
                       CloudFileInfo* info) {
  std::string fmt_name = format.empty() ? sniff(bytes) : format;
  if (fmt_name.empty()) fmt_name = "xyz";
  RawCloud raw;
  if (fmt_name == "ply") raw = from_ply(read_ply_bytes(bytes, name));
  else if (fmt_name == "pcd") raw = cloud_io_detail::read_pcd(bytes, name);
  else if (fmt_name == "las") raw = cloud_io_detail::read_las(bytes, name);
  else if (fmt_name == "xyz") raw = cloud_io_detail::read_text(bytes, name, false);
  else if (fmt_name == "pts") raw = cloud_io_detail::read_text(bytes, name, true);
  else if (fmt_name == "laz") unsupported(name, "LAZ (compressed LAS)");
  else if (fmt_name == "e57") unsupported(name, "E57");
  else throw UsageError(fmt::format("{}: unknown cloud format '{}' (ply, pcd, xyz, pts, las)", name, fmt_name));
  if (info) info->format = fmt_name;
  return to_cloud(std::move(raw), name, info);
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
  const std::string bytes = slurp(path);
  // The content wins when its magic names another format (a PLY saved as .xyz, say).
  const std::string by_content = sniff(bytes);
  return read_cloud_bytes(bytes, name, by_content.empty() ? by_ext : by_content, info);
}

void write_cloud_ply(const fs::path& path, const Cloud& cloud, const CloudWriteSettings& s) {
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
  if (!cloud.normals.empty() && cloud.normals.size() != cloud.size())
    throw UsageError(fmt::format("{}: cloud has {} normals for {} points", path.string(), cloud.normals.size(),
                                 cloud.size()));
  PlyWriteSettings ps;
  ps.double_positions = need_double;
  ps.comment = "written by jishou";
  write_ply(path, full, cloud.normals, {}, ps);
}

}  // namespace jishou
