// PCD v0.5-0.7 reader: ascii, binary and binary_compressed (LZF, fields stored one after another).
#include <fmt/format.h>

#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string_view>

#include "engine/cloud_io_detail.hpp"
#include "library/error.hpp"
#include "library/text_scan.hpp"

namespace jishou::cloud_io_detail {
namespace {

[[noreturn]] void fail(const std::string& name, const std::string& problem) { throw DataError(name + ": " + problem); }

using text::printable;  // numbers: text::parse_number (out of range: +-inf, dropped as non-finite)

// The '\n'-terminated line at `pos` (without the '\n'; a '\r' is whitespace), `pos` moved past it;
// false at the end of `bytes`.
bool next_line(std::string_view bytes, std::size_t& pos, std::string_view& line) {
  if (pos >= bytes.size()) return false;
  std::size_t nl = bytes.find('\n', pos);
  if (nl == std::string_view::npos) nl = bytes.size();
  line = bytes.substr(pos, nl - pos);
  pos = std::min(nl + 1, bytes.size());
  return true;
}

template <typename T>
std::optional<T> parse_int(std::string_view w) {
  T v{};
  const auto r = std::from_chars(w.data(), w.data() + w.size(), v);
  if (r.ec != std::errc() || r.ptr != w.data() + w.size()) return std::nullopt;
  return v;
}

struct Field {
  std::string name;
  char type = 'F';
  std::size_t size = 4;
  std::size_t count = 1;
  std::size_t offset = 0;  // byte offset in a binary point record
  std::size_t first = 0;   // index of its first value in an ascii line
};

enum class DataKind { ascii, binary, compressed };

struct PcdHeader {
  std::vector<Field> fields;
  std::uint64_t width = 0, height = 1, points = 0;
  bool have_width = false, have_points = false;
  DataKind data = DataKind::ascii;
  std::size_t body = 0;
  std::size_t point_size = 0;
  std::size_t values_per_point = 0;
  std::size_t header_lines = 0;
};

PcdHeader parse_header(std::string_view bytes, const std::string& name) {
  if (bytes.empty()) fail(name, "empty file (not a PCD file)");
  PcdHeader h;
  std::vector<std::string_view> sizes, types, counts;
  bool have_fields = false, have_data = false;
  std::size_t pos = 0, line_no = 0;
  std::string_view line;
  while (!have_data && next_line(bytes, pos, line)) {
    ++line_no;
    const auto w = text::split_words(line);
    if (w.empty() || w[0].starts_with("#")) continue;
    auto bad = [&](const std::string& what) {
      fail(name, fmt::format("PCD header line {}: {}: '{}'", line_no, what, printable(line)));
    };
    const std::string_view key = w[0];
    const std::vector<std::string_view> args(w.begin() + 1, w.end());
    if (key == "VERSION") {
    } else if (key == "FIELDS" || key == "COLUMNS") {
      if (args.empty()) bad("no fields");
      for (auto a : args) h.fields.push_back({std::string(a)});
      have_fields = true;
    } else if (key == "SIZE") {
      sizes = args;
    } else if (key == "TYPE") {
      types = args;
    } else if (key == "COUNT") {
      counts = args;
    } else if (key == "WIDTH") {
      const auto v = args.size() == 1 ? parse_int<std::uint64_t>(args[0]) : std::nullopt;
      if (!v) bad("bad WIDTH");
      h.width = *v;
      h.have_width = true;
    } else if (key == "HEIGHT") {
      const auto v = args.size() == 1 ? parse_int<std::uint64_t>(args[0]) : std::nullopt;
      if (!v) bad("bad HEIGHT");
      h.height = *v;
    } else if (key == "VIEWPOINT") {
      if (args.size() != 7) bad("VIEWPOINT needs 7 numbers");
      for (auto a : args)
        if (!text::parse_number(a)) bad("bad VIEWPOINT number");
    } else if (key == "POINTS") {
      const auto v = args.size() == 1 ? parse_int<std::uint64_t>(args[0]) : std::nullopt;
      if (!v) bad("bad POINTS");
      h.points = *v;
      h.have_points = true;
    } else if (key == "DATA") {
      if (args.size() != 1) bad("DATA needs one word");
      if (args[0] == "ascii") h.data = DataKind::ascii;
      else if (args[0] == "binary") h.data = DataKind::binary;
      else if (args[0] == "binary_compressed") h.data = DataKind::compressed;
      else bad("unknown DATA kind (ascii, binary, binary_compressed)");
      have_data = true;
    } else {
      bad("unknown PCD header keyword");
    }
  }
  if (!have_data) fail(name, "PCD header has no DATA line (truncated or not a PCD file)");
  if (!have_fields) fail(name, "PCD header has no FIELDS line");
  const std::size_t nf = h.fields.size();
  if (sizes.size() != nf) fail(name, fmt::format("PCD SIZE has {} entries for {} fields", sizes.size(), nf));
  if (types.size() != nf) fail(name, fmt::format("PCD TYPE has {} entries for {} fields", types.size(), nf));
  if (!counts.empty() && counts.size() != nf)
    fail(name, fmt::format("PCD COUNT has {} entries for {} fields", counts.size(), nf));
  for (std::size_t i = 0; i < nf; ++i) {
    Field& f = h.fields[i];
    const auto sz = parse_int<std::size_t>(sizes[i]);
    if (types[i].size() != 1 || !sz) fail(name, fmt::format("PCD field '{}': bad SIZE/TYPE", f.name));
    f.type = types[i][0];
    f.size = *sz;
    const bool ok = ((f.type == 'I' || f.type == 'U') && (f.size == 1 || f.size == 2 || f.size == 4 || f.size == 8)) ||
                    (f.type == 'F' && (f.size == 4 || f.size == 8));
    if (!ok) fail(name, fmt::format("PCD field '{}': unsupported TYPE {} with SIZE {}", f.name, f.type, f.size));
    if (!counts.empty()) {
      const auto c = parse_int<std::size_t>(counts[i]);
      if (!c || *c == 0 || *c > 1000000) fail(name, fmt::format("PCD field '{}': bad COUNT", f.name));
      f.count = *c;
    }
    f.offset = h.point_size;
    f.first = h.values_per_point;
    h.point_size += f.size * f.count;
    h.values_per_point += f.count;
  }
  if (!h.have_width) fail(name, "PCD header has no WIDTH line");
  if (h.height != 0 && h.width > std::numeric_limits<std::uint64_t>::max() / h.height)
    fail(name, "PCD WIDTH x HEIGHT overflows");
  if (!h.have_points) h.points = h.width * h.height;
  else if (h.points != h.width * h.height)
    fail(name, fmt::format("PCD POINTS {} differs from WIDTH x HEIGHT = {} x {}", h.points, h.width, h.height));
  h.body = pos;
  h.header_lines = line_no;
  return h;
}

double load(const unsigned char* p, const Field& f) {
  auto get = [p](auto v) {
    std::memcpy(&v, p, sizeof(v));
    if constexpr (std::endian::native == std::endian::big) {
      unsigned char b[sizeof(v)];
      std::memcpy(b, &v, sizeof(v));
      for (std::size_t i = 0; i < sizeof(v) / 2; ++i) std::swap(b[i], b[sizeof(v) - 1 - i]);
      std::memcpy(&v, b, sizeof(v));
    }
    return double(v);
  };
  switch (f.type) {
    case 'I':
      switch (f.size) {
        case 1: return get(std::int8_t{});
        case 2: return get(std::int16_t{});
        case 4: return get(std::int32_t{});
        default: return get(std::int64_t{});
      }
    case 'U':
      switch (f.size) {
        case 1: return get(std::uint8_t{});
        case 2: return get(std::uint16_t{});
        case 4: return get(std::uint32_t{});
        default: return get(std::uint64_t{});
      }
    default: return f.size == 4 ? get(float{}) : get(double{});
  }
}

std::string type_name(const Field& f) {
  if (f.type == 'F') return f.size == 4 ? "float" : "double";
  return fmt::format("{}int{}", f.type == 'U' ? "u" : "", f.size * 8);
}

}  // namespace

std::string lzf_decompress(const unsigned char* in, std::size_t in_size, std::size_t out_size, const std::string& name) {
  std::string out(out_size, '\0');
  auto* op = reinterpret_cast<unsigned char*>(out.data());
  unsigned char* const out_begin = op;
  unsigned char* const out_end = op + out_size;
  const unsigned char* ip = in;
  const unsigned char* const in_end = in + in_size;
  auto corrupt = [&](const char* what) {
    fail(name, fmt::format("corrupt LZF data at compressed byte {}: {}", ip - in, what));
  };
  while (ip < in_end) {
    const unsigned ctrl = *ip++;
    if (ctrl < 32) {  // literal run of ctrl + 1 bytes
      const std::size_t len = ctrl + 1;
      if (std::size_t(in_end - ip) < len) corrupt("literal run past the end of the input");
      if (std::size_t(out_end - op) < len) corrupt("literal run past the declared size");
      std::memcpy(op, ip, len);
      op += len;
      ip += len;
    } else {  // back reference
      std::size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= in_end) corrupt("truncated back reference");
        len += *ip++;
      }
      len += 2;
      if (ip >= in_end) corrupt("truncated back reference");
      const std::size_t dist = ((ctrl & 0x1fu) << 8) + *ip++ + 1;
      if (dist > std::size_t(op - out_begin)) corrupt("back reference before the start of the output");
      if (std::size_t(out_end - op) < len) corrupt("back reference past the declared size");
      const unsigned char* ref = op - dist;
      for (std::size_t i = 0; i < len; ++i) op[i] = ref[i];  // may overlap: byte by byte
      op += len;
    }
  }
  if (op != out_end)
    fail(name, fmt::format("LZF data decompresses to {} bytes, header says {}", op - out_begin, out_size));
  return out;
}

