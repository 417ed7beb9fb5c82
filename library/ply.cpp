// PLY reader and writer. The whole file is read into memory, the header is parsed into a
// list of elements, then the body is decoded without iostreams: binary through memcpy plus an
// optional byte swap, ascii through std::from_chars. Every count is checked against the bytes
// that remain before anything is reserved, so a lying header fails cleanly instead of
// allocating or reading past the end.
#include "library/ply.hpp"

#include <fmt/format.h>

#include <bit>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <type_traits>
#include <cstring>
#include <optional>
#include <string_view>

#include "library/atomic_file.hpp"
#include "library/error.hpp"
#include "library/text_scan.hpp"

namespace jishou {
namespace {

enum class Scalar : std::uint8_t { i8, u8, i16, u16, i32, u32, f32, f64 };

std::size_t scalar_size(Scalar s) {
  switch (s) {
    case Scalar::i8:
    case Scalar::u8: return 1;
    case Scalar::i16:
    case Scalar::u16: return 2;
    case Scalar::i32:
    case Scalar::u32:
    case Scalar::f32: return 4;
    case Scalar::f64: return 8;
  }
  return 1;
}

const char* scalar_name(Scalar s) {
  switch (s) {
    case Scalar::i8: return "char";
    case Scalar::u8: return "uchar";
    case Scalar::i16: return "short";
    case Scalar::u16: return "ushort";
    case Scalar::i32: return "int";
    case Scalar::u32: return "uint";
    case Scalar::f32: return "float";
    case Scalar::f64: return "double";
  }
  return "?";
}

std::optional<Scalar> parse_scalar(std::string_view s) {
  if (s == "char" || s == "int8") return Scalar::i8;
  if (s == "uchar" || s == "uint8") return Scalar::u8;
  if (s == "short" || s == "int16") return Scalar::i16;
  if (s == "ushort" || s == "uint16") return Scalar::u16;
  if (s == "int" || s == "int32") return Scalar::i32;
  if (s == "uint" || s == "uint32") return Scalar::u32;
  if (s == "float" || s == "float32") return Scalar::f32;
  if (s == "double" || s == "float64") return Scalar::f64;
  return std::nullopt;
}

bool is_integer(Scalar s) { return s != Scalar::f32 && s != Scalar::f64; }

struct Property {
  std::string name;
  Scalar type = Scalar::f32;  // item type for lists
  bool list = false;
  Scalar count_type = Scalar::u8;
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> props;
};

enum class Format { ascii, binary_le, binary_be };

struct Header {
  Format format = Format::ascii;
  std::string format_name;
  std::vector<Element> elements;
  std::size_t body_offset = 0;
};

[[noreturn]] void fail(const std::string& name, const std::string& problem) {
  throw DataError(name + ": " + problem);
}

using text::is_space;
using text::printable;
using text::split_words;

Header parse_header(std::string_view bytes, const std::string& name) {
  if (bytes.empty()) fail(name, "empty file (not a PLY file)");
  Header h;
  std::size_t pos = 0;
  std::size_t line_no = 0;
  auto next_line = [&]() -> std::optional<std::string_view> {
    if (pos >= bytes.size()) return std::nullopt;
    std::size_t nl = bytes.find('\n', pos);
    if (nl == std::string_view::npos) nl = bytes.size();
    std::string_view line(bytes.data() + pos, nl - pos);
    pos = nl < bytes.size() ? nl + 1 : nl;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    return line;
  };
  const auto first = next_line();
  if (!first || *first != "ply") fail(name, "not a PLY file (first line is not 'ply')");
  bool have_format = false, ended = false;
  while (const auto line = next_line()) {
    const auto w = split_words(*line);
    if (w.empty()) continue;
    const std::string_view key = w[0];
    auto bad = [&](const std::string& what) {
      fail(name, fmt::format("PLY header line {}: {}: '{}'", line_no, what, printable(*line)));
    };
    if (key == "comment" || key == "obj_info") continue;
    if (key == "end_header") {
      ended = true;
      break;
    }
    if (key == "format") {
      if (have_format) bad("second format line");
      if (w.size() != 3) bad("format line needs a format and a version");
      if (w[1] == "ascii") h.format = Format::ascii;
      else if (w[1] == "binary_little_endian") h.format = Format::binary_le;
      else if (w[1] == "binary_big_endian") h.format = Format::binary_be;
      else bad("unknown format");
      if (w[2] != "1.0" && w[2] != "1") bad("unsupported PLY version");
      h.format_name = std::string(w[1]);
      have_format = true;
    } else if (key == "element") {
      if (w.size() != 3) bad("element line needs a name and a count");
      Element e;
      e.name = std::string(w[1]);
      const auto r = std::from_chars(w[2].data(), w[2].data() + w[2].size(), e.count);
      if (r.ec != std::errc() || r.ptr != w[2].data() + w[2].size()) bad("bad element count");
      h.elements.push_back(std::move(e));
    } else if (key == "property") {
      if (h.elements.empty()) bad("property before any element");
      Property p;
      if (w.size() >= 2 && w[1] == "list") {
        if (w.size() != 5) bad("list property needs a count type, an item type and a name");
        const auto ct = parse_scalar(w[2]);
        const auto it = parse_scalar(w[3]);
        if (!ct || !it) bad("unknown scalar type");
        if (!is_integer(*ct)) bad("list count type must be an integer type");
        p.list = true;
        p.count_type = *ct;
        p.type = *it;
        p.name = std::string(w[4]);
      } else {
        if (w.size() != 3) bad("property line needs a type and a name");
        const auto t = parse_scalar(w[1]);
        if (!t) bad("unknown scalar type");
        p.type = *t;
        p.name = std::string(w[2]);
      }
      h.elements.back().props.push_back(std::move(p));
    } else {
      bad("unknown header keyword");
    }
  }
  if (!ended) fail(name, "PLY header has no end_header line (truncated or not a PLY file)");
  if (!have_format) fail(name, "PLY header has no format line");
  h.body_offset = pos;
  return h;
}

// ---- binary decoding ----

template <typename U>
U bswap(U v) {
  if constexpr (sizeof(U) == 2) return U(__builtin_bswap16(v));
  else if constexpr (sizeof(U) == 4) return U(__builtin_bswap32(v));
  else if constexpr (sizeof(U) == 8) return U(__builtin_bswap64(v));
  else return v;
}

template <typename T, bool Swap>
inline T load(const unsigned char* p) {
  if constexpr (sizeof(T) == 1) {
    T v;
    std::memcpy(&v, p, 1);
    return v;
  } else {
    using U = std::conditional_t<sizeof(T) == 2, std::uint16_t,
                                 std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>;
    U u;
    std::memcpy(&u, p, sizeof(U));
    if constexpr (Swap) u = bswap(u);
    return std::bit_cast<T>(u);
  }
}

template <bool Swap>
inline double decode(const unsigned char* p, Scalar t) {
  switch (t) {
    case Scalar::i8: return load<std::int8_t, Swap>(p);
    case Scalar::u8: return load<std::uint8_t, Swap>(p);
    case Scalar::i16: return load<std::int16_t, Swap>(p);
    case Scalar::u16: return load<std::uint16_t, Swap>(p);
    case Scalar::i32: return load<std::int32_t, Swap>(p);
    case Scalar::u32: return load<std::uint32_t, Swap>(p);
    case Scalar::f32: return load<float, Swap>(p);
    case Scalar::f64: return load<double, Swap>(p);
  }
  return 0.0;
}

// Shared context for error messages: which element and row is being read.
struct Where {
  const std::string* name = nullptr;
  const Element* element = nullptr;
  std::uint64_t row = 0;
  [[noreturn]] void fail_here(const std::string& problem) const {
    fail(*name, fmt::format("{} in element '{}' row {} of {}", problem, element->name, row, element->count));
  }
};

template <bool Swap>
struct BinaryIn {
  static constexpr bool ascii = false;
  const unsigned char* p;
  const unsigned char* end;
  Where where;
  std::size_t remaining() const { return std::size_t(end - p); }
  double scalar(Scalar t) {
    const std::size_t n = scalar_size(t);
    if (remaining() < n) where.fail_here("unexpected end of data (truncated file or header count too large)");
    const double v = decode<Swap>(p, t);
    p += n;
    return v;
  }
  void skip_items(std::uint64_t n, Scalar t) { p += n * scalar_size(t); }  // n checked by list_count
  // Most bytes a list of `n` items of `t` may need at least; used to bound list counts.
  static std::size_t min_item_bytes(Scalar t) { return scalar_size(t); }
  bool at_end() const { return p == end; }
};

struct AsciiIn {
  static constexpr bool ascii = true;
  const char* p;
  const char* end;
  Where where;
  std::size_t remaining() const { return std::size_t(end - p); }
  double scalar(Scalar) {
    while (p < end && is_space(*p)) ++p;
    if (p == end) where.fail_here("unexpected end of data (truncated file or header count too large)");
    const char* start = p;
    while (p < end && !is_space(*p)) ++p;
    const std::string_view word(start, std::size_t(p - start));
    double v = 0.0;  // out of range: +-inf or the nearest small value, checked by the caller
    if (text::parse_double(word, v) == text::NumberStatus::syntax)
      where.fail_here(fmt::format("bad number '{}'", printable(word)));
    return v;
  }
  void skip_items(std::uint64_t n, Scalar t) {
    for (std::uint64_t i = 0; i < n; ++i) scalar(t);
  }
  static std::size_t min_item_bytes(Scalar) { return 2; }  // one digit and one separator
  bool at_end() {
    while (p < end && is_space(*p)) ++p;
    return p == end;
  }
};

template <class In>
std::uint64_t list_count(In& in, const Property& prop) {
  const double v = in.scalar(prop.count_type);
  if (!(v >= 0.0 && v <= 9007199254740992.0) || v != std::floor(v))  // non-negative integer below 2^53
    in.where.fail_here(fmt::format("bad list count {} for '{}'", v, prop.name));
  const std::uint64_t n = std::uint64_t(v);
  // Ascii: the last item needs no trailing separator, hence the +1.
  const std::size_t avail = in.remaining() + (In::ascii ? 1 : 0);
  if (n > avail / In::min_item_bytes(prop.type))
    in.where.fail_here(fmt::format("list count {} for '{}' exceeds the remaining data", n, prop.name));
  return n;
}

// Smallest number of bytes one row of `e` can take.
std::size_t min_row_bytes(const Element& e, bool ascii) {
  std::size_t n = 0;
  for (const auto& p : e.props) n += ascii ? 2 : scalar_size(p.list ? p.count_type : p.type);
  return n;
}

bool fixed_stride(const Element& e) {
  for (const auto& p : e.props)
    if (p.list) return false;
  return true;
}

int find_prop(const Element& e, std::string_view n) {
  for (std::size_t i = 0; i < e.props.size(); ++i)
    if (e.props[i].name == n) return int(i);
  return -1;
}

template <class In>
void skip_element(In& in, const Element& e) {
  if (e.props.empty()) return;  // rows without properties hold no data
  if constexpr (!In::ascii) {
    if (fixed_stride(e)) {  // count already bounded by check_count
      in.p += e.count * min_row_bytes(e, false);
      return;
    }
  }
  for (in.where.row = 0; in.where.row < e.count; ++in.where.row)
    for (const auto& p : e.props) {
      if (p.list) in.skip_items(list_count(in, p), p.type);
      else in.scalar(p.type);
    }
}

// Float-local output (read_ply_local_bytes): bounds of the finite rows, origin, float offsets.
struct LocalOut {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  std::size_t finite = 0;
  std::vector<Eigen::Vector3f>* local = nullptr;
  Eigen::Vector3d* origin = nullptr;
  void add(double x, double y, double z) {
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) return;
    const Eigen::Vector3d p(x, y, z);
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
    ++finite;
  }
  void set_origin() { *origin = finite > 0 ? Eigen::Vector3d(0.5 * lo + 0.5 * hi) : Eigen::Vector3d::Zero(); }
};

// Calls f(row, x, y, z) for every fixed-size binary vertex row; one loop per type of x/y/z.
template <typename T, bool Swap, class F>
void each_xyz_typed(const unsigned char* base, std::size_t stride, std::uint64_t count, const std::size_t* o, F&& f) {
  for (std::uint64_t r = 0; r < count; ++r) {
    const unsigned char* row = base + r * stride;
    f(r, double(load<T, Swap>(row + o[0])), double(load<T, Swap>(row + o[1])), double(load<T, Swap>(row + o[2])));
  }
}
template <bool Swap, class F>
void each_xyz(const unsigned char* base, std::size_t stride, std::uint64_t count, const Scalar* t, const std::size_t* o,
              F&& f) {
  const bool same = t[0] == t[1] && t[1] == t[2];
  if (same && t[0] == Scalar::f32) return each_xyz_typed<float, Swap>(base, stride, count, o, f);
  if (same && t[0] == Scalar::f64) return each_xyz_typed<double, Swap>(base, stride, count, o, f);
  for (std::uint64_t r = 0; r < count; ++r) {
    const unsigned char* row = base + r * stride;
    f(r, decode<Swap>(row + o[0], t[0]), decode<Swap>(row + o[1], t[1]), decode<Swap>(row + o[2], t[2]));
  }
}

// Binary vertex rows of fixed size: decoded straight from the bytes, in double or float-local form.
template <bool Swap>
void read_vertices_fixed(BinaryIn<Swap>& in, const Element& e, const std::array<int, 6>& idx, PlyData& out,
                         LocalOut* local) {
  std::vector<std::size_t> offset(e.props.size());
  std::size_t stride = 0;
  for (std::size_t i = 0; i < e.props.size(); ++i) {
    offset[i] = stride;
    stride += scalar_size(e.props[i].type);
  }
  const unsigned char* base = in.p;
  const std::size_t o[3] = {offset[std::size_t(idx[0])], offset[std::size_t(idx[1])], offset[std::size_t(idx[2])]};
  const Scalar t[3] = {e.props[std::size_t(idx[0])].type, e.props[std::size_t(idx[1])].type,
                       e.props[std::size_t(idx[2])].type};
  if (!local) {
    out.positions.resize(e.count);
    Eigen::Vector3d* dst = out.positions.data();
    each_xyz<Swap>(base, stride, e.count, t, o, [dst](std::uint64_t r, double x, double y, double z) {
      dst[r] = Eigen::Vector3d(x, y, z);
    });
  } else {
    // Two passes over the bytes: bounds in double, then float offsets from the centre.
    each_xyz<Swap>(base, stride, e.count, t, o, [local](std::uint64_t, double x, double y, double z) {
      local->add(x, y, z);
    });
    local->set_origin();
    local->local->resize(e.count);
    Eigen::Vector3f* dst = local->local->data();
    const double cx = local->origin->x(), cy = local->origin->y(), cz = local->origin->z();
    each_xyz<Swap>(base, stride, e.count, t, o, [=](std::uint64_t r, double x, double y, double z) {
      dst[r] = Eigen::Vector3f(float(x - cx), float(y - cy), float(z - cz));
    });
  }
  if (idx[3] >= 0) {
    out.normals.resize(e.count);
    const std::size_t on[3] = {offset[std::size_t(idx[3])], offset[std::size_t(idx[4])], offset[std::size_t(idx[5])]};
    const Scalar tn[3] = {e.props[std::size_t(idx[3])].type, e.props[std::size_t(idx[4])].type,
                          e.props[std::size_t(idx[5])].type};
    Eigen::Vector3f* dst = out.normals.data();
    each_xyz<Swap>(base, stride, e.count, tn, on, [dst](std::uint64_t r, double x, double y, double z) {
      dst[r] = Eigen::Vector3f(float(x), float(y), float(z));
    });
  }
  in.p += e.count * stride;
}

// Converts decoded double positions to the float-local form and frees them.
void positions_to_local(std::vector<Eigen::Vector3d>& positions, LocalOut& local) {
  for (const auto& p : positions) local.add(p.x(), p.y(), p.z());
  local.set_origin();
  local.local->resize(positions.size());
  for (std::size_t i = 0; i < positions.size(); ++i) (*local.local)[i] = (positions[i] - *local.origin).cast<float>();
  std::vector<Eigen::Vector3d>().swap(positions);
}

template <class In>
void read_vertices(In& in, const Element& e, PlyData& out, LocalOut* local) {
  std::array<int, 6> idx = {find_prop(e, "x"), find_prop(e, "y"), find_prop(e, "z"),
                            find_prop(e, "nx"), find_prop(e, "ny"), find_prop(e, "nz")};
  if (idx[0] < 0 || idx[1] < 0 || idx[2] < 0) fail(*in.where.name, "PLY vertex element lacks x, y or z");
  for (int k = 0; k < 6; ++k)
    if (idx[std::size_t(k)] >= 0 && e.props[std::size_t(idx[std::size_t(k)])].list)
      fail(*in.where.name, fmt::format("PLY vertex property '{}' is a list", e.props[std::size_t(idx[std::size_t(k)])].name));
  if (idx[3] < 0 || idx[4] < 0 || idx[5] < 0) idx[3] = idx[4] = idx[5] = -1;
  for (const auto& p : e.props) out.vertex_properties.push_back(p.name);
  out.position_type = scalar_name(e.props[std::size_t(idx[0])].type);
  if constexpr (!In::ascii) {
    if (fixed_stride(e)) {
      read_vertices_fixed(in, e, idx, out, local);
      return;
    }
  }
  out.positions.reserve(e.count);
  if (idx[3] >= 0) out.normals.reserve(e.count);
  std::vector<double> row(e.props.size(), 0.0);
  for (in.where.row = 0; in.where.row < e.count; ++in.where.row) {
    for (std::size_t k = 0; k < e.props.size(); ++k) {
      const auto& p = e.props[k];
      if (p.list) in.skip_items(list_count(in, p), p.type);
      else row[k] = in.scalar(p.type);
    }
    out.positions.emplace_back(row[std::size_t(idx[0])], row[std::size_t(idx[1])], row[std::size_t(idx[2])]);
    if (idx[3] >= 0)
      out.normals.emplace_back(float(row[std::size_t(idx[3])]), float(row[std::size_t(idx[4])]),
                               float(row[std::size_t(idx[5])]));
  }
  if (local) positions_to_local(out.positions, *local);
}

template <class In>
void read_faces(In& in, const Element& e, int list_index, std::uint64_t vertex_count, PlyData& out) {
  out.faces.reserve(e.count);
  std::vector<std::uint32_t> poly;
  for (in.where.row = 0; in.where.row < e.count; ++in.where.row) {
    for (std::size_t k = 0; k < e.props.size(); ++k) {
      const auto& p = e.props[k];
      if (int(k) != list_index) {
        if (p.list) in.skip_items(list_count(in, p), p.type);
        else in.scalar(p.type);
        continue;
      }
      const std::uint64_t n = list_count(in, p);
      poly.clear();
      bool bad = n < 3;
      for (std::uint64_t j = 0; j < n; ++j) {
        const double v = in.scalar(p.type);
        if (!(v >= 0.0 && v < double(vertex_count)) || v != std::floor(v)) bad = true;
        else if (!bad) poly.push_back(std::uint32_t(v));
      }
      if (bad) {
        ++out.faces_invalid;
        continue;
      }
      for (std::size_t j = 1; j + 1 < poly.size(); ++j) out.faces.push_back({poly[0], poly[j], poly[j + 1]});
      if (poly.size() > 3) ++out.polygons_triangulated;
    }
  }
}

template <class In>
void read_body(In& in, const Header& h, PlyData& out, LocalOut* local) {
  const Element* vertex = nullptr;
  for (const auto& e : h.elements) {
    if (e.name == "vertex") {
      if (vertex) fail(*in.where.name, "PLY header has two vertex elements");
      vertex = &e;
    }
  }
  if (!vertex) fail(*in.where.name, "PLY file has no vertex element");
  if (vertex->count > std::numeric_limits<std::uint32_t>::max())
    fail(*in.where.name, fmt::format("PLY vertex count {} is too large", vertex->count));
  for (const auto& e : h.elements) {
    out.elements.push_back(e.name);
    in.where.element = &e;
    in.where.row = 0;
    // A lying count fails here, before anything is reserved.
    const std::size_t min_row = min_row_bytes(e, In::ascii);
    const std::size_t avail = in.remaining() + (In::ascii ? 1 : 0);
    if (min_row > 0 && e.count > avail / min_row)
      fail(*in.where.name, fmt::format("PLY header declares {} '{}' rows but only {} bytes of data remain",
                                       e.count, e.name, in.remaining()));
    if (&e == vertex) {
      read_vertices(in, e, out, local);
      continue;
    }
    int list_index = -1;
    if (e.name == "face") {
      for (std::size_t k = 0; k < e.props.size() && list_index < 0; ++k)
        if (e.props[k].list && (e.props[k].name == "vertex_indices" || e.props[k].name == "vertex_index"))
          list_index = int(k);
    }
    if (list_index >= 0) read_faces(in, e, list_index, vertex->count, out);
    else skip_element(in, e);
  }
  if (!in.at_end())
    fail(*in.where.name, fmt::format("PLY data continues after the last element ({} bytes left; header counts too small?)",
                                     in.remaining()));
}

// Reads a whole file with one fread (no iostream copy).
std::string slurp(const std::filesystem::path& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    std::error_code ec;
    throw MissingInput(path, std::filesystem::exists(path, ec) ? "cannot open for reading" : "no such file");
  }
  std::string bytes;
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec && size > 0) {
    bytes.resize(size);
    const std::size_t got = std::fread(bytes.data(), 1, size, f);
    bytes.resize(got);
  }
  char buf[65536];  // files that grew, or report no size (pipes)
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) bytes.append(buf, n);
  const bool err = std::ferror(f) != 0;
  std::fclose(f);
  if (err) throw MissingInput(path, "read error");
  return bytes;
}

