#include "scheduler/consistency.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "library/median.hpp"

namespace jishou {

namespace {
bool judged(const ComponentOutcome& c) {
  return c.has_pose && (c.status == ComponentStatus::placed || (c.status == ComponentStatus::rejected && c.reason.rfind(kConsistencyReason, 0) == 0));
}
}  // namespace

std::vector<std::size_t> check_consistency(std::vector<ComponentOutcome>& comps, const Library& lib,
                                           const std::function<double(const std::string&)>& scale_prior,
                                           const ConsistencySettings& s) {
  std::vector<std::size_t> changed;
  if (!s.enabled) return changed;
  // Groups: the category (wen shou, zou shou, chui shou, tao shou); other components by kind
  // (tile ends apart from a ridge-top ornament).
  std::map<std::string, std::vector<std::size_t>> by_kind;
  for (std::size_t i = 0; i < comps.size(); ++i)
    if (judged(comps[i]))
      if (const Entry* e = lib.find(comps[i].code))
        by_kind[e->category == Category::other ? e->names.pinyin : std::string(to_string(e->category))].push_back(i);
  for (const auto& [kind, members] : by_kind) {
    if (int(members.size()) < s.min_members) continue;
    std::vector<double> cov, size;
    const auto size_of = [&](const ComponentOutcome& c) {
      const double prior = scale_prior(c.code);
      return c.scale.mean() / (prior > 0 ? prior : 1.0);
    };
    for (std::size_t i : members) cov.push_back(comps[i].coverage), size.push_back(size_of(comps[i]));
    const double mc = median(cov), ms = median(size);
    for (std::size_t i : members) {
      ComponentOutcome& c = comps[i];
      std::string why;
      if (c.coverage < s.min_coverage_ratio * mc)
        why = fmt::format("{}the scan supports {:.0f} % of its surface, under {:.0f} % of the median {:.0f} % of this building's {} placed {}",
                          kConsistencyReason, 100 * c.coverage, 100 * s.min_coverage_ratio, 100 * mc, members.size(), kind);
      else if (const double r = size_of(c) / ms; r > s.max_size_ratio || r < 1 / s.max_size_ratio)
        why = fmt::format("{}its size is {:.2f}× the median of this building's {} placed {} (one size grade per building; at most ×/÷ {:.2f})",
                          kConsistencyReason, r, members.size(), kind, s.max_size_ratio);
      if (why.empty() || (c.status == ComponentStatus::rejected && c.reason == why)) continue;  // consistent, or already rejected
      c.status = ComponentStatus::rejected;
      c.reason = why;
      c.lod = 0;
      changed.push_back(i);
    }
  }
  std::sort(changed.begin(), changed.end());
  return changed;
}

}  // namespace jishou
