#include "detection/darknet_cfg.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <set>

#include "library/atomic_file.hpp"
#include "library/error.hpp"
#include "library/text_scan.hpp"

namespace jishou {
namespace fs = std::filesystem;

namespace {

// Bounds that keep every product of the walk inside 64 bits (real cfgs stay far below them).
constexpr std::int64_t kMaxValue = 1'000'000;   // filters, channels, grid sizes
constexpr std::int64_t kMaxKernel = 1'000;      // size, stride
constexpr std::uint64_t kMaxWeights = 1ull << 40;

// The section types OpenCV 4.6's Darknet reader builds (net first); anything else is an error.
const std::set<std::string, std::less<>> kKnownSections = {
    "net",    "convolutional", "maxpool", "avgpool", "route",   "shortcut",
    "upsample", "yolo",        "region",  "reorg",   "dropout", "softmax"};
const std::set<std::string, std::less<>> kActivations = {"linear", "leaky", "swish", "mish", "logistic"};

[[noreturn]] void fail(const std::string& source, int line, const std::string& problem) {
  throw DataError(fmt::format("{}:{}: {}", source, line, problem));
}

// A line without any whitespace or control character (Darknet and OpenCV strip them all).
std::string squeeze(std::string_view line) {
  std::string out;
  for (char c : line)
    if (static_cast<unsigned char>(c) > ' ') out += c;
  return out;
}

// Typed access to one section's options, with the file and line in every error.
class Options {
 public:
  Options(const CfgSection& s, const std::string& source) : s_(s), source_(source) {}

  const CfgOption* find(std::string_view key) const {
    for (const auto& o : s_.options)
      if (o.key == key) return &o;
    return nullptr;
  }
  bool has(std::string_view key) const { return find(key) != nullptr; }

  std::int64_t integer(std::string_view key, std::int64_t fallback, std::int64_t lo, std::int64_t hi) const {
    const CfgOption* o = find(key);
    if (!o) return fallback;
    const std::int64_t v = parse_int(*o, o->value);
    if (v < lo || v > hi) fail(source_, o->line, fmt::format("'{}' must be in [{}, {}] (got {})", key, lo, hi, v));
    return v;
  }
  std::int64_t required_integer(std::string_view key, std::int64_t lo, std::int64_t hi) const {
    if (!has(key)) missing(key);
    return integer(key, 0, lo, hi);
  }
  double number(std::string_view key, double fallback) const {
    const CfgOption* o = find(key);
    if (!o) return fallback;
    const auto v = text::parse_number(o->value);
    if (!v || !std::isfinite(*v))
      fail(source_, o->line, fmt::format("'{}' must be a number (got '{}')", key, text::printable(o->value)));
    return *v;
  }
  std::vector<std::int64_t> integers(std::string_view key) const {
    const CfgOption* o = find(key);
    if (!o) missing(key);
    std::vector<std::int64_t> out;
    for (const std::string& part : split(*o)) out.push_back(parse_int(*o, part));
    return out;
  }
  std::vector<double> numbers(std::string_view key) const {
    const CfgOption* o = find(key);
    if (!o) missing(key);
    std::vector<double> out;
    for (const std::string& part : split(*o)) {
      const auto v = text::parse_number(part);
      if (!v || !std::isfinite(*v))
        fail(source_, o->line, fmt::format("'{}' must be a comma-separated list of numbers (got '{}')", key,
                                           text::printable(o->value)));
      out.push_back(*v);
    }
    return out;
  }
  std::string text_value(std::string_view key, std::string fallback) const {
    const CfgOption* o = find(key);
    return o ? o->value : fallback;
  }
  [[noreturn]] void missing(std::string_view key) const {
    fail(source_, s_.line, fmt::format("[{}] needs '{}'", s_.type, key));
  }
  [[noreturn]] void bad(std::string_view key, const std::string& problem) const {
    const CfgOption* o = find(key);
    fail(source_, o ? o->line : s_.line, problem);
  }
  int line() const { return s_.line; }

