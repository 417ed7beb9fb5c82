// libFuzzer target: PTS bytes through read_cloud_bytes. jishou::Error is the expected outcome
// for bad input; anything else (crash, sanitizer report, other exception) is a bug.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "engine/cloud_io.hpp"
#include "library/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    jishou::CloudFileInfo info;
    const jishou::Cloud c = jishou::read_cloud_bytes(bytes, "fuzz.pts", "pts", &info);
    if (info.points != c.size()) __builtin_trap();
    if (!c.normals.empty() && c.normals.size() != c.size()) __builtin_trap();
    for (const auto& p : c.points)
      if (!p.allFinite()) __builtin_trap();  // non-finite points must be dropped
  } catch (const jishou::Error&) {
  }
  return 0;
}
