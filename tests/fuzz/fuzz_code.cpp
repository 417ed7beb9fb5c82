// libFuzzer target: the component code parser. A CodeError is a correct rejection; for a code
// that parses, formatting gives the input back, is_valid_code agrees and every block has its
// table row. Anything else (crash, sanitizer report, other exception) is a bug.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "library/codes.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const jishou::ComponentCode code = jishou::parse_code(text);
    if (jishou::format_code(code) != text) __builtin_trap();  // one spelling per code
    if (!jishou::is_valid_code(text)) __builtin_trap();
    const jishou::CodeDescription d = jishou::describe_code(code);
    if (!d.roof_type || !d.part || !d.structure || !d.component) __builtin_trap();
  } catch (const jishou::CodeError& e) {
    if (jishou::is_valid_code(text)) __builtin_trap();
    if (std::string_view(e.what()).find("code '") == std::string_view::npos) __builtin_trap();  // names the code
  }
  return 0;
}
