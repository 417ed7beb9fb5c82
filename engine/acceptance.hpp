// Acceptance of a fit against the LoD tolerance (the confidence rule over detector candidates is
// detection/confidence_rule.hpp). A result always carries a status and a reason; identity is never a success.
#pragma once
#include <functional>
#include <string>
#include <vector>

namespace jishou {

enum class FitStatus { accepted, ambiguous, rejected, degenerate, failed };
const char* to_string(FitStatus s);

struct AcceptanceSettings {
  double tolerance_m = 0.02;   // LoD tolerance (LoD 300 = 0.02 m): the fit RMS must not exceed it
  double min_coverage = 0.15;  // fraction of the template surface with scan support within tolerance
  double min_inliers = 30;     // scan points supporting the fit
  bool scale_bound_rejects = true;  // a scale pinned at its bound rejects (not when the bound is known, e.g. a size grade)
  double max_runner_up = 0.9;  // a distinct pose rescored within this ratio of the fit's (runner_up above it) is ambiguous
  // The scan in the fit's box must lie on it as closely as the scan's own noise allows: a right
  // fit's median residual reads ≈ 0.8 × scan_noise_m (0.67σ over the local planes' ≈ 0.87σ); a slid,
  // stretched or turned one more. The floor (× tolerance_m) covers templates coarser than the scan.
  double max_residual_of_noise = 1.6;
  double residual_floor_of_tolerance = 0.15;
};

struct FitQuality {
  double rms_m = 0;            // RMS distance of the supporting scan points (m)
  double coverage = 0;         // template surface fraction supported by the scan
  double inlier_ratio = 0;     // supporting scan points / scan points used
  std::size_t inliers = 0;
  bool scale_at_bound = false; // a per-axis scale hit its bound (the fit leans on the bounds)
  double scan_noise_m = 0;     // the scan's own noise where the template sits: median local-plane residual (m)
  double residual_m = 0;       // median point-to-plane distance of the scan points in the fit's box to it (m)
  // Diagnostics (RegistrationSettings::diagnostics; the default when not measured):
  double explained = 1;        // fraction of the scan points in the placed template's box that lie on it
  double runner_up = 0;        // the fit's rescored penalty over the best pose placed apart from it (1: a tie; 0: none)
  double runner_up_turn_deg = 0;  // that pose's rotation from the fit (degrees)
  double runner_up_apart_m = 0;   // RMS distance between where the two put the template (m)
};

struct Verdict {
  FitStatus status = FitStatus::failed;
  std::string reason;
};

// Accepted when rms ≤ tolerance, coverage ≥ min_coverage, enough inliers, the median residual within
// its noise-derived limit, (unless the settings say otherwise) no scale pinned at a bound, and no
// distinct pose fitting nearly as well (else ambiguous).
Verdict accept_fit(const FitQuality& q, const AcceptanceSettings& settings);

}  // namespace jishou
