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
  if (q.scale_at_bound) return {FitStatus::rejected, "the per-axis scale is pinned at its bound"};
  return {FitStatus::accepted, fmt::format("RMS {:.4f} m within {:.4f} m, coverage {:.0f}%", q.rms_m, s.tolerance_m,
                                           100 * q.coverage)};
}

RuleOutcome apply_confidence_rule(std::vector<Candidate> candidates, const ConfidenceRuleSettings& settings,
                                  const std::function<TypeFit(const std::string& code)>& fit) {
  RuleOutcome out;
  if (candidates.empty()) {
    out.status = FitStatus::failed;
    out.reason = "skipped: no candidate type";
    return out;
  }
  std::stable_sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    return a.confidence != b.confidence ? a.confidence > b.confidence : a.code < b.code;
  });
  const bool high = candidates.front().confidence >= settings.threshold;
  // The types in rank order (a code without a type is its own); the codes of the first n types.
  const std::size_t types = high ? 1 : std::size_t(std::max(1, settings.top_n));
  std::vector<std::string> seen;
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    const std::string t = candidates[i].type.empty() ? "\x01" + candidates[i].code : candidates[i].type;
    if (std::find(seen.begin(), seen.end(), t) == seen.end()) {
      if (seen.size() == types) continue;
      seen.push_back(t);
    }
    order.push_back(i);
  }
  const std::size_t n = seen.size();
  std::vector<std::string> reasons;
  double best_score = INFINITY;
  bool kept = false;
  for (std::size_t i : order) {
    const TypeFit f = fit(candidates[i].code);
    out.tried.push_back(candidates[i].code);
    reasons.push_back(fmt::format("{}: {}", candidates[i].code, f.verdict.reason));
    if (f.verdict.status == FitStatus::accepted && f.score < best_score) {
      best_score = f.score;
      out.code = candidates[i].code;
      out.fit_index = out.tried.size() - 1;
      kept = true;
    }
  }
  const std::string tried = fmt::format("{}", fmt::join(reasons, "; "));
  if (kept) {
    out.status = FitStatus::accepted;
    out.reason = high ? order.size() == 1 ? fmt::format("confidence {:.2f} ≥ {:.2f}: registered {}", candidates.front().confidence,
                                                        settings.threshold, out.code)
                                          : fmt::format("confidence {:.2f} ≥ {:.2f}: best passing variant of the type is {} ({})",
                                                        candidates.front().confidence, settings.threshold, out.code, tried)
                      : fmt::format("confidence {:.2f} < {:.2f}: best passing of top {} is {} ({})",
                                    candidates.front().confidence, settings.threshold, n, out.code, tried);
  } else {
    out.status = FitStatus::rejected;
    out.reason = fmt::format("skipped: no type passed the LoD ({})", tried);
  }
  return out;
}

}  // namespace jishou