 private:
  std::int64_t parse_int(const CfgOption& o, std::string_view word) const {
    std::int64_t v = 0;
    const char* end = word.data() + word.size();
    const auto r = std::from_chars(word.data(), end, v);
    if (word.empty() || r.ptr != end || r.ec != std::errc())
      fail(source_, o.line, fmt::format("'{}' must be an integer (got '{}')", o.key, text::printable(o.value)));
    return v;
  }
  std::vector<std::string> split(const CfgOption& o) const {
    std::vector<std::string> parts;
    std::size_t start = 0;
    while (true) {
      const std::size_t comma = o.value.find(',', start);
      parts.push_back(o.value.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    // Darknet cfgs sometimes end a list with a comma ("anchors = 10,14, 23,27,").
    if (parts.size() > 1 && parts.back().empty()) parts.pop_back();
    return parts;
  }

  const CfgSection& s_;
  const std::string& source_;
};

// Calls f(line number from 1, line without its '\n', whether a '\n' ended it) for each line.
template <typename F>
void for_each_line(std::string_view text, F&& f) {
  int line_no = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const bool ended = nl != std::string_view::npos;
    f(++line_no, text.substr(pos, ended ? nl - pos : std::string_view::npos), ended);
    pos = ended ? nl + 1 : text.size();
  }
}

std::vector<CfgSection> parse_sections(std::string_view text, const std::string& source) {
  std::vector<CfgSection> sections;
  int last_line = 0;
  for_each_line(text, [&](int line_no, std::string_view raw, bool) {
    last_line = line_no;
    const std::string line = squeeze(raw);
    if (line.empty() || line[0] == '#' || line[0] == ';') return;
    if (line[0] == '[') {
      if (line.back() != ']' || line.size() < 3)
        fail(source, line_no, fmt::format("malformed section header '{}' (expected [name])", text::printable(line)));
      CfgSection s;
      s.type = line.substr(1, line.size() - 2);
      s.line = line_no;
      if (!kKnownSections.count(s.type))
        fail(source, line_no,
             fmt::format("unknown section [{}] (OpenCV 4.6 reads [net] [convolutional] [maxpool] [avgpool] [route] "
                         "[shortcut] [upsample] [yolo] [region] [reorg] [dropout] [softmax])",
                         text::printable(s.type)));
      if (s.type == "net" && !sections.empty())
        fail(source, line_no, fmt::format("a second [net] (the first is on line {})", sections.front().line));
      if (s.type != "net" && sections.empty())
        fail(source, line_no, fmt::format("missing [net]: the first section is [{}]", s.type));
      sections.push_back(std::move(s));
      return;
    }
    const std::size_t eq = line.find('=');
    if (eq == std::string::npos)
      fail(source, line_no, fmt::format("expected key=value or [section], got '{}'", text::printable(line)));
    if (sections.empty()) fail(source, line_no, "missing [net]: an option before any section");
    CfgOption o{line.substr(0, eq), line.substr(eq + 1), line_no};
    if (o.key.empty()) fail(source, line_no, "an option without a key");
    if (o.value.empty()) fail(source, line_no, fmt::format("'{}' has no value", o.key));
    for (const auto& prev : sections.back().options)
      if (prev.key == o.key)
        fail(source, line_no, fmt::format("'{}' is repeated in [{}] (first on line {})", o.key, sections.back().type,
                                          prev.line));
    sections.back().options.push_back(std::move(o));
  });
  if (sections.empty()) fail(source, std::max(last_line, 1), "missing [net]: the file has no sections");
  return sections;
}

// Index of a layer named by a route or shortcut: absolute when ≥ 0, else relative to `current`.
int resolve_layer(const Options& opts, std::string_view key, std::int64_t ref, int current, const std::string& source) {
  const std::int64_t target = ref >= 0 ? ref : current + ref;
  if (target < 0 || target >= current) {
    const CfgOption* o = opts.find(key);
    fail(source, o ? o->line : opts.line(),
         fmt::format("'{}' names layer {} ({}): no such layer before this one (layer {})", key, ref,
                     ref >= 0 ? "absolute" : fmt::format("{} from here", target), current));
  }
  return int(target);
}

void check_size(const std::string& source, int line, const char* what, std::int64_t c, std::int64_t h, std::int64_t w) {
  if (h < 1 || w < 1) fail(source, line, fmt::format("{} leaves no output ({}×{} grid)", what, h, w));
  if (c > kMaxValue || h > kMaxValue || w > kMaxValue)
    fail(source, line, fmt::format("{} gives an output of {}×{}×{}, beyond {}", what, c, h, w, kMaxValue));
}

// Walks the layers at cfg.width × cfg.height: shapes, weights, heads.
void walk(DarknetCfg& cfg) {
  const std::string& src = cfg.source;
  cfg.layers.clear();
  cfg.heads.clear();
  cfg.weight_count = 0;
  cfg.classes = 0;
  std::int64_t c = cfg.channels, h = cfg.height, w = cfg.width;
  for (std::size_t si = 1; si < cfg.sections.size(); ++si) {
    const CfgSection& s = cfg.sections[si];
    const Options opts(s, src);
    const int index = int(si) - 1;
    DarknetLayer layer;
    layer.type = s.type;
    layer.line = s.line;
    layer.in_channels = int(c);
    const std::string what = fmt::format("[{}] (layer {})", s.type, index);
    if (s.type == "convolutional") {
      const std::int64_t size = opts.required_integer("size", 1, kMaxKernel);
      const std::int64_t filters = opts.required_integer("filters", 1, kMaxValue);
      const std::int64_t stride = opts.integer("stride", 1, 1, kMaxKernel);
      const std::int64_t pad = opts.integer("pad", 0, 0, 1);
      const std::int64_t padding = pad ? size / 2 : opts.integer("padding", 0, 0, kMaxKernel);
      const std::int64_t groups = opts.integer("groups", 1, 1, kMaxValue);
      const std::int64_t bn = opts.integer("batch_normalize", 0, 0, 1);
      if (opts.integer("flipped", 0, 0, 1) != 0) opts.bad("flipped", "flipped weights are not supported by OpenCV 4.6");
      if (c % groups != 0)
        opts.bad("groups", fmt::format("{} input channels do not split into {} groups", c, groups));
      layer.batch_normalize = bn != 0;
      layer.weights = std::uint64_t(filters) * (bn ? 4 : 1) +
                      std::uint64_t(filters) * std::uint64_t(c / groups) * std::uint64_t(size * size);
      c = filters;
      h = (h + 2 * padding - size) / stride + 1;
      w = (w + 2 * padding - size) / stride + 1;
    } else if (s.type == "maxpool") {
      const std::int64_t size = opts.integer("size", 2, 1, kMaxKernel);
      const std::int64_t stride = opts.integer("stride", 2, 1, kMaxKernel);
      const std::int64_t padding = opts.integer("padding", size - 1, 0, kMaxKernel);
      h = (h - size + padding) / stride + 1;
      w = (w - size + padding) / stride + 1;
    } else if (s.type == "avgpool") {
      h = w = 1;
    } else if (s.type == "route") {
      const auto refs = opts.integers("layers");
      std::int64_t sum = 0, rh = -1, rw = -1;
      for (const std::int64_t ref : refs) {
        const DarknetLayer& from = cfg.layers[std::size_t(resolve_layer(opts, "layers", ref, index, src))];
        if (rh >= 0 && (from.height != rh || from.width != rw))
          opts.bad("layers", fmt::format("route joins a {}×{} grid and a {}×{} grid (layer {})", rh, rw, from.height,
                                         from.width, ref));
        rh = from.height;
        rw = from.width;
        sum += from.channels;
      }
      c = sum;
      h = rh;
      w = rw;
    } else if (s.type == "shortcut") {
      const auto from_ref = opts.integers("from");
      if (from_ref.size() != 1) opts.bad("from", "'from' must name one layer");
      const DarknetLayer& from = cfg.layers[std::size_t(resolve_layer(opts, "from", from_ref[0], index, src))];
      if (opts.number("beta", 0) != 0) opts.bad("beta", "a non-zero beta is not supported by OpenCV 4.6");
      if (from.height != h || from.width != w)
        opts.bad("from", fmt::format("shortcut adds a {}×{} grid to a {}×{} grid", from.height, from.width, h, w));
    } else if (s.type == "upsample") {
      const std::int64_t stride = opts.integer("stride", 1, 1, kMaxKernel);
      h *= stride;
      w *= stride;
    } else if (s.type == "reorg") {
      const std::int64_t stride = opts.integer("stride", 2, 1, kMaxKernel);
      c *= stride * stride;
      h /= stride;
      w /= stride;
    } else if (s.type == "softmax") {
      if (opts.integer("groups", 1, 1, kMaxValue) != 1) opts.bad("groups", "softmax groups other than 1 are not supported");
    } else if (s.type == "yolo" || s.type == "region") {
      YoloHead head;
      head.layer = index;
      head.region = s.type == "region";
      head.classes = int(opts.required_integer("classes", 1, kMaxValue));
      const std::int64_t num = opts.required_integer("num", 1, kMaxValue);
      const auto anchors = opts.numbers("anchors");
      if (std::int64_t(anchors.size()) != 2 * num)
        opts.bad("anchors", fmt::format("'anchors' holds {} numbers, 'num={}' needs {}", anchors.size(), num, 2 * num));
      std::vector<std::int64_t> mask;
      if (head.region) {
        for (std::int64_t a = 0; a < num; ++a) mask.push_back(a);
      } else {
        mask = opts.integers("mask");
        for (const std::int64_t m : mask)
          if (m < 0 || m >= num) opts.bad("mask", fmt::format("mask index {} is outside the {} anchors", m, num));
      }
      for (const std::int64_t m : mask)
        head.anchors.push_back({float(anchors[std::size_t(2 * m)]), float(anchors[std::size_t(2 * m + 1)])});
      const std::int64_t coords = head.region ? opts.integer("coords", 4, 4, 4) : 4;
      const std::int64_t need = std::int64_t(mask.size()) * (head.classes + coords + 1);
      if (c != need)
        fail(src, s.line,
             fmt::format("[{}] needs {}×({}+{}) = {} channels from the layer before, which gives {} (set that "
                         "layer's filters to {})",
                         s.type, mask.size(), head.classes, coords + 1, need, c, need));
      if (cfg.classes != 0 && head.classes != cfg.classes)
        opts.bad("classes", fmt::format("classes={} here but {} in the first head", head.classes, cfg.classes));
      cfg.classes = head.classes;
      head.grid_height = int(h);
      head.grid_width = int(w);
      cfg.heads.push_back(std::move(head));
    }
    // dropout: the shape is kept.
    const std::string activation = opts.text_value("activation", "linear");
    if (!kActivations.count(activation))
      opts.bad("activation", fmt::format("activation '{}' is not one OpenCV 4.6 reads (linear leaky swish mish logistic)",
                                         text::printable(activation)));
    check_size(src, s.line, what.c_str(), c, h, w);
    layer.channels = int(c);
    layer.height = int(h);
    layer.width = int(w);
    cfg.weight_count += layer.weights;
    if (cfg.weight_count > kMaxWeights) fail(src, s.line, "the network needs more than 2^40 weights");
    cfg.layers.push_back(std::move(layer));
  }
  if (cfg.layers.empty()) fail(src, cfg.sections.front().line, "the cfg has [net] but no layers");
  if (cfg.heads.empty()) fail(src, cfg.sections.front().line, "the cfg has no [yolo] or [region] head");
}

std::string group_digits(std::uint64_t v) {
  const std::string digits = std::to_string(v);
  std::string out;
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += ',';
    out += digits[i];
  }
  return out;
}

}  // namespace

DarknetCfg parse_darknet_cfg(std::string_view text, const std::string& source) {
  DarknetCfg cfg;
  cfg.source = source;
  cfg.sections = parse_sections(text, source);
  const Options net(cfg.sections.front(), source);
  cfg.width = int(net.integer("width", 416, 1, kMaxValue));
  cfg.height = int(net.integer("height", 416, 1, kMaxValue));
  cfg.channels = int(net.integer("channels", 3, 1, kMaxValue));
  walk(cfg);
  return cfg;
}

DarknetCfg read_darknet_cfg(const fs::path& file) { return parse_darknet_cfg(read_file(file), file.string()); }

DarknetCfg darknet_cfg_at_size(const DarknetCfg& cfg, int width, int height) {
  if (width < 1 || height < 1 || width > kMaxValue || height > kMaxValue)
    throw UsageError(fmt::format("input size {}×{} is out of range", width, height));
  DarknetCfg out = cfg;
  out.width = width;
  out.height = height;
  out.source = fmt::format("{} (at {}×{})", cfg.source, width, height);
  walk(out);
  out.source = cfg.source;
  return out;
}

std::string retarget_darknet_cfg(std::string_view text, const std::string& source, int classes) {
  if (classes < 1 || classes > kMaxValue) throw UsageError(fmt::format("retarget to {} classes: out of range", classes));
  const DarknetCfg cfg = parse_darknet_cfg(text, source);
  std::map<int, std::string> replace;  // line → new text
  for (const YoloHead& head : cfg.heads) {
    const CfgSection& hs = cfg.sections[std::size_t(head.layer) + 1];
    const CfgSection& conv = cfg.sections[std::size_t(head.layer)];
    const Options hopts(hs, source), copts(conv, source);
    if (conv.type != "convolutional" || !copts.has("filters"))
      fail(source, hs.line, fmt::format("[{}] does not follow a [convolutional] layer: cannot retarget it", hs.type));
    const int coords = head.region ? int(hopts.integer("coords", 4, 4, 4)) : 4;
    replace[hopts.find("classes")->line] = fmt::format("classes={}", classes);
    replace[copts.find("filters")->line] = fmt::format("filters={}", int(head.anchors.size()) * (classes + coords + 1));
  }
  std::string out;
  for_each_line(text, [&](int line_no, std::string_view line, bool ended) {
    const auto it = replace.find(line_no);
    out += it != replace.end() ? std::string_view(it->second) : line;
    if (ended) out += '\n';
  });
  return out;
}

std::uintmax_t check_not_pointer_file(const fs::path& file) {
  std::error_code ec;
  if (!fs::exists(file, ec)) throw MissingInput(file, "no such file");
  if (fs::is_directory(file, ec)) throw DataError(file, "is a folder, not a model file");
  const std::uintmax_t size = fs::file_size(file, ec);
  if (ec) throw MissingInput(file, "cannot read its size: " + ec.message());
  std::ifstream in(file, std::ios::binary);
  if (!in) throw MissingInput(file, "cannot open for reading");
  std::string head(std::size_t(std::min<std::uintmax_t>(size, 512)), '\0');
  in.read(head.data(), std::streamsize(head.size()));
  if (std::size_t(in.gcount()) != head.size()) throw DataError(file, "cannot read its first bytes");
  if (head.rfind("version https://git-lfs", 0) == 0) {
    std::string target;
    if (const auto p = head.find("\nsize "); p != std::string::npos)
      target = " to a " + head.substr(p + 6, head.find('\n', p + 6) - (p + 6)) + "-byte object";
    throw DataError(file, fmt::format("is a Git LFS pointer ({} bytes{}), not the model file: fetch the object "
                                      "(git lfs pull) or point at the real file",
                                      size, target));
  }
  if (size < 1024 && head.find("/annex/objects/") != std::string::npos)
    throw DataError(file, fmt::format("is a git-annex pointer ({} bytes), not the model file: run git annex get", size));
  return size;
}

DarknetHeader check_darknet_weights(const DarknetCfg& cfg, const fs::path& weights) {
  const std::uintmax_t size = check_not_pointer_file(weights);
  std::ifstream in(weights, std::ios::binary);
  std::string head(std::size_t(std::min<std::uintmax_t>(size, 20)), '\0');
  in.read(head.data(), std::streamsize(head.size()));
  if (!in || std::size_t(in.gcount()) != head.size()) throw DataError(weights, "cannot read its header");

  DarknetHeader h;
  if (size < 16)
    throw DataError(weights, fmt::format("{} bytes: too short for a Darknet weights header (16 or 20 bytes)", size));
  auto i32 = [&](std::size_t at) {
    std::int32_t v;
    std::memcpy(&v, head.data() + at, 4);
    return v;
  };
  h.major = i32(0);
  h.minor = i32(4);
  h.revision = i32(8);
  if (h.major < 0 || h.minor < 0 || h.major > 1000 || h.minor > 1000)
    throw DataError(weights, fmt::format("not a Darknet weights header (version {}.{}; OpenCV 4.6 reads neither "
                                         "transposed nor foreign files)",
                                         h.major, h.minor));
  h.bytes = (std::int64_t(h.major) * 10 + h.minor) >= 2 ? 20 : 16;
  if (size < std::uintmax_t(h.bytes))
    throw DataError(weights, fmt::format("{} bytes: too short for the {}-byte header of version {}.{}", size, h.bytes,
                                         h.major, h.minor));
  if (h.bytes == 20) {
    std::memcpy(&h.seen, head.data() + 12, 8);
  } else {
    h.seen = std::uint64_t(std::uint32_t(i32(12)));
  }
  const std::uint64_t expected = std::uint64_t(h.bytes) + 4 * cfg.weight_count;
  if (size != expected) {
    const bool shorter = size < expected;
    const std::uint64_t diff = shorter ? expected - size : size - expected;
    const std::string floats = diff % 4 == 0 ? fmt::format("{} float{}", group_digits(diff / 4), diff == 4 ? "" : "s")
                                             : "not a whole number of floats";
    throw DataError(weights, fmt::format("expected {} bytes ({}-byte header + {} floats for {}), the file has {} bytes: "
                                         "{} bytes ({}) {}",
                                         expected, h.bytes, group_digits(cfg.weight_count), cfg.source, size, diff,
                                         floats, shorter ? "short (truncated?)" : "too many (weights of another cfg?)"));
  }
  return h;
}

}  // namespace jishou