template <typename T>
void put_le(std::string& buf, T v) {
  using U = std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>;
  U u = std::bit_cast<U>(v);
  if constexpr (std::endian::native == std::endian::big) u = bswap(u);
  char b[sizeof(U)];
  std::memcpy(b, &u, sizeof(U));
  buf.append(b, sizeof(U));
}

// The reader proper, on a view of the bytes; `local` selects the float-local vertex form.
PlyData read_ply_view(std::string_view bytes, const std::string& name, LocalOut* local) {
  const Header h = parse_header(bytes, name);
  PlyData out;
  out.format = h.format_name;
  const char* body = bytes.data() + h.body_offset;
  const char* end = bytes.data() + bytes.size();
  Where where{&name, nullptr, 0};
  const auto* ubody = reinterpret_cast<const unsigned char*>(body);
  const auto* uend = reinterpret_cast<const unsigned char*>(end);
  constexpr bool little = std::endian::native == std::endian::little;
  if (h.format == Format::ascii) {
    AsciiIn in{body, end, where};
    read_body(in, h, out, local);
  } else if ((h.format == Format::binary_le) == little) {
    BinaryIn<false> in{ubody, uend, where};
    read_body(in, h, out, local);
  } else {
    BinaryIn<true> in{ubody, uend, where};
    read_body(in, h, out, local);
  }
  return out;
}

}  // namespace