RawCloud read_pcd(std::string_view bytes, const std::string& name) {
  const PcdHeader h = parse_header(bytes, name);
  int ix = -1, iy = -1, iz = -1, inx = -1, iny = -1, inz = -1;
  RawCloud raw;
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    const auto& n = h.fields[i].name;
    raw.properties.push_back(n);
    int* slot = n == "x" ? &ix : n == "y" ? &iy : n == "z" ? &iz : n == "normal_x" ? &inx
              : n == "normal_y" ? &iny : n == "normal_z" ? &inz : nullptr;
    if (slot && *slot < 0) *slot = int(i);
  }
  if (ix < 0 || iy < 0 || iz < 0) fail(name, "PCD file has no x, y or z field");
  for (int i : {ix, iy, iz})
    if (h.fields[std::size_t(i)].count != 1)
      fail(name, fmt::format("PCD field '{}' has COUNT {} (expected 1)", h.fields[std::size_t(i)].name,
                             h.fields[std::size_t(i)].count));
  const bool normals = inx >= 0 && iny >= 0 && inz >= 0 && h.fields[std::size_t(inx)].count == 1 &&
                       h.fields[std::size_t(iny)].count == 1 && h.fields[std::size_t(inz)].count == 1;
  raw.coord_type = type_name(h.fields[std::size_t(ix)]);
  const Field& fx = h.fields[std::size_t(ix)];
  const Field& fy = h.fields[std::size_t(iy)];
  const Field& fz = h.fields[std::size_t(iz)];
  const std::size_t remaining = bytes.size() - h.body;
  const auto* body = reinterpret_cast<const unsigned char*>(bytes.data()) + h.body;

  if (h.data == DataKind::ascii) {
    // One point per line: at least 2 bytes per value, so a lying POINTS fails before reserving.
    if (h.points > 0 && h.points > (remaining + 1) / (2 * h.values_per_point))
      fail(name, fmt::format("PCD header declares {} points but only {} bytes of data remain", h.points, remaining));
    raw.positions.reserve(h.points);
    if (normals) raw.normals.reserve(h.points);
    std::size_t pos = h.body, line_no = h.header_lines;  // file line numbers in messages
    std::vector<double> vals(h.values_per_point);
    std::string_view line;
    while (next_line(bytes, pos, line)) {
      ++line_no;
      const auto w = text::split_words(line);
      if (w.empty()) continue;
      if (raw.positions.size() == h.points)
        fail(name, fmt::format("PCD data has more than the {} points the header declares", h.points));
      if (w.size() != h.values_per_point)
        fail(name, fmt::format("PCD data line {} has {} values, expected {}", line_no, w.size(), h.values_per_point));
      for (std::size_t k = 0; k < w.size(); ++k) {
        const auto v = text::parse_number(w[k]);
        if (!v) fail(name, fmt::format("PCD data line {}: bad number '{}'", line_no, printable(w[k])));
        vals[k] = *v;
      }
      raw.positions.emplace_back(vals[fx.first], vals[fy.first], vals[fz.first]);
      if (normals)
        raw.normals.emplace_back(float(vals[h.fields[std::size_t(inx)].first]), float(vals[h.fields[std::size_t(iny)].first]),
                                 float(vals[h.fields[std::size_t(inz)].first]));
    }
    if (raw.positions.size() != h.points)
      fail(name, fmt::format("PCD header declares {} points but the data has {}", h.points, raw.positions.size()));
    return raw;
  }

  if (h.points > 0 && h.point_size > 0 && h.points > std::numeric_limits<std::size_t>::max() / h.point_size)
    fail(name, "PCD point count overflows");
  const std::size_t data_size = std::size_t(h.points) * h.point_size;
  std::string decompressed;
  const unsigned char* data = body;
  // Per-field column starts: binary is one record per point (AoS), compressed is one block per field (SoA).
  std::vector<std::size_t> start(h.fields.size()), step(h.fields.size());
  if (h.data == DataKind::binary) {
    if (remaining < data_size)
      fail(name, fmt::format("PCD header declares {} points ({} bytes) but only {} bytes of data remain (truncated?)",
                             h.points, data_size, remaining));
    if (remaining > data_size)
      fail(name, fmt::format("PCD binary data has {} bytes after the {} declared points", remaining - data_size, h.points));
    for (std::size_t i = 0; i < h.fields.size(); ++i) {
      start[i] = h.fields[i].offset;
      step[i] = h.point_size;
    }
  } else {
    if (remaining < 8) fail(name, "PCD binary_compressed data lacks its size words (truncated?)");
    std::uint32_t csize = 0, usize = 0;
    std::memcpy(&csize, body, 4);
    std::memcpy(&usize, body + 4, 4);
    if constexpr (std::endian::native == std::endian::big) {
      csize = __builtin_bswap32(csize);
      usize = __builtin_bswap32(usize);
    }
    if (usize != data_size)
      fail(name, fmt::format("PCD compressed data unpacks to {} bytes but {} points need {}", usize, h.points, data_size));
    if (csize > remaining - 8)
      fail(name, fmt::format("PCD compressed size {} exceeds the {} bytes that remain (truncated?)", csize, remaining - 8));
    // A back reference of 3 bytes yields at most 264: bound the output before allocating it.
    if (std::uint64_t(usize) > std::uint64_t(csize) * 90 + 64)
      fail(name, fmt::format("PCD compressed size {} cannot unpack to {} bytes", csize, usize));
    decompressed = lzf_decompress(body + 8, csize, usize, name);
    data = reinterpret_cast<const unsigned char*>(decompressed.data());
    std::size_t at = 0;
    for (std::size_t i = 0; i < h.fields.size(); ++i) {
      start[i] = at;
      step[i] = h.fields[i].size * h.fields[i].count;
      at += std::size_t(h.points) * step[i];
    }
  }
  raw.positions.resize(h.points);
  if (normals) raw.normals.resize(h.points);
  const std::size_t sx = start[std::size_t(ix)], sy = start[std::size_t(iy)], sz = start[std::size_t(iz)];
  const std::size_t tx = step[std::size_t(ix)], ty = step[std::size_t(iy)], tz = step[std::size_t(iz)];
  for (std::size_t i = 0; i < h.points; ++i)
    raw.positions[i] = Eigen::Vector3d(load(data + sx + i * tx, fx), load(data + sy + i * ty, fy), load(data + sz + i * tz, fz));
  if (normals) {
    const int in[3] = {inx, iny, inz};
    for (std::size_t i = 0; i < h.points; ++i)
      for (int k = 0; k < 3; ++k) {
        const std::size_t f = std::size_t(in[k]);
        raw.normals[i][k] = float(load(data + start[f] + i * step[f], h.fields[f]));
      }
  }
  return raw;
}

}  // namespace jishou::cloud_io_detail
