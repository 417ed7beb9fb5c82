// Deterministic Darknet weights of the exact size a cfg needs, for tests and benchmarks of the
// detector (no trained weights for these classes exist to download).
#pragma once
#include <cstdint>
#include <filesystem>
#include <map>
#include <vector>

#include "detection/darknet_cfg.hpp"

namespace jishou {

// Deterministic fixture weights: conv weights uniform in ±scale/√fan_in, biases in ±0.1,
// batch-norm scales 1, means 0, variances 1.0 (random variances give NaN outputs).
struct WeightsFixture {
  std::uint64_t seed = 1;
  float weight_scale = 1.0f;
  // Convolutional layers (by layer index) given zero weights and these biases, one per filter:
  // their output is then the same at every position whatever the image (known head outputs).
  std::map<int, std::vector<float>> fixed_biases;
};
// Writes header (0, 2, 0, seen 0) + weight_count floats, little-endian, atomically.
void write_darknet_fixture_weights(const DarknetCfg& cfg, const std::filesystem::path& file,
                                   const WeightsFixture& fixture = {});

}  // namespace jishou
