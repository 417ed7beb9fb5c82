#include "synth/darknet_fixture.hpp"

#include <fmt/format.h>

#include <bit>
#include <cmath>
#include <ostream>

#include "library/atomic_file.hpp"
#include "library/error.hpp"
#include "library/random.hpp"

namespace jishou {
namespace fs = std::filesystem;

void write_darknet_fixture_weights(const DarknetCfg& cfg, const fs::path& file, const WeightsFixture& fixture) {
  static_assert(std::endian::native == std::endian::little, "weights are written little-endian");
  for (const auto& [index, biases] : fixture.fixed_biases) {
    if (index < 0 || std::size_t(index) >= cfg.layers.size() || cfg.layers[std::size_t(index)].type != "convolutional")
      throw UsageError(fmt::format("fixture biases for layer {}: not a convolutional layer of {}", index, cfg.source));
    if (int(biases.size()) != cfg.layers[std::size_t(index)].channels)
      throw UsageError(fmt::format("fixture biases for layer {}: {} given, the layer has {} filters", index,
                                   biases.size(), cfg.layers[std::size_t(index)].channels));
  }
  write_file_atomic(file, [&](std::ostream& out) {
    const DarknetHeader h;
    const std::int32_t version[3] = {h.major, h.minor, h.revision};
    out.write(reinterpret_cast<const char*>(version), sizeof version);
    out.write(reinterpret_cast<const char*>(&h.seen), sizeof h.seen);
    std::vector<float> buf;
    auto flush = [&] {
      out.write(reinterpret_cast<const char*>(buf.data()), std::streamsize(buf.size() * sizeof(float)));
      buf.clear();
    };
    for (std::size_t li = 0; li < cfg.layers.size(); ++li) {
      const DarknetLayer& layer = cfg.layers[li];
      if (layer.type != "convolutional") continue;
      const auto fixed = fixture.fixed_biases.find(int(li));
      const int filters = layer.channels;
      const bool bn = layer.batch_normalize;
      CounterRng rng(fixture.seed, li);
      for (int f = 0; f < filters; ++f)
        buf.push_back(fixed != fixture.fixed_biases.end() ? fixed->second[std::size_t(f)]
                                                          : float(0.2 * rng.uniform() - 0.1));
      if (bn) {
        buf.insert(buf.end(), std::size_t(filters), 1.0f);  // scales
        buf.insert(buf.end(), std::size_t(filters), 0.0f);  // rolling means
        buf.insert(buf.end(), std::size_t(filters), 1.0f);  // rolling variances
      }
      flush();
      const std::uint64_t n = layer.weights - std::uint64_t(filters) * (bn ? 4 : 1);
      const double fan_in = double(n) / filters;
      const double scale = fixture.weight_scale / std::sqrt(fan_in);
      for (std::uint64_t k = 0; k < n; ++k) {
        buf.push_back(fixed != fixture.fixed_biases.end() ? 0.0f : float(scale * (2 * rng.uniform() - 1)));
        if (buf.size() == 1 << 16) flush();
      }
      flush();
    }
  });
}

}  // namespace jishou
