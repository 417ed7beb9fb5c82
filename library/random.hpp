// Counter-based random numbers: value = hash(seed, stream, counter). Any thread can draw the
// i-th number of stream s without shared state, so results are identical at any thread count.
#pragma once
#include <array>
#include <cstdint>

namespace jishou {

__extension__ typedef unsigned __int128 uint128_t;

// SplitMix64 finaliser: a bijective 64-bit mix with good avalanche.
constexpr std::uint64_t mix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// A stream of random numbers fixed by (seed, stream); draws advance a private counter.
class CounterRng {
 public:
  constexpr CounterRng(std::uint64_t seed, std::uint64_t stream)
      : key_(mix64(seed ^ mix64(stream + 0x632BE59BD9B4E019ull))) {}
  constexpr std::uint64_t next_u64() { return mix64(key_ ^ mix64(counter_++)); }
  // Uniform in [0, 1) with 53 random bits.
  constexpr double uniform() { return double(next_u64() >> 11) * 0x1.0p-53; }
  // Uniform integer in [0, n) (n > 0), by multiply-shift (bias < 2^-32 for n < 2^32).
  std::uint64_t below(std::uint64_t n) {
    return std::uint64_t((static_cast<uint128_t>(next_u64()) * n) >> 64);
  }
  // Standard normal by Box-Muller (uses two draws).
  double normal();

 private:
  std::uint64_t key_;
  std::uint64_t counter_ = 0;
};

// Three values of `draw()` as {x, y, z}, drawn z first. C++ leaves the order of a call's
// arguments unspecified (GCC takes them right to left, clang left to right), so
// `Vector3d(r.uniform(), r.uniform(), r.uniform())` made different data on each compiler; this is
// that call's GCC order, kept so that the data stay what they were, now on every compiler.
template <class Draw>
std::array<double, 3> draw_zyx(Draw&& draw) {
  const double z = draw();
  const double y = draw();
  const double x = draw();
  return {x, y, z};
}

}  // namespace jishou