PlyData read_ply_bytes(const std::string& bytes, const std::string& name) {
  return read_ply_view(bytes, name, nullptr);
}

PlyLocalData read_ply_local_bytes(std::string_view bytes, const std::string& name) {
  PlyLocalData r;
  LocalOut local;
  local.local = &r.local;
  local.origin = &r.origin;
  r.data = read_ply_view(bytes, name, &local);
  r.finite = local.finite;
  if (local.finite > 0) {
    r.bbox_min = local.lo;
    r.bbox_max = local.hi;
  }
  return r;
}

PlyData read_ply(const std::filesystem::path& path) { return read_ply_bytes(slurp(path), path.string()); }

void write_ply(const std::filesystem::path& path, const std::vector<Eigen::Vector3d>& positions,
               const std::vector<Eigen::Vector3f>& normals, const std::vector<std::array<std::uint32_t, 3>>& faces,
               const PlyWriteSettings& settings) {
  if (!normals.empty() && normals.size() != positions.size())
    throw UsageError(fmt::format("{}: {} normals given for {} positions", path.string(), normals.size(),
                                 positions.size()));
  for (const auto& f : faces)
    for (std::uint32_t v : f)
      if (v >= positions.size())
        throw UsageError(fmt::format("{}: face index {} out of range ({} vertices)", path.string(), v,
                                     positions.size()));
  std::string header = "ply\nformat binary_little_endian 1.0\n";
  if (!settings.comment.empty()) {
    std::string c = settings.comment;
    for (char& ch : c)
      if (ch == '\n' || ch == '\r') ch = ' ';
    header += "comment " + c + "\n";
  }
  const char* pt = settings.double_positions ? "double" : "float";
  header += fmt::format("element vertex {}\nproperty {} x\nproperty {} y\nproperty {} z\n", positions.size(), pt, pt, pt);
  if (!normals.empty()) header += "property float nx\nproperty float ny\nproperty float nz\n";
  if (!faces.empty()) header += fmt::format("element face {}\nproperty list uchar uint vertex_indices\n", faces.size());
  header += "end_header\n";
  write_file_atomic(path, [&](std::ostream& out) {
    out.write(header.data(), std::streamsize(header.size()));
    std::string buf;
    constexpr std::size_t chunk = 1 << 20;
    buf.reserve(chunk + 64);
    auto flush = [&](bool force) {
      if (buf.size() >= chunk || (force && !buf.empty())) {
        out.write(buf.data(), std::streamsize(buf.size()));
        buf.clear();
      }
    };
    for (std::size_t i = 0; i < positions.size(); ++i) {
      const auto& p = positions[i];
      if (settings.double_positions) {
        put_le(buf, p.x());
        put_le(buf, p.y());
        put_le(buf, p.z());
      } else {
        put_le(buf, float(p.x()));
        put_le(buf, float(p.y()));
        put_le(buf, float(p.z()));
      }
      if (!normals.empty()) {
        put_le(buf, normals[i].x());
        put_le(buf, normals[i].y());
        put_le(buf, normals[i].z());
      }
      flush(false);
    }
    for (const auto& f : faces) {
      buf.push_back(char(3));
      for (std::uint32_t v : f) put_le(buf, v);
      flush(false);
    }
    flush(true);
  });
}

}  // namespace jishou
