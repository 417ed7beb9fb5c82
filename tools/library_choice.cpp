#include "tools/library_choice.hpp"

#include "library/log.hpp"
#include "synth/starter_library.hpp"

namespace jishou::cli {

namespace {
void say_starter(const std::filesystem::path& dir) {
  log_info("no --library given: using jishou's generated starter library ({} invented template shapes) in {}",
           kStarterVersion, dir.string());
}
}  // namespace

std::filesystem::path library_dir_or_starter(const std::string& dir) {
  if (!dir.empty()) return dir;
  const Library lib = starter_library();
  say_starter(lib.dir);
  return lib.dir;
}

Library open_library_or_starter(const std::string& dir) {
  if (!dir.empty()) return load_library(dir);
  Library lib = starter_library();
  say_starter(lib.dir);
  return lib;
}

}  // namespace jishou::cli
