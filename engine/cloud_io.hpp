// Survey point-cloud files: PLY, PCD v0.7 (ascii, binary, binary_compressed), XYZ/PTS text and
// LAS 1.0-1.4 (uncompressed) in; binary PLY out. Coordinates stay double until the origin is taken off.
#pragma once
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "engine/cloud.hpp"

namespace jishou {

// What a cloud file held (filled by read_cloud when asked).
struct CloudFileInfo {
  std::string format;                   // "ply", "pcd", "xyz", "pts" or "las"
  std::size_t points = 0;               // points kept (finite)
  std::size_t dropped_nonfinite = 0;    // points with a NaN or infinite coordinate, dropped
  std::vector<std::string> properties;  // per-point fields in the file ("x", "y", "z", "intensity", ...)
  std::string coord_type;               // how x/y/z are stored ("float", "double", "int32*scale", "text")
  Eigen::Vector3d bbox_min = Eigen::Vector3d::Zero();  // exact bounds of the finite points as read,
  Eigen::Vector3d bbox_max = Eigen::Vector3d::Zero();  // full coordinates (zero when none)
};

// Reads a cloud, choosing the reader by extension (.ply .pcd .xyz .txt .pts .las), then by the
// file's magic when that names another format. The origin is the centre of the bounding box of
// the finite points (computed in double); non-finite points are dropped and counted.
// Throws MissingInput when the file cannot be opened, DataError("FILE: problem") on bad content,
// on an unknown extension and on .laz/.e57.
Cloud read_cloud(const std::filesystem::path& path, CloudFileInfo* info = nullptr);

// Same from bytes in memory; `format` is "ply", "pcd", "xyz", "pts", "las" or "" (detect from
// content, else xyz). `name` is used in error messages (fuzzing and tests).
Cloud read_cloud_bytes(const std::string& bytes, const std::string& name, const std::string& format,
                       CloudFileInfo* info = nullptr);

struct CloudWriteSettings {
  bool force_double = false;  // always write double x/y/z
};
// Writes binary little-endian PLY atomically, in full coordinates (origin added), with normals
// when the cloud has them. x/y/z are double when forced, when any |coordinate| >= 1e5 m, or when
// float32 would move any coordinate by more than 0.5 mm; else float.
void write_cloud_ply(const std::filesystem::path& path, const Cloud& cloud, const CloudWriteSettings& s = {});

}  // namespace jishou
