#include "scheduler/export_viewer.hpp"

#include <cstdlib>

#include "library/error.hpp"
#include "library/atomic_file.hpp"
#include "scheduler/export_report.hpp"

#ifndef JISHOU_WEB_DIR
#define JISHOU_WEB_DIR "web"
#endif

namespace jishou {
namespace fs = std::filesystem;

namespace {

constexpr std::string_view kTitle = "{{TITLE}}", kBundle = "{{BUNDLE}}", kGlb = "{{GLB_BASE64}}";

std::string read_asset(const fs::path& file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec) || fs::file_size(file, ec) == 0)
    throw MissingInput(file, "the web viewer's asset is missing (scripts/setup.sh builds it with npm; or set JISHOU_WEB_DIR, "
                             "or run with --no-viewer)");
  return read_file(file);
}

// The one occurrence of `key` in `a` or `b` replaced by `value` (DataError naming the template otherwise).
void fill(std::string& a, std::string& b, std::string_view key, std::string_view value) {
  auto count = [&](const std::string& t) {
    int n = 0;
    for (std::size_t at = t.find(key); at != std::string::npos; at = t.find(key, at + key.size())) ++n;
    return n;
  };
  if (count(a) + count(b) != 1) throw DataError("viewer.html template", "needs exactly one " + std::string(key));
  std::string& t = count(a) ? a : b;
  t.replace(t.find(key), key.size(), value);
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& ch : out)
    if (ch >= 'A' && ch <= 'Z') ch = char(ch - 'A' + 'a');
  return out;
}

// "</script" in any letter case ends a script element in HTML: written "<\/script" it does not.
std::string script_safe(std::string_view js) {
  std::string out;
  out.reserve(js.size());
  for (std::size_t i = 0; i < js.size(); ++i) {
    if (js[i] == '<' && i + 8 <= js.size() && js[i + 1] == '/' && lower(js.substr(i + 2, 6)) == "script") {
      out += "<\\/";
      ++i;
      continue;
    }
    out.push_back(js[i]);
  }
  return out;
}

}  // namespace

fs::path viewer_assets_dir() {
  if (const char* env = std::getenv("JISHOU_WEB_DIR"); env && *env) return env;
  return JISHOU_WEB_DIR;
}

ViewerAssets load_viewer_assets(const fs::path& dir) {
  ViewerAssets a;
  a.page = read_asset(dir / "viewer.html");
  a.bundle = read_asset(dir / "dist" / "viewer.js");
  return a;
}

std::string base64(std::string_view bytes) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (unsigned char)bytes[i] << 16 | (unsigned char)bytes[i + 1] << 8 | (unsigned char)bytes[i + 2];
    for (int k = 3; k >= 0; --k) out.push_back(kAlphabet[(v >> (6 * k)) & 63]);
  }
  if (i < bytes.size()) {
    const bool two = i + 1 < bytes.size();
    const unsigned v = (unsigned char)bytes[i] << 16 | (two ? (unsigned char)bytes[i + 1] << 8 : 0u);
    out.push_back(kAlphabet[(v >> 18) & 63]);
    out.push_back(kAlphabet[(v >> 12) & 63]);
    out.push_back(two ? kAlphabet[(v >> 6) & 63] : '=');
    out.push_back('=');
  }
  return out;
}

std::string viewer_html(const ViewerAssets& assets, std::string_view glb, std::string_view title) {
  std::string page = assets.page;
  // The bundle apart first (it might hold a placeholder's text), then the GLB (base64 never does),
  // the title last (a title may).
  const std::size_t b = page.find(kBundle);
  if (b == std::string::npos) throw DataError("viewer.html template", "needs {{BUNDLE}}");
  std::string head = page.substr(0, b), tail = page.substr(b + kBundle.size());
  fill(head, tail, kGlb, base64(glb));
  fill(head, tail, kTitle, html_escape(title));
  std::string out;
  out.reserve(head.size() + assets.bundle.size() + tail.size() + 64);
  out += head;
  out += script_safe(assets.bundle);
  out += tail;
  return out;
}

}  // namespace jishou
