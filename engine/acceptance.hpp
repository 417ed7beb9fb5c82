// Acceptance of a fit against the LoD tolerance (the confidence rule over detector candidates is
// detection/confidence_rule.hpp). A result always carries a status and a reason; identity is never a success.
#pragma once
#include <functional>
#include <string>
#include <vector>

namespace jishou {

enum class FitStatus { accepted, rejected, degenerate, failed };
const char* to_string(FitStatus s);

struct AcceptanceSettings {
  double tolerance_m = 0.02;   // LoD tolerance (LoD 300 = 0.02 m): the fit RMS must not exceed it
  double min_coverage = 0.15;  // fraction of the template surface with scan support within tolerance
  double min_inliers = 30;     // scan points supporting the fit
  bool scale_bound_rejects = true;  // a scale pinned at its bound rejects (not when the bound is known, e.g. a size grade)
};

struct FitQuality {
  double rms_m = 0;            // RMS distance of the supporting scan points (m)
  double coverage = 0;         // template surface fraction supported by the scan
  double inlier_ratio = 0;     // supporting scan points / scan points used
  std::size_t inliers = 0;
  bool scale_at_bound = false; // a per-axis scale hit its bound (the fit leans on the bounds)
  // Diagnostics (RegistrationSettings::diagnostics; the defaults when not measured):
  double scan_noise_m = 0;     // the scan's own noise where the template sits: median local-plane residual (m)
  double explained = 1;        // fraction of the scan points in the placed template's box that lie on it
  double runner_up = 0;        // best refined penalty over the best distinct other pose's (1: a tie; 0: none)
};

struct Verdict {
  FitStatus status = FitStatus::failed;
  std::string reason;
};

// Accepted when rms ≤ tolerance, coverage ≥ min_coverage, enough inliers and (unless the settings
// say otherwise) no scale pinned at a bound.
Verdict accept_fit(const FitQuality& q, const AcceptanceSettings& settings);

}  // namespace jishou
