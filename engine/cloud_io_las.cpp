// LAS 1.0-1.4 reader (uncompressed): public header, point data formats 0-10, X/Y/Z as int32
// times scale plus offset in double. LAZ (compressed) files are refused with a clear message.
#include <fmt/format.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "engine/cloud_io_detail.hpp"
#include "library/error.hpp"

namespace jishou::cloud_io_detail {
namespace {

[[noreturn]] void fail(const std::string& name, const std::string& problem) { throw DataError(name + ": " + problem); }

template <typename T>
T le(const unsigned char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  if constexpr (std::endian::native == std::endian::big && sizeof(T) > 1) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    std::memcpy(&v, b, sizeof(T));
  }
  return v;
}

// Minimum record length of each point data format (LAS 1.4 R15, tables 7-17).
constexpr std::size_t kRecordLength[11] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};

std::vector<std::string> dimensions(unsigned format, std::size_t record_length) {
  std::vector<std::string> d = {"X", "Y", "Z", "intensity", "return_number", "number_of_returns"};
  if (format >= 6) d.push_back("classification_flags");
  d.insert(d.end(), {"scan_direction_flag", "edge_of_flight_line", "classification", "user_data", "scan_angle",
                     "point_source_id"});
  const bool gps = format == 1 || format >= 3;
  const bool rgb = format == 2 || format == 3 || format == 5 || format == 7 || format == 8 || format == 10;
  const bool nir = format == 8 || format == 10;
  const bool wave = format == 4 || format == 5 || format == 9 || format == 10;
  if (format >= 6) d.push_back("scanner_channel");
  if (gps) d.push_back("gps_time");
  if (rgb) d.insert(d.end(), {"red", "green", "blue"});
  if (nir) d.push_back("nir");
  if (wave) d.push_back("wave_packet");
  if (record_length > kRecordLength[format]) d.push_back(fmt::format("extra_bytes[{}]", record_length - kRecordLength[format]));
  return d;
}

}  // namespace

RawCloud read_las(std::string_view bytes, const std::string& name) {
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  const std::size_t size = bytes.size();
  if (size < 4 || std::memcmp(b, "LASF", 4) != 0) fail(name, "not a LAS file (no 'LASF' signature)");
  if (size < 227) fail(name, fmt::format("LAS header truncated ({} bytes, need at least 227)", size));
  const unsigned major = b[24], minor = b[25];
  if (major != 1 || minor > 4) fail(name, fmt::format("unsupported LAS version {}.{} (1.0 to 1.4)", major, minor));
  const std::size_t header_size = le<std::uint16_t>(b + 94);
  const std::size_t offset = le<std::uint32_t>(b + 96);
  const unsigned format_byte = b[104];
  const std::size_t record_length = le<std::uint16_t>(b + 105);
  const std::uint64_t legacy_count = le<std::uint32_t>(b + 107);
  if (format_byte & 0xC0u)
    fail(name, "LAZ (compressed LAS) is not supported, export as PLY or LAS");
  if (format_byte > 10) fail(name, fmt::format("unknown LAS point data format {}", format_byte));
  if (header_size < 227 || header_size > size)
    fail(name, fmt::format("bad LAS header size {} (file has {} bytes)", header_size, size));
  if (offset < header_size || offset > size)
    fail(name, fmt::format("bad LAS offset to point data {} (header {} bytes, file {} bytes)", offset, header_size, size));
  if (record_length < kRecordLength[format_byte])
    fail(name, fmt::format("LAS point record length {} is shorter than the {} bytes of point format {}", record_length,
                           kRecordLength[format_byte], format_byte));
  std::uint64_t count = legacy_count;
  if (minor >= 4 && header_size >= 255) {
    const std::uint64_t extended = le<std::uint64_t>(b + 247);
    if (legacy_count == 0) count = extended;
    else if (extended != 0 && extended != legacy_count)
      fail(name, fmt::format("LAS legacy point count {} differs from the extended count {}", legacy_count, extended));
  }
  const double scale[3] = {le<double>(b + 131), le<double>(b + 139), le<double>(b + 147)};
  const double off[3] = {le<double>(b + 155), le<double>(b + 163), le<double>(b + 171)};
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(scale[k]) || scale[k] == 0.0) fail(name, fmt::format("bad LAS scale factor {}", scale[k]));
    if (!std::isfinite(off[k])) fail(name, fmt::format("bad LAS offset {}", off[k]));
  }
  const std::size_t avail = size - offset;
  if (count > avail / record_length)
    fail(name, fmt::format("LAS header declares {} points of {} bytes but only {} bytes of point data remain "
                           "(truncated?)", count, record_length, avail));
  RawCloud raw;
  raw.properties = dimensions(format_byte, record_length);
  raw.coord_type = fmt::format("int32*scale ({:g} {:g} {:g})", scale[0], scale[1], scale[2]);
  raw.positions.resize(count);
  const unsigned char* p = b + offset;
  for (std::uint64_t i = 0; i < count; ++i, p += record_length)
    raw.positions[i] = Eigen::Vector3d(le<std::int32_t>(p) * scale[0] + off[0], le<std::int32_t>(p + 4) * scale[1] + off[1],
                                       le<std::int32_t>(p + 8) * scale[2] + off[2]);
  return raw;
}

}  // namespace jishou::cloud_io_detail
