// The run-wide deliverables, written after the buildings (internal to run_buildings):
// OUT/report.html (a table of the buildings with links, the RMS distribution, the throughput)
// and OUT/roof.city.json (every building's CityJSON merged into one document).
#pragma once
#include <filesystem>
#include <span>

#include <nlohmann/json.hpp>

#include "scheduler/export_settings.hpp"

namespace jishou {

// Merges CityJSON 2.0 documents (each with its own transform) into one with the first one's
// transform; vertices re-encoded in double, indices and template indices shifted. DataError when
// the documents' reference systems differ or an id repeats.
nlohmann::ordered_json merge_cityjson(std::span<const nlohmann::ordered_json> documents, const std::string& title);

// Writes the run's report and merged CityJSON from the summary and the buildings' files in `out`; the
// CityJSON is streamed through spill files in `out`, one building's document in memory at a time.
void write_run_exports(const std::filesystem::path& out, const nlohmann::ordered_json& summary, const ExportSettings& s);

}  // namespace jishou
