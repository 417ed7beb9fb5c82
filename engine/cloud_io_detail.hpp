// Internal to the cloud readers (engine/cloud_io*.cpp): what each format reader returns before
// the origin is chosen and non-finite points are dropped.
#pragma once
#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

namespace jishou::cloud_io_detail {

struct RawCloud {
  std::vector<Eigen::Vector3d> positions;  // full coordinates, as read (may be non-finite)
  std::vector<Eigen::Vector3f> normals;    // empty or one per position
  std::vector<std::string> properties;
  std::string coord_type;
};

// Each reads a whole file held in memory and throws DataError("NAME: problem").
RawCloud read_pcd(std::string_view bytes, const std::string& name);
RawCloud read_las(std::string_view bytes, const std::string& name);
RawCloud read_text(std::string_view bytes, const std::string& name, bool pts);

// Decompresses LZF (liblzf format) into exactly `out_size` bytes; throws DataError naming `name`
// on any malformed or out-of-bounds stream.
std::string lzf_decompress(const unsigned char* in, std::size_t in_size, std::size_t out_size,
                           const std::string& name);

}  // namespace jishou::cloud_io_detail
