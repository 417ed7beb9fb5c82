// Acceptance of a fit against the LoD tolerance, and the seed's confidence rule over detector
// candidates. A result always carries a status and a reason; identity is never a success.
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
};

struct FitQuality {
  double rms_m = 0;            // RMS distance of the supporting scan points (m)
  double coverage = 0;         // template surface fraction supported by the scan
  double inlier_ratio = 0;     // supporting scan points / scan points used
  std::size_t inliers = 0;
  bool scale_at_bound = false; // a per-axis scale hit its bound (the fit leans on the bounds)
};

struct Verdict {
  FitStatus status = FitStatus::failed;
  std::string reason;
};

// Accepted when rms ≤ tolerance, coverage ≥ min_coverage, enough inliers and no scale pinned at a bound.
Verdict accept_fit(const FitQuality& q, const AcceptanceSettings& settings);

// --- The seed's confidence rule ---------------------------------------------------------------
struct Candidate {
  std::string code;        // library code of the type
  double confidence = 0;   // detector confidence in [0, 1]
  std::string type;        // the detected type the code stands for (a class label with several
                           // template variants); empty: the code is its own type
};

struct ConfidenceRuleSettings {
  double threshold = 0.5;  // confidence ≥ threshold → register that type only
  int top_n = 3;           // below it → register the top n types, keep the best that passes
};

struct RuleOutcome {
  FitStatus status = FitStatus::failed;  // accepted when a type was kept
  std::string code;                      // the type kept (empty when skipped)
  std::size_t fit_index = 0;             // which of `tried` was kept
  std::vector<std::string> tried;        // codes registered, in order
  std::string reason;                    // why kept / why skipped
};

// Applies the rule: `fit(code)` registers one code and returns its verdict and score. Types
// ranked by their best confidence (ties by code). High confidence → that type (every code of it);
// low → the top n types (every code of them); keep the passing code with the lowest score; no
// candidate or none passing → skipped with the reason.
struct TypeFit {
  Verdict verdict;
  double score = 0;  // lower is better, comparable across the codes fitted to one crop (the run: 1 − coverage)
};
RuleOutcome apply_confidence_rule(std::vector<Candidate> candidates, const ConfidenceRuleSettings& settings,
                                  const std::function<TypeFit(const std::string& code)>& fit);

}  // namespace jishou
