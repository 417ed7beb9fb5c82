#include "library/codes.hpp"

#include <fmt/format.h>

#include <cctype>
#include <cstring>

namespace jishou {
namespace {

// The code as shown in messages: printable ASCII kept, anything else as \xNN, long input cut.
std::string shown(std::string_view text) {
  std::string out;
  for (std::size_t i = 0; i < text.size() && i < 40; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7f && c != '\'' && c != '\\') {
      out += char(c);
    } else {
      out += fmt::format("\\x{:02X}", unsigned(c));
    }
  }
  if (text.size() > 40) out += "...";
  return out;
}

void add_word(std::string& s, const char* word) {
  if (!s.empty()) s.push_back(' ');
  s.append(word);
}

bool has_lower(std::string_view s) {
  for (char c : s)
    if (std::islower(static_cast<unsigned char>(c))) return true;
  return false;
}

std::string upper(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = char(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

std::string join_roof_types() {
  std::string s;
  for (const auto& r : roof_type_table()) add_word(s, r.code);
  return s;
}
std::string join_parts() {
  std::string s;
  for (const auto& p : part_table()) add_word(s, p.code);
  return s;
}
std::string join_structures(char part) {
  std::string s;
  for (const auto& st : structure_table())
    if (st.part == part) add_word(s, st.name.code);
  return s;
}
std::string join_components(char part, std::string_view structure) {
  std::string s;
  for (const auto& c : component_table())
    if (c.part == part && structure == c.structure) add_word(s, c.name.code);
  return s;
}

const CodeName* find_roof(std::string_view code) {
  for (const auto& r : roof_type_table())
    if (code == r.code) return &r;
  return nullptr;
}
const CodeName* find_part(char part) {
  for (const auto& p : part_table())
    if (p.code[0] == part && p.code[1] == '\0') return &p;
  return nullptr;
}
const CodeName* find_structure(char part, std::string_view code) {
  for (const auto& s : structure_table())
    if (s.part == part && code == s.name.code) return &s.name;
  return nullptr;
}
const CodeName* find_component(char part, std::string_view structure, std::string_view code) {
  for (const auto& c : component_table())
    if (c.part == part && structure == c.structure && code == c.name.code) return &c.name;
  return nullptr;
}

[[noreturn]] void fail(CodeBlock block, std::string_view text, const std::string& why) {
  throw CodeError(block, fmt::format("code '{}': {}", shown(text), why));
}

void check_case(CodeBlock block, std::string_view text, std::string_view what, std::string_view value) {
  if (has_lower(value))
    fail(block, text, fmt::format("{} '{}' must be upper case (did you mean '{}'?)", what, shown(value), upper(value)));
}

// Checks every block of a code; `text` is what messages show.
void check(const ComponentCode& c, std::string_view text) {
  check_case(CodeBlock::roof_type, text, "roof type", c.roof_type);
  if (!find_roof(c.roof_type))
    fail(CodeBlock::roof_type, text,
         fmt::format("roof type '{}' is not one of {}", shown(c.roof_type), join_roof_types()));
  const std::string part(1, c.part);
  check_case(CodeBlock::part, text, "part", part);
  const CodeName* p = find_part(c.part);
  if (!p) fail(CodeBlock::part, text, fmt::format("part '{}' is not one of {}", shown(part), join_parts()));
  check_case(CodeBlock::structure, text, "structure", c.structure);
  if (!find_structure(c.part, c.structure))
    fail(CodeBlock::structure, text,
         fmt::format("structure '{}' is not valid for part {} ({}): one of {}", shown(c.structure), c.part,
                     p->english, join_structures(c.part)));
  check_case(CodeBlock::component, text, "component", c.component);
  if (!find_component(c.part, c.structure, c.component))
    fail(CodeBlock::component, text,
         fmt::format("component '{}' is not valid for structure {}{} ({}): one of {}", shown(c.component), c.part,
                     c.structure, find_structure(c.part, c.structure)->english,
                     join_components(c.part, c.structure)));
  if (c.flow < 1 || c.flow > 99)
    fail(CodeBlock::flow, text, fmt::format("flow code {:02d} must be 01-99 (the variant number)", c.flow));
}

}  // namespace

std::string_view to_string(CodeBlock block) {
  switch (block) {
    case CodeBlock::whole: return "code";
    case CodeBlock::roof_type: return "roof type";
    case CodeBlock::part: return "part";
    case CodeBlock::structure: return "structure";
    case CodeBlock::component: return "component";
    case CodeBlock::flow: return "flow code";
  }
  return "code";
}

ComponentCode parse_code(std::string_view text) {
  if (text.size() != 9)
    fail(CodeBlock::whole, text,
         fmt::format("must be 9 characters (roof type 2 + part 1 + structure 2 + component 2 + flow 2), got {}",
                     text.size()));
  ComponentCode c;
  c.roof_type = std::string(text.substr(0, 2));
  c.part = text[2];
  c.structure = std::string(text.substr(3, 2));
  c.component = std::string(text.substr(5, 2));
  const std::string_view flow = text.substr(7, 2);
  // Letters first (so the message names the first wrong block), then the flow digits.
  ComponentCode letters = c;
  letters.flow = 1;
  check(letters, text);
  if (!std::isdigit(static_cast<unsigned char>(flow[0])) || !std::isdigit(static_cast<unsigned char>(flow[1])))
    fail(CodeBlock::flow, text, fmt::format("flow code '{}' must be two digits 01-99", shown(flow)));
  c.flow = (flow[0] - '0') * 10 + (flow[1] - '0');
  if (c.flow == 0) fail(CodeBlock::flow, text, "flow code '00' must be 01-99 (variants are numbered from 01)");
  return c;
}

void validate_code(const ComponentCode& code) {
  const std::string text = code.roof_type + std::string(1, code.part) + code.structure + code.component +
                           fmt::format("{:02d}", code.flow);
  if (code.roof_type.size() != 2 || code.structure.size() != 2 || code.component.size() != 2)
    fail(CodeBlock::whole, text, "roof type, structure and component must have 2 letters each");
  check(code, text);
}

std::string format_code(const ComponentCode& code) {
  validate_code(code);
  return fmt::format("{}{}{}{}{:02d}", code.roof_type, code.part, code.structure, code.component, code.flow);
}

bool is_valid_code(std::string_view text) {
  try {
    parse_code(text);
    return true;
  } catch (const CodeError&) {
    return false;
  }
}

CodeDescription describe_code(const ComponentCode& code) {
  validate_code(code);
  return {find_roof(code.roof_type), find_part(code.part), find_structure(code.part, code.structure),
          find_component(code.part, code.structure, code.component)};
}

}  // namespace jishou
