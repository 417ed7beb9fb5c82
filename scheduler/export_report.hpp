// The deliverables people read: placements.csv (one row per component, RFC 4180), the building's
// report.html (summary, reasons grouped, the roof rule check, every component with its pictures)
// and the complex's report.html (a table of buildings, the RMS distribution, throughput over
// time). Static pages, no script, no external URL: they open from the folder offline.
#pragma once
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "scheduler/export_model.hpp"

namespace jishou {

// `text` with & < > " ' as character references.
std::string html_escape(std::string_view text);
// One CSV field: quoted (quotes doubled) when it holds a comma, quote, CR or LF.
std::string csv_field(std::string_view text);
// A reason with its numbers as '#' and its component codes as CODE: the key reasons are grouped by
// ("DHRDEZS01: rms 0.031 m" ~ "DHRDEZS02: rms 0.027 m").
std::string reason_group(std::string_view reason);

// component_attributes' columns, then truth_verdict, truth_error_m, x, y, z (survey, mm).
std::string placements_csv(const ExportBuilding& b);

struct ReportFiles {
  std::vector<std::string> outputs;  // the building's other outputs (file names in its folder) to link
  std::string views_dir;             // folder (relative) of the component pictures <detection>_front.png / _top.png; "" none
};
// The building's report; `placements` is its placements.json (size grade, ridge check, accuracy).
std::string building_report_html(const ExportBuilding& b, const nlohmann::ordered_json& placements, const ReportFiles& files);

struct ComplexBuildingRow {
  nlohmann::ordered_json summary;  // the run summary's per-building entry
  std::vector<double> rms_m;       // its placed components' RMS
  bool has_report = false;         // <id>/report.html exists
};
// The complex's report from the run summary (name, counts, seconds) and its buildings' rows.
std::string complex_report_html(const nlohmann::ordered_json& run_summary, const std::vector<ComplexBuildingRow>& rows);

}  // namespace jishou
