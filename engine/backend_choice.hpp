// Backend choice for the data-parallel registration stages (engine/backend.hpp's interface):
// `cpu` = the engine's oneTBB functions, `opencl` = kernels/cl on the device chosen by
// JISHOU_OPENCL_DEVICE, `auto` = per stage by the measured crossover sizes below.
#pragma once
#include <cstddef>
#include <memory>
#include <string_view>

#include "engine/backend.hpp"

namespace jishou {

// "cpu" | "opencl" | "auto"; anything else throws UsageError naming the value.
BackendKind parse_backend(std::string_view text);
const char* backend_name(BackendKind kind);

// Problem sizes from which `auto` runs a stage on OpenCL (measured with perf/kernels_bench; the
// defaults are PoCL on 2 CPU cores, see backend.cpp). OpenCL scoring uses the distance field
// (error ≤ δ/2 per distance), so `auto` changes scores only within that bound.
struct AutoThresholds {
  std::size_t fpfh_points;        // points of compute_fpfh
  std::size_t match_pairs;        // queries × targets of match_features
  std::size_t score_lookups;      // score points × expected poses of a scorer
};
AutoThresholds default_auto_thresholds();

// OpenCL scoring's distance-field error bound e as a fraction of the Huber δ: per point the
// penalty moves by at most δ·e = δ²/2 (Huber has slope ≤ δ, the cap is 1-Lipschitz). Scores only
// rank SAC-IA's hypotheses (refined poses are re-scored exactly); δ/4 cost 8× the field nodes
// (the field build was most of the OpenCL bench time) for the same fits.
inline constexpr double kScoreFieldErrorOfDelta = 0.5;

// The oneTBB path (always available). Its scorer is exact (KdTree nearest distances).
std::unique_ptr<ComputeBackend> make_cpu_backend();
// `opencl` and `auto` fall back to the CPU path, with one log_warn per process, when there is no
// OpenCL device; a kernel that fails to build throws cl::KernelBuildError.
std::unique_ptr<ComputeBackend> make_backend(BackendKind kind);
// The same with `auto` crossing over at `thresholds` (e.g. re-measured on a GPU node).
std::unique_ptr<ComputeBackend> make_backend(BackendKind kind, const AutoThresholds& thresholds);

// Expected poses a scorer will see (for `auto`): ~1 % of SAC-IA's draws, at least min_hypotheses.
std::size_t expected_poses(const SacIaSettings& settings);

}  // namespace jishou
