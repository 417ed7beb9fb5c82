// Component codes of jishou: rigid code (roof type, 2 letters) + flexible code (part 1 letter,
// structure 2, component 2) + flow code (variant, 2 digits 01-99). Example: DHRDEWS01.
// The tables (with English, pinyin and hanzi names) are data in library/code_tables.cpp.
#pragma once
#include <compare>
#include <span>
#include <string>
#include <string_view>

#include "library/error.hpp"

namespace jishou {

// One row of a code table: the letters and the names of what they stand for.
struct CodeName {
  const char* code;     // "DH", "R", "DE", "WS"
  const char* english;  // "double-eave hip roof"
  const char* pinyin;   // "chongyan wudian"
  const char* hanzi;    // "重檐庑殿"
};

// A structure belongs to one part; a component to one (part, structure).
struct StructureName {
  char part;
  CodeName name;
};
struct ComponentName {
  char part;
  const char* structure;
  CodeName name;
};

std::span<const CodeName> roof_type_table();        // DH DG DP SH SA SP SO SG SF
std::span<const CodeName> part_table();             // P C D R
std::span<const StructureName> structure_table();   // per part
std::span<const ComponentName> component_table();   // per (part, structure); R-DE per the seed, the rest project extension

// Which block of a code is wrong (CodeError::block).
enum class CodeBlock { whole, roof_type, part, structure, component, flow };
std::string_view to_string(CodeBlock block);

// A malformed code; the message names the code, the block and why (exit 65).
class CodeError : public DataError {
 public:
  CodeError(CodeBlock block, const std::string& message) : DataError(message), block_(block) {}
  CodeBlock block() const noexcept { return block_; }

 private:
  CodeBlock block_;
};

struct ComponentCode {
  std::string roof_type;  // 2 upper-case letters, see roof_type_table()
  char part = 'R';        // P, C, D or R
  std::string structure;  // 2 letters, valid for `part`
  std::string component;  // 2 letters, valid for (part, structure)
  int flow = 1;           // variant 1..99

  auto operator<=>(const ComponentCode&) const = default;
};

// Parses a 9-character code; throws CodeError naming the faulty block.
ComponentCode parse_code(std::string_view text);
// "DHRDEWS01"; throws CodeError if `code` is not valid.
std::string format_code(const ComponentCode& code);
// Throws CodeError when any block is outside its table (or flow outside 1..99).
void validate_code(const ComponentCode& code);
// True when `text` parses (convenience for filters; errors are reported by parse_code).
bool is_valid_code(std::string_view text);

// Table rows behind each block of a valid code.
struct CodeDescription {
  const CodeName* roof_type;
  const CodeName* part;
  const CodeName* structure;
  const CodeName* component;
};
CodeDescription describe_code(const ComponentCode& code);

}  // namespace jishou
