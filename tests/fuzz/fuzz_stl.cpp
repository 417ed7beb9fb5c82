// libFuzzer target: STL reader (read_mesh_bytes). Any jishou::Error is a correct
// rejection; anything else (crash, sanitizer report, other exception) is a bug.
#include <cstddef>
#include <cstdint>
#include <string>

#include "library/error.hpp"
#include "library/mesh_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    jishou::MeshFileInfo info;
    const jishou::Mesh mesh = jishou::read_mesh_bytes(bytes, "fuzz.stl", "stl", &info);
    // The reader's guarantees: every index in range, every vertex finite, counts consistent.
    for (const auto& f : mesh.faces)
      for (const std::uint32_t i : f)
        if (i >= mesh.vertices.size()) __builtin_trap();
    for (const auto& v : mesh.vertices)
      if (!v.allFinite()) __builtin_trap();
    if (mesh.faces.empty() || mesh.faces.size() + info.dropped_bad_index + info.dropped_degenerate +
                                      info.dropped_nonfinite != info.triangles_read)
      __builtin_trap();
  } catch (const jishou::Error&) {
  }
  return 0;
}
