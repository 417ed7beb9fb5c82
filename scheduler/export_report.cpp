#include "scheduler/export_report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>

namespace jishou {
namespace {

constexpr double kRmsHistogramMaxMm = 30;  // the RMS plot's last bin holds everything above
constexpr double kRmsBinMm = 1;
constexpr double kLodToleranceMm = 20;     // LoD 300 (drawn on the RMS plot)
constexpr std::size_t kCodeLength = 9, kCodeLetters = 7;  // DHRDEWS01

const char* kStyle = R"(<style>
body{font-family:system-ui,"Noto Sans CJK SC","Noto Sans",sans-serif;margin:1.5em auto;max-width:1200px;color:#222;padding:0 1em}
h1{font-size:1.5em;margin-bottom:.2em}h2{font-size:1.15em;margin-top:1.6em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;font-size:.86em;width:100%}th,td{border:1px solid #ddd;padding:3px 6px;text-align:left;vertical-align:top}
th{background:#f2f2f2;position:sticky;top:0}td.n{text-align:right;font-variant-numeric:tabular-nums}
.placed{color:#17802a;font-weight:600}.rejected{color:#c0281c;font-weight:600}.skipped{color:#8a6d00;font-weight:600}
td.pics{white-space:nowrap}.ok{color:#17802a}.bad{color:#c0281c}.muted{color:#666}img.v{width:110px;height:110px;border:1px solid #ccc;margin-right:2px}
.cards{display:flex;gap:1em;flex-wrap:wrap}.card{border:1px solid #ddd;border-radius:6px;padding:.5em 1em;min-width:8em}
.card b{font-size:1.5em;display:block}figure{margin:0}
</style>)";

std::string num(const nlohmann::json& v, const char* f, double factor = 1) {
  return v.is_number() ? fmt::format(fmt::runtime(f), v.get<double>() * factor) : std::string("–");
}

// j[key] when it is there, else an empty array or object (never a temporary to iterate over).
const nlohmann::ordered_json& field(const nlohmann::ordered_json& j, const char* key, bool object = false) {
  static const nlohmann::ordered_json empty_array = nlohmann::ordered_json::array(), empty_object = nlohmann::ordered_json::object();
  const auto it = j.find(key);
  return it != j.end() ? *it : object ? empty_object : empty_array;
}

std::string page(const std::string& title, const std::string& body) {
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + html_escape(title) + "</title>" +
         kStyle + "</head><body>\n" + body + "</body></html>\n";
}

std::string counts_cards(int placed, int rejected, int skipped) {
  return fmt::format("<div class=\"cards\"><div class=\"card\"><b class=\"placed\">{}</b>placed</div>"
                     "<div class=\"card\"><b class=\"rejected\">{}</b>rejected</div>"
                     "<div class=\"card\"><b class=\"skipped\">{}</b>skipped</div></div>\n", placed, rejected, skipped);
}

// The first clause of a reason (up to its first ';'): the group it is counted in.
std::string reason_head(const std::string& reason) { return reason.substr(0, reason.find(';')); }

// The reasons of the non-placed components, grouped (reason_group of their first clause), largest
// group first, each with one whole reason as its example.
std::string reasons_section(const ExportBuilding& b) {
  std::map<std::string, std::pair<int, std::string>> groups;  // key → (count, first example)
  for (const auto& c : b.components) {
    if (c.status == ComponentStatus::placed) continue;
    auto& g = groups[std::string(to_string(c.status)) + ": " + reason_group(reason_head(c.reason))];
    if (g.first++ == 0) g.second = c.reason;
  }
  std::vector<std::pair<std::string, std::pair<int, std::string>>> v(groups.begin(), groups.end());
  std::stable_sort(v.begin(), v.end(), [](const auto& x, const auto& y) { return x.second.first > y.second.first; });
  std::string h = "<h2>Why components were not placed</h2>\n";
  if (v.empty()) return h + "<p>Every component was placed.</p>\n";
  h += "<table><tr><th>count</th><th>reason (its first clause; numbers as #, codes as CODE)</th><th>an example</th></tr>\n";
  for (const auto& [key, g] : v)
    h += fmt::format("<tr><td class=\"n\">{}</td><td>{}</td><td class=\"muted\">{}</td></tr>\n", g.first, html_escape(key),
                     html_escape(g.second));
  return h + "</table>\n";
}

std::string rule_section(const nlohmann::ordered_json& pj) {
  std::string h = "<h2>Roof rules</h2>\n";
  const auto& sg = field(pj, "size_grade", true);
  if (sg.contains("grade") && sg["grade"].is_number())
    h += fmt::format("<p>Size grade: the large components fit at {:.3f}× their nominal size ({} members).</p>\n",
                     sg["grade"].get<double>(), sg.value("members", 0));
  else
    h += "<p>Size grade: not estimated (too few large components placed).</p>\n";
  const auto& rc = field(pj, "ridge_check", true);
  h += fmt::format("<p>Ridge rows ({}): <b class=\"{}\">{}</b></p>\n<ul>\n", html_escape(rc.value("rule", std::string())),
                   rc.value("ok", false) ? "ok" : "bad", rc.value("ok", false) ? "every row follows the rule" : "anomalies found");
  for (const auto& r : field(rc, "ridges")) {
    std::string beasts;
    for (const auto& x : r["beasts"]) beasts += (beasts.empty() ? "" : ", ") + x.get<std::string>();
    h += fmt::format("<li>{}: {} — <span class=\"{}\">{}</span></li>\n", html_escape(r.value("ridge", std::string())),
                     html_escape(beasts), r.value("ok", false) ? "ok" : "bad", r.value("ok", false) ? "ok" : "off the rule");
  }
  h += "</ul>\n";
  for (const auto& a : field(rc, "anomalies"))
    h += "<p class=\"bad\">" + html_escape(a.get<std::string>()) + "</p>\n";
  return h;
}

std::string accuracy_section(const nlohmann::ordered_json& pj) {
  if (!pj.contains("accuracy")) return {};
  const auto& a = pj["accuracy"];
  return fmt::format("<h2>Against the truth (synthetic building)</h2>\n<p>{} of {} true components placed within LoD 300 "
                     "({:.1f} %), median error {:.1f} mm; {} misplaced, {} false placements, {} missed.</p>\n",
                     a.value("placed_within_lod300", 0), a.value("truth_components", 0),
                     100 * a.value("fraction_within_lod300", 0.0), 1000 * a.value("median_error_m", 0.0), a.value("misplaced", 0),
                     a.value("false_placements", 0), a.value("missed", 0));
}

std::string component_row(const ExportBuilding& b, const ComponentOutcome& c, const ReportFiles& files) {
  const auto a = component_attributes(b, c);
  const TruthVerdict t = truth_verdict(b, c);
  std::string truth = t.verdict.empty() ? "–" : html_escape(t.verdict);
  if (std::isfinite(t.error_m)) truth = fmt::format("{:.1f} mm", 1000 * t.error_m);
  std::string pics;
  if (c.has_pose && !files.views_dir.empty())
    for (const char* view : {"front", "top"})
      pics += fmt::format("<img class=\"v\" loading=\"lazy\" alt=\"{0} {1}\" src=\"{2}/{0}_{1}.png\">", html_escape(c.detection),
                          view, html_escape(files.views_dir));
  const std::string st = to_string(c.status);
  return fmt::format("<tr id=\"{0}\"><td>{0}</td><td>{1}</td><td>{2}<br><span class=\"muted\">{3}</span></td><td class=\"{4}\">{4}</td>"
                     "<td>{5}</td><td class=\"n\">{6}</td><td class=\"n\">{7}</td><td class=\"n\">{8}</td><td class=\"n\">{9}</td><td class=\"pics\">{10}</td></tr>\n",
                     html_escape(c.detection), html_escape(c.code), html_escape(a["name_hanzi"].get<std::string>()),
                     html_escape(a["name_pinyin"].get<std::string>()), st, html_escape(c.reason), num(a["rms_m"], "{:.1f}", 1000),
                     num(a["coverage"], "{:.2f}"),
                     c.has_pose ? fmt::format("{:.3f} {:.3f} {:.3f}", c.scale.x(), c.scale.y(), c.scale.z()) : std::string("–"),
                     truth, pics);
}

std::string files_section(const ReportFiles& files) {
  if (files.outputs.empty()) return {};
  std::string h = "<p>Files: ";
  for (const auto& f : files.outputs) h += fmt::format("<a href=\"{0}\">{0}</a> ", html_escape(f));
  return h + "</p>\n";
}


// A bar chart of the placed components' RMS (1 mm bins, the last holding everything above), with
// the LoD 300 tolerance marked.
std::string rms_svg(const std::vector<ComplexBuildingRow>& rows) {
  const int bins = int(kRmsHistogramMaxMm / kRmsBinMm) + 1;
  std::vector<int> count(std::size_t(bins), 0);
  std::size_t n = 0;
  for (const auto& r : rows)
    for (double v : r.rms_m) ++count[std::size_t(std::min(bins - 1, int(1000 * v / kRmsBinMm)))], ++n;
  const int top = std::max(1, *std::max_element(count.begin(), count.end()));
  constexpr int W = 640, H = 220, L = 40, B = 30, T = 10;
  const double bw = double(W - L - 10) / bins;
  std::string s = fmt::format("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" role=\"img\" "
                              "aria-label=\"RMS of {} placed components\">", W, H, n);
  for (int i = 0; i < bins; ++i) {
    const double h = double(H - B - T) * count[std::size_t(i)] / top;
    s += fmt::format("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"#3a8f4a\"><title>{}–{} mm: {}</title></rect>",
                     L + i * bw, H - B - h, bw - 1, h, i, i + 1, count[std::size_t(i)]);
  }
  const double xl = L + kLodToleranceMm / kRmsBinMm * bw;
  s += fmt::format("<line x1=\"{0:.1f}\" x2=\"{0:.1f}\" y1=\"{1}\" y2=\"{2}\" stroke=\"#c0281c\" stroke-dasharray=\"4 3\"/>"
                   "<text x=\"{3:.1f}\" y=\"{4}\" font-size=\"11\" fill=\"#c0281c\">LoD 300 (20 mm)</text>", xl, T, H - B, xl + 4, T + 12);
  for (int mm = 0; mm <= int(kRmsHistogramMaxMm); mm += 5)
    s += fmt::format("<text x=\"{:.1f}\" y=\"{}\" font-size=\"11\" text-anchor=\"middle\">{}</text>", L + mm / kRmsBinMm * bw, H - B + 14, mm);
  s += fmt::format("<text x=\"{}\" y=\"{}\" font-size=\"11\" text-anchor=\"middle\">RMS (mm)</text>", (W + L) / 2, H - 2);
  s += fmt::format("<text x=\"4\" y=\"{}\" font-size=\"11\">{}</text><line x1=\"{}\" x2=\"{}\" y1=\"{}\" y2=\"{}\" stroke=\"#444\"/>",
                   T + 10, top, L, W - 10, H - B, H - B);
  return s + "</svg>";
}

// Components finished against the run's time (the run summary's "throughput" samples).
std::string throughput_svg(const nlohmann::ordered_json& run) {
  std::vector<std::pair<double, double>> pts;
  if (run.contains("throughput"))
    for (const auto& p : run["throughput"]) pts.push_back({p[0].get<double>(), p[1].get<double>()});
  if (pts.empty()) return "<p class=\"muted\">No component was computed in this run (all resumed).</p>";
  constexpr int W = 640, H = 220, L = 50, B = 30, T = 10;
  const double tmax = std::max(1e-9, std::max(run.value("seconds", 0.0), pts.back().first)), total = std::max(1.0, pts.back().second);
  const double sx = (W - L - 10) / tmax, sy = (H - B - T) / total;
  std::string path = fmt::format("M{} {}", L, H - B);
  for (const auto& [t, c] : pts) path += fmt::format(" L{:.1f} {:.1f}", L + t * sx, H - B - c * sy);
  std::string s = fmt::format("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" role=\"img\" "
                              "aria-label=\"components finished over time\"><path d=\"{}\" fill=\"none\" stroke=\"#1f5fa8\" stroke-width=\"2\"/>",
                              W, H, path);
  s += fmt::format("<line x1=\"{0}\" x2=\"{1}\" y1=\"{2}\" y2=\"{2}\" stroke=\"#444\"/><text x=\"{3}\" y=\"{4}\" font-size=\"11\" "
                   "text-anchor=\"middle\">run time (s), 0 – {5:.1f}; {6:.2f} components/s</text><text x=\"4\" y=\"{7}\" font-size=\"11\">{8:.0f}</text>",
                   L, W - 10, H - B, (W + L) / 2, H - 6, tmax, total / tmax, T + 10, total);
  return s + "</svg>";
}

std::string building_rows(const std::vector<ComplexBuildingRow>& rows) {
  std::string h = "<table><tr><th>building</th><th>status</th><th>components</th><th>placed</th><th>rejected</th><th>skipped</th>"
                  "<th>ridge rule</th><th>within LoD 300 (truth)</th><th>seconds</th></tr>\n";
  for (const auto& r : rows) {
    const auto& s = r.summary;
    const std::string id = s.value("building", std::string());
    const std::string link = r.has_report ? fmt::format("<a href=\"{0}/report.html\">{0}</a>", html_escape(id)) : html_escape(id);
    std::string acc = "–";
    if (s.contains("accuracy")) acc = fmt::format("{:.1f} %", 100 * s["accuracy"].value("fraction_within_lod300", 0.0));
    std::string status = html_escape(s.value("status", std::string()));
    if (s.contains("error")) status += "<br><span class=\"bad\">" + html_escape(s["error"].get<std::string>()) + "</span>";
    const bool ridge_ok = s.value("ridge_ok", false);
    h += fmt::format("<tr><td>{}</td><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td>"
                     "<td class=\"{}\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td></tr>\n",
                     link, status, s.value("components", 0), s.value("placed", 0), s.value("rejected", 0), s.value("skipped", 0),
                     ridge_ok ? "ok" : "bad", ridge_ok ? "ok" : "anomalies", acc,
                     s.contains("seconds") ? fmt::format("{:.1f}", s["seconds"].get<double>()) : std::string("resumed"));
  }
  return h + "</table>\n";
}

}  // namespace

std::string html_escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char ch : text) {
    switch (ch) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out.push_back(ch);
    }
  }
  return out;
}

std::string csv_field(std::string_view text) {
  if (text.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(text);
  std::string out = "\"";
  for (char ch : text) {
    if (ch == '"') out.push_back('"');
    out.push_back(ch);
  }
  return out + "\"";
}

namespace {
// A component code (library/codes.hpp: seven capitals, then two digits) starting at `i`.
bool code_at(std::string_view s, std::size_t i) {
  if (i + kCodeLength > s.size()) return false;
  for (std::size_t k = 0; k < kCodeLength; ++k) {
    const char ch = s[i + k];
    if (k < kCodeLetters ? !(ch >= 'A' && ch <= 'Z') : !(ch >= '0' && ch <= '9')) return false;
  }
  return i + kCodeLength == s.size() || !std::isalnum(static_cast<unsigned char>(s[i + kCodeLength]));
}
}  // namespace

std::string reason_group(std::string_view reason) {
  auto is_digit = [](char ch) { return ch >= '0' && ch <= '9'; };
  auto is_word = [&](char ch) { return is_digit(ch) || (ch >= 'A' && ch <= 'Z') || (ch >= 'a' && ch <= 'z') || ch == '_'; };
  std::string out;
  std::size_t i = 0;
  while (i < reason.size()) {
    if ((i == 0 || !is_word(reason[i - 1])) && code_at(reason, i)) {
      out += "CODE";
      i += kCodeLength;
      continue;
    }
    // A number stands alone (an id such as d12 keeps its digits).
    if (is_digit(reason[i]) && (i == 0 || !is_word(reason[i - 1]))) {
      std::size_t j = i;
      while (j < reason.size() && (is_digit(reason[j]) || ((reason[j] == '.' || reason[j] == ',') && j + 1 < reason.size() &&
                                                           is_digit(reason[j + 1]))))
        ++j;
      if (j == reason.size() || !is_word(reason[j])) {
        out.push_back('#');
        i = j;
        continue;
      }
    }
    out.push_back(reason[i++]);
  }
  return out;
}

std::string placements_csv(const ExportBuilding& b) {
  std::string out;
  const ComponentOutcome none;
  const auto head = component_attributes(b, none);
  for (const auto& [k, v] : head.items()) out += k + ",";
  out += "truth_verdict,truth_error_m,x,y,z\r\n";
  for (const auto& c : b.components) {
    const auto row = component_attributes(b, c);
    for (const auto& [k, v] : row.items()) {
      if (v.is_string()) out += csv_field(v.get<std::string>());
      else if (v.is_number_float()) out += fmt::format("{:.6g}", v.get<double>());
      else if (!v.is_null()) out += v.dump();
      out += ",";
    }
    const TruthVerdict t = truth_verdict(b, c);
    out += csv_field(t.verdict) + ",";
    if (std::isfinite(t.error_m)) out += fmt::format("{:.6g}", t.error_m);
    if (c.has_pose) out += fmt::format(",{:.3f},{:.3f},{:.3f}", c.T(0, 3), c.T(1, 3), c.T(2, 3));
    else out += ",,,";
    out += "\r\n";
  }
  return out;
}

std::string building_report_html(const ExportBuilding& b, const nlohmann::ordered_json& pj, const ReportFiles& files) {
  int placed = 0, rejected = 0, skipped = 0;
  for (const auto& c : b.components)
    (c.status == ComponentStatus::placed ? placed : c.status == ComponentStatus::rejected ? rejected : skipped)++;
  std::string h = fmt::format("<h1>{}</h1>\n<p class=\"muted\">building {} · roof type {} · grade {} · detections from {} · "
                              "survey offset ({:.0f}, {:.0f}, {:.0f}) m · reference system {}</p>\n",
                              html_escape(b.name), html_escape(b.id), b.roof_type.empty() ? "not known" : html_escape(b.roof_type),
                              b.grade >= 0 ? std::to_string(b.grade) : std::string("not known"),
                              html_escape(pj.value("detections_from", std::string("?"))), b.offset.x(), b.offset.y(), b.offset.z(),
                              b.crs.empty() ? "none given" : html_escape(b.crs));
  if (pj.contains("error")) h += "<p class=\"bad\">The building failed: " + html_escape(pj["error"].get<std::string>()) + "</p>\n";
  h += files_section(files);
  h += counts_cards(placed, rejected, skipped);
  if (std::find(files.outputs.begin(), files.outputs.end(), "preview.png") != files.outputs.end())
    h += "<figure><img src=\"preview.png\" alt=\"preview\" style=\"max-width:100%\"></figure>\n";
  h += accuracy_section(pj) + reasons_section(b) + rule_section(pj);
  h += "<h2>Components</h2>\n<p class=\"muted\">Pictures: the scan's points around the fit (dark near) with the template over "
       "it, front and top.</p>\n<table><tr><th>detection</th><th>code</th><th>name</th><th>status</th><th>reason</th>"
       "<th>RMS mm</th><th>coverage</th><th>scale x y z</th><th>truth</th><th>front · top</th></tr>\n";
  for (const auto& c : b.components) h += component_row(b, c, files);
  h += "</table>\n";
  return page(b.name + " — jishou report", h);
}

std::string complex_report_html(const nlohmann::ordered_json& run, const std::vector<ComplexBuildingRow>& rows) {
  const std::string name = run.value("name", std::string("run"));
  std::string h = fmt::format("<h1>{}</h1>\n<p class=\"muted\">{} buildings · {} components · run {} · {} threads · {:.1f} s</p>\n",
                              html_escape(name), rows.size(), run.value("components", 0), run.value("run_id", 0),
                              run.value("threads", 0), run.value("seconds", 0.0));
  h += counts_cards(run.value("placed", 0), run.value("rejected", 0), run.value("skipped", 0));
  if (run.contains("accuracy") && run["accuracy"].is_object())
    h += fmt::format("<p>Against the truth: {} of {} true components within LoD 300, {} misplaced, {} false placements.</p>\n",
                     run["accuracy"].value("placed_within_lod300", 0), run["accuracy"].value("truth_components", 0),
                     run["accuracy"].value("misplaced", 0), run["accuracy"].value("false_placements", 0));
  h += "<h2>Buildings</h2>\n" + building_rows(rows);
  h += "<h2>RMS of the placed components</h2>\n" + rms_svg(rows);
  h += "<h2>Throughput</h2>\n" + throughput_svg(run);
  return page(name + " — jishou run report", h);
}

}  // namespace jishou
