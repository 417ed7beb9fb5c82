// The Stanford bunny's real range scans (shared/data/stanford-bunny-range-scans) as registration
// cases: the reference reconstruction fitted into each scan, the scan moved by a known similarity
// (isotropic scale 0.8–1.25, then also per-axis ±12 % along the model's axes). Tolerance 2 % of the
// bunny's size. Deterministic (one fixed random stream).
#pragma once
#include <filesystem>
#include <vector>

#include "engine/bench_case.hpp"

namespace jishou {

struct RangeScanCase {
  BenchCase c;             // name "<scan>-iso" or "<scan>-aniso"; truth template → moved scan
  bool anisotropic = false;
  double scale = 1;        // the common scale of the known similarity
};

// Two cases per scan listed in gt_poses.txt; throws MissingInput/DataError naming the file.
std::vector<RangeScanCase> bunny_range_cases(const std::filesystem::path& dir);

}  // namespace jishou
