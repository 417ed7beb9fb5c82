// jishou's per-user cache folder (the starter library's copy, the PoCL program cache).
#pragma once
#include <filesystem>

namespace jishou {

// $JISHOU_CACHE_DIR, else $XDG_CACHE_HOME/jishou, else ~/.cache/jishou, else a per-user folder
// in the temp folder. Not created here.
std::filesystem::path cache_root();

}  // namespace jishou
