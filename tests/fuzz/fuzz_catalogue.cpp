// libFuzzer target: the catalogue.json parser (parse_catalogue_json). A jishou::Error is a correct
// rejection; a catalogue that parses must survive library_to_json -> parse unchanged and have
// unique, valid codes. Anything else (crash, sanitizer report, other exception) is a bug.
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "library/catalogue.hpp"
#include "library/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  jishou::Library lib;
  try {
    lib = jishou::parse_catalogue_json(text, "fuzz/catalogue.json", "fuzz");
  } catch (const jishou::Error& e) {
    if (std::string(e.what()).rfind("fuzz/catalogue.json: ", 0) != 0) __builtin_trap();  // names the file
    return 0;
  }
  std::set<std::string> codes;
  for (const auto& e : lib.entries)
    if (!jishou::is_valid_code(e.code) || !codes.insert(e.code).second) __builtin_trap();
  const std::string again = jishou::library_to_json(lib).dump(2);
  const jishou::Library back = jishou::parse_catalogue_json(again, "fuzz/again.json", "fuzz");
  if (jishou::library_to_json(back).dump(2) != again) __builtin_trap();
  return 0;
}
