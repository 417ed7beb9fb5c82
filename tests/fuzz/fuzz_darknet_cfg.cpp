// libFuzzer target: the Darknet cfg parser (parse_darknet_cfg). A jishou::Error naming the file is
// a correct rejection; a cfg that parses must have consistent counts and shapes, retarget to 14
// classes and parse again with the same layers. Anything else (crash, sanitizer report, another
// exception, an overflowed count) is a bug.
#include <cstddef>
#include <cstdint>
#include <string>

#include "detection/darknet_cfg.hpp"
#include "library/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  jishou::DarknetCfg cfg;
  try {
    cfg = jishou::parse_darknet_cfg(text, "fuzz.cfg");
  } catch (const jishou::Error& e) {
    if (std::string(e.what()).rfind("fuzz.cfg:", 0) != 0) __builtin_trap();  // names the file and line
    return 0;
  }
  std::uint64_t sum = 0;
  for (const auto& l : cfg.layers) {
    if (l.channels < 1 || l.height < 1 || l.width < 1) __builtin_trap();
    sum += l.weights;
  }
  if (sum != cfg.weight_count || cfg.heads.empty() || cfg.classes < 1) __builtin_trap();
  for (const auto& h : cfg.heads)
    if (h.anchors.empty() || h.rows() != h.grid_height * h.grid_width * int(h.anchors.size())) __builtin_trap();
  try {
    const jishou::DarknetCfg again = jishou::parse_darknet_cfg(jishou::retarget_darknet_cfg(text, "fuzz.cfg", 14), "fuzz.cfg");
    if (again.classes != 14 || again.layers.size() != cfg.layers.size()) __builtin_trap();
  } catch (const jishou::Error&) {
    // A retargeted head may no longer fit a shape a route or shortcut needs: a correct rejection.
  }
  try {
    (void)jishou::darknet_cfg_at_size(cfg, 64, 96);
  } catch (const jishou::Error&) {
  }
  return 0;
}
