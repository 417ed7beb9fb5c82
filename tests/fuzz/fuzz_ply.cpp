// libFuzzer target: PLY bytes through read_ply_bytes, read_ply_local_bytes and read_cloud_bytes.
// jishou::Error is the expected outcome for bad input; anything else (crash, sanitizer report,
// other exception) is a bug.
#include <cstddef>
#include <cstdint>
#include <string>

#include "engine/cloud_io.hpp"
#include "library/error.hpp"
#include "library/ply.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    const jishou::PlyData ply = jishou::read_ply_bytes(bytes, "fuzz.ply");
    for (const auto& f : ply.faces)
      for (std::uint32_t v : f)
        if (v >= ply.positions.size()) __builtin_trap();  // face indices must be validated
    if (!ply.normals.empty() && ply.normals.size() != ply.positions.size()) __builtin_trap();
    const jishou::PlyLocalData loc = jishou::read_ply_local_bytes(bytes, "fuzz.ply");
    if (loc.local.size() != ply.positions.size() || loc.finite > loc.local.size()) __builtin_trap();
    jishou::CloudFileInfo info;
    const jishou::Cloud c = jishou::read_cloud_bytes(bytes, "fuzz.ply", "ply", &info);
    if (c.size() != info.points || c.size() + info.dropped_nonfinite != ply.positions.size()) __builtin_trap();
    for (const auto& p : c.points)
      if (!p.allFinite()) __builtin_trap();
  } catch (const jishou::Error&) {
  }
  return 0;
}
