#include "engine/downsample.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "library/random.hpp"

namespace jishou {

namespace {
// A voxel key packs three cell indices of kCellBits bits each (cells beyond share the last one).
constexpr int kCellBits = 21;
constexpr double kLastCell = double((1u << kCellBits) - 1);

struct Keyed {
  std::uint64_t key;
  std::uint32_t index;
};

std::vector<Keyed> voxel_keys(std::span<const Eigen::Vector3f> points, double voxel, Eigen::Vector3f& lo) {
  lo = points[0];
  for (const auto& p : points) lo = lo.cwiseMin(p);
  const double inv = 1.0 / voxel;
  std::vector<Keyed> keys(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d c = ((points[i] - lo).cast<double>() * inv).array().floor();
    const auto clampc = [](double v) { return std::uint64_t(std::clamp(v, 0.0, kLastCell)); };
    keys[i] = {(clampc(c.x()) << (2 * kCellBits)) | (clampc(c.y()) << kCellBits) | clampc(c.z()), std::uint32_t(i)};
  }
  std::sort(keys.begin(), keys.end(),
            [](const Keyed& a, const Keyed& b) { return a.key != b.key ? a.key < b.key : a.index < b.index; });
  return keys;
}
}  // namespace

std::vector<Eigen::Vector3f> voxel_downsample(std::span<const Eigen::Vector3f> points, double voxel) {
  std::vector<Eigen::Vector3f> out;
  if (points.empty() || !(voxel > 0)) return {points.begin(), points.end()};
  Eigen::Vector3f lo;
  const auto keys = voxel_keys(points, voxel, lo);
  for (std::size_t i = 0; i < keys.size();) {
    std::size_t j = i;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    while (j < keys.size() && keys[j].key == keys[i].key) sum += points[keys[j++].index].cast<double>();
    out.push_back((sum / double(j - i)).cast<float>());
    i = j;
  }
  return out;
}

std::vector<std::uint32_t> random_subset(std::size_t n, std::size_t count, std::uint64_t seed) {
  std::vector<std::uint32_t> idx(n);
  std::iota(idx.begin(), idx.end(), 0u);
  if (count >= n) return idx;
  // Partial Fisher–Yates with a counter-based stream: same seed, same subset.
  CounterRng rng(seed, 0x5B5E7ull);
  for (std::size_t i = 0; i < count; ++i) std::swap(idx[i], idx[i + rng.below(n - i)]);
  idx.resize(count);
  std::sort(idx.begin(), idx.end());
  return idx;
}

}  // namespace jishou
