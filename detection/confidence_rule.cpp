#include "detection/confidence_rule.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <map>

namespace jishou {

RuleOutcome apply_confidence_rule(std::vector<Candidate> candidates, const ConfidenceRuleSettings& settings,
                                  const std::function<TypeFit(const std::string& code)>& fit) {
  RuleOutcome out;
  if (candidates.empty()) {
    out.status = FitStatus::failed;
    out.reason = "no candidate type";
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
    out.reason = fmt::format("no type passed the LoD ({})", tried);
  }
  return out;
}

}  // namespace jishou
