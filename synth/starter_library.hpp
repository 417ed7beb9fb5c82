// The starter library built into jishou: 105 procedural templates (chui shou 16, tao shou 12,
// wen shou 18, zou shou 32, others 27), generated deterministically (same bytes at any thread
// count), each scaled to its category's proportion rule and a plausible real size (metres, z up,
// base at z = 0). Invented shapes, not surveyed ones: the CLI uses them only when no --library is
// given, and says so in the log (tools/library_choice.hpp).
#pragma once
#include <filesystem>
#include <vector>

#include "library/catalogue.hpp"
#include "library/mesh.hpp"

namespace jishou {

// Names the generator's output: the cache subfolder; bump when any template changes.
inline constexpr const char* kStarterVersion = "starter-1";

struct StarterTemplate {
  Entry entry;  // complete except sha256 (known once the mesh file is written)
  Mesh mesh;    // template frame, metres, zero origin
};

// All starter templates in catalogue order (oneTBB over templates; identical at any thread count).
std::vector<StarterTemplate> generate_starter_templates();

// Writes the starter library (meshes/CODE.ply + catalogue.json) into `dir`, which must be absent
// or empty (UsageError otherwise). Returns the library as written.
Library write_starter_library(const std::filesystem::path& dir);

// Cache folder of the starter library: cache_root() (library/cache_dir.hpp) / kStarterVersion.
std::filesystem::path starter_cache_dir();

// The starter library, materialised once into starter_cache_dir() atomically (built in a temp
// folder, then renamed; a damaged copy is rebuilt) and loaded.
Library starter_library();

}  // namespace jishou
