#include "scheduler/shard.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <numeric>

#include "library/error.hpp"

namespace jishou {

std::vector<std::vector<std::size_t>> balance_shards(const std::vector<ShardItem>& items, int shards) {
  if (shards < 1 || std::size_t(shards) > items.size())
    throw UsageError(fmt::format("{} shards for {} buildings: give 1..{}", shards, items.size(), items.size()));
  std::vector<std::size_t> order(items.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    if (items[a].weight != items[b].weight) return items[a].weight > items[b].weight;
    return items[a].id < items[b].id;
  });
  std::vector<std::vector<std::size_t>> out(static_cast<std::size_t>(shards));
  std::vector<std::uintmax_t> load(static_cast<std::size_t>(shards), 0);
  for (const std::size_t i : order) {
    // The lightest shard; among equals the one with fewer buildings, then the lowest index.
    std::size_t best = 0;
    for (std::size_t s = 1; s < out.size(); ++s)
      if (load[s] < load[best] || (load[s] == load[best] && out[s].size() < out[best].size())) best = s;
    out[best].push_back(i);
    load[best] += items[i].weight;
  }
  for (auto& s : out) std::sort(s.begin(), s.end());
  return out;
}

ShardSpec parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  ShardSpec s;
  auto number = [&](std::size_t from, std::size_t to, int& v) {
    const char* b = text.data() + from;
    const char* e = text.data() + to;
    const auto r = std::from_chars(b, e, v);
    return from < to && r.ec == std::errc() && r.ptr == e;
  };
  if (slash == std::string::npos || !number(0, slash, s.index) || !number(slash + 1, text.size(), s.count) ||
      s.count < 1 || s.index < 0 || s.index >= s.count)
    throw UsageError(fmt::format("--shard '{}': give I/N with 0 <= I < N (the array task index and the shard count)", text));
  return s;
}

}  // namespace jishou
