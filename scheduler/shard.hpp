// Sharding a complex for a cluster run: buildings split into N shards balanced by cloud file size
// (greedy, largest first, each to the lightest shard; ties by building id, then by shard index),
// so the same complex and N give the same shards on every machine.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace jishou {

// One building to place in a shard: its id (unique) and its weight (cloud file bytes).
struct ShardItem {
  std::string id;
  std::uintmax_t weight = 0;
};

// The items of each of `shards` shards, as indices into `items` in ascending order (manifest
// order). UsageError when shards < 1 or shards > items.size().
std::vector<std::vector<std::size_t>> balance_shards(const std::vector<ShardItem>& items, int shards);

// "I/N" of `jishou run --shard`: index I in [0, N), N ≥ 1. UsageError naming the text otherwise.
struct ShardSpec {
  int index = 0, count = 1;
};
ShardSpec parse_shard(const std::string& text);

}  // namespace jishou
