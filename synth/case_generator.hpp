// Generated registration cases in the format of shared/bench/FORMAT.md: a template placed on a
// roof ridge (optional clutter: ridge + corrugated roof planes), surveyed by Embree from 3–6
// viewpoints with occlusion, noise, outliers, a random similarity and an optional survey offset.
// For tuning and tests on cases other than the public ones. Deterministic for a seed.
#pragma once
#include <cstdint>
#include <filesystem>
#include <string>

#include "engine/bench_case.hpp"
#include "library/mesh.hpp"

namespace jishou {

struct CaseSpec {
  std::string name = "case";
  std::uint64_t seed = 1;
  double size_m = 0.3;            // template's largest extent after normalising (nominal size)
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();  // the template's up axis
  std::size_t points = 10000;     // points in the scan (component + clutter + outliers)
  double noise_sigma_m = 0.003;   // Gaussian noise per coordinate
  double outlier_ratio = 0.0;     // uniform outliers in the bounding box, fraction of points
  bool clutter = false;           // ridge and roof in the crop
  bool partial = false;           // viewpoints within a 120–200° arc instead of all around
  bool anisotropic = false;       // per-axis scale within ±12 % of the common scale
  double aniso_min_spread = 0;    // with anisotropic: the largest per-axis scale over the smallest at least 1 + this
  bool offset = false;            // survey offset ≈ (+500000, +4400000, +50) m
  bool one_sided = false;         // one or two stations within 40° on one side (a range scan), not 3–6 around
  double tolerance_m = 0.02;
};

// Builds the case in memory: templ is `mesh` normalised to spec.size_m, truth set.
BenchCase generate_case(const Mesh& mesh, const CaseSpec& spec);

// Writes a case folder (template.ply, scan.ply, case.json) atomically, file by file.
void write_bench_case(const BenchCase& c, const CaseSpec& spec, const std::filesystem::path& dir);

}  // namespace jishou
