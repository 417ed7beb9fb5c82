#include "engine/acceptance.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>

namespace jishou {

const char* to_string(FitStatus s) {
  switch (s) {
    case FitStatus::accepted: return "accepted";
    case FitStatus::ambiguous: return "ambiguous";
    case FitStatus::rejected: return "rejected";
    case FitStatus::degenerate: return "degenerate";
    case FitStatus::failed: return "failed";
  }
  return "failed";
}

Verdict accept_fit(const FitQuality& q, const AcceptanceSettings& s) {
  if (!std::isfinite(q.rms_m)) return {FitStatus::failed, "fit produced a non-finite RMS"};
  if (double(q.inliers) < s.min_inliers)
    return {FitStatus::rejected, fmt::format("only {} scan points support the fit (need {})", q.inliers, s.min_inliers)};
  if (q.rms_m > s.tolerance_m)
    return {FitStatus::rejected, fmt::format("RMS {:.4f} m exceeds the LoD tolerance {:.4f} m", q.rms_m, s.tolerance_m)};
  if (q.coverage < s.min_coverage)
    return {FitStatus::rejected,
            fmt::format("scan supports only {:.0f}% of the template (need {:.0f}%)", 100 * q.coverage, 100 * s.min_coverage)};
  const double residual_limit = std::max(s.max_residual_of_noise * q.scan_noise_m, s.residual_floor_of_tolerance * s.tolerance_m);
  if (q.residual_m > residual_limit)
    return {FitStatus::rejected,
            fmt::format("the scan lies {:.1f} mm from the template in the median, over {:.1f} mm ({:.1f}× the scan's noise "
                        "{:.1f} mm): it is not on the fit",
                        1000 * q.residual_m, 1000 * residual_limit, s.max_residual_of_noise, 1000 * q.scan_noise_m)};
  if (q.scale_at_bound && s.scale_bound_rejects) return {FitStatus::rejected, "the per-axis scale is pinned at its bound"};
  if (q.runner_up > s.max_runner_up)
    return {FitStatus::ambiguous, fmt::format("a pose turned {:.0f}° and {:.0f} mm from the fit fits nearly as well (the fit's "
                                                          "penalty is {:.0f}% of its; a unique fit: at most {:.0f}%)",
                                              q.runner_up_turn_deg, 1000 * q.runner_up_apart_m, 100 * q.runner_up,
                                              100 * s.max_runner_up)};
  return {FitStatus::accepted, fmt::format("RMS {:.4f} m within {:.4f} m, coverage {:.0f}%", q.rms_m, s.tolerance_m,
                                           100 * q.coverage)};
}

}  // namespace jishou
