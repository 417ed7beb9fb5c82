// PLY reader and writer (ascii, binary little and big endian; any scalar type; extra properties
// and extra elements skipped). The one PLY implementation of jishou: clouds and meshes both use it.
#pragma once
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace jishou {

// What a PLY file held, in full double precision. Throws DataError("FILE: problem") on any
// malformed, truncated or lying file; MissingInput when it cannot be opened.
struct PlyData {
  std::string format;                              // "ascii", "binary_little_endian", "binary_big_endian"
  std::vector<Eigen::Vector3d> positions;          // vertex x, y, z (non-finite rows kept as read)
  std::vector<Eigen::Vector3f> normals;            // vertex nx, ny, nz when all three present, else empty
  std::vector<std::array<std::uint32_t, 3>> faces; // faces, polygons fan-triangulated
  std::vector<std::string> vertex_properties;      // names of the vertex properties in the file
  std::vector<std::string> elements;               // names of all elements, in file order
  std::string position_type;                       // scalar type of x ("float", "double", ...)
  std::size_t polygons_triangulated = 0;           // faces with > 3 corners that were split
  std::size_t faces_invalid = 0;                   // faces with < 3 corners or out-of-range indices, dropped
};

PlyData read_ply(const std::filesystem::path& path);
// Same, from bytes in memory; `name` is used in error messages (fuzzing and tests).
PlyData read_ply_bytes(const std::string& bytes, const std::string& name);

// For large clouds: the same, but vertex positions come as float32 offsets `local` from a double
// `origin` at the centre of the bounding box of the finite vertices (data.positions stays empty;
// non-finite rows stay non-finite in `local`). Saves the double copy of every vertex.
struct PlyLocalData {
  PlyData data;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3f> local;                  // one per vertex
  Eigen::Vector3d bbox_min = Eigen::Vector3d::Zero();  // bounds of the finite vertices (double;
  Eigen::Vector3d bbox_max = Eigen::Vector3d::Zero();  // zero when there are none)
  std::size_t finite = 0;                              // vertices with finite x, y and z
};
PlyLocalData read_ply_local_bytes(std::string_view bytes, const std::string& name);

// Writes binary little-endian PLY atomically: vertex x,y,z as float or double (double when
// `double_positions`), normals when given (same count as positions), faces when given.
struct PlyWriteSettings {
  bool double_positions = false;
  std::string comment;  // optional "comment" line
};
void write_ply(const std::filesystem::path& path, const std::vector<Eigen::Vector3d>& positions,
               const std::vector<Eigen::Vector3f>& normals,
               const std::vector<std::array<std::uint32_t, 3>>& faces, const PlyWriteSettings& settings = {});

}  // namespace jishou
