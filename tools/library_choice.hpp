// Which template library a command uses: the folder given with --library, else jishou's
// generated starter library (synth/starter_library.hpp). Its templates are invented shapes, so
// choosing it is said in the log; library/ itself only ever opens a folder it is given.
#pragma once
#include <filesystem>
#include <string>

#include "library/catalogue.hpp"

namespace jishou::cli {

// The library folder `dir`, or (empty) the starter library's cached copy (logged).
std::filesystem::path library_dir_or_starter(const std::string& dir);
// The library loaded from library_dir_or_starter(dir).
Library open_library_or_starter(const std::string& dir);

}  // namespace jishou::cli
