#include "engine/acceptance.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>

namespace jishou {

const char* to_string(FitStatus s) {
  switch (s) {
    case FitStatus::accepted: return "accepted";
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
  if (q.scale_at_bound && s.scale_bound_rejects) return {FitStatus::rejected, "the per-axis scale is pinned at its bound"};
  return {FitStatus::accepted, fmt::format("RMS {:.4f} m within {:.4f} m, coverage {:.0f}%", q.rms_m, s.tolerance_m,
                                           100 * q.coverage)};
}

}  // namespace jishou
