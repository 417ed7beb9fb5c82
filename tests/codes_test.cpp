// Component codes: the tables, the example code, round trips, and every kind of bad code with
// the faulty block named in the message.
#include <gtest/gtest.h>

#include <cctype>
#include <map>
#include <set>
#include <string>

#include "library/codes.hpp"
#include "library/error.hpp"

using namespace jishou;

namespace {

void expect_names(const CodeName& n, std::size_t letters) {
  EXPECT_EQ(std::string(n.code).size(), letters) << n.code;
  for (char c : std::string(n.code)) EXPECT_TRUE(std::isupper(static_cast<unsigned char>(c))) << n.code;
  EXPECT_FALSE(std::string(n.english).empty()) << n.code;
  EXPECT_FALSE(std::string(n.pinyin).empty()) << n.code;
  // Hanzi are multi-byte UTF-8: at least one character of 3 bytes, no ASCII letters.
  const std::string hz = n.hanzi;
  EXPECT_GE(hz.size(), 3u) << n.code;
  for (unsigned char c : hz) EXPECT_GE(c, 0x80) << n.code << " hanzi holds ASCII";
}

// Checks that `text` is refused with a CodeError naming `block`, the code and each fragment.
void expect_bad(const std::string& text, CodeBlock block, std::initializer_list<const char*> fragments) {
  try {
    parse_code(text);
    FAIL() << "accepted bad code '" << text << "'";
  } catch (const CodeError& e) {
    EXPECT_EQ(e.block(), block) << e.what();
    EXPECT_EQ(e.code(), ExitCode::data);
    const std::string msg = e.what();
    EXPECT_NE(msg.find("code '"), std::string::npos) << msg;
    for (const char* f : fragments) EXPECT_NE(msg.find(f), std::string::npos) << "'" << f << "' not in: " << msg;
  }
}

}  // namespace

TEST(CodeTables, RoofTypesArePreciselyTheNine) {
  std::vector<std::string> codes;
  for (const auto& r : roof_type_table()) {
    expect_names(r, 2);
    codes.emplace_back(r.code);
  }
  EXPECT_EQ(codes, (std::vector<std::string>{"DH", "DG", "DP", "SH", "SA", "SP", "SO", "SG", "SF"}));
  EXPECT_STREQ(roof_type_table()[0].hanzi, "重檐庑殿");
}

TEST(CodeTables, PartsStructuresAndComponents) {
  std::vector<std::string> parts;
  for (const auto& p : part_table()) {
    expect_names(p, 1);
    parts.emplace_back(p.code);
  }
  EXPECT_EQ(parts, (std::vector<std::string>{"P", "C", "D", "R"}));
  std::map<char, std::vector<std::string>> per_part;
  for (const auto& s : structure_table()) {
    expect_names(s.name, 2);
    per_part[s.part].emplace_back(s.name.code);
  }
  EXPECT_EQ(per_part['P'], (std::vector<std::string>{"IP", "ST", "CU", "CP"}));
  EXPECT_EQ(per_part['C'], (std::vector<std::string>{"CC", "GB", "BA", "SI", "WA", "WI"}));
  EXPECT_EQ(per_part['D'], (std::vector<std::string>{"CS", "LI", "IS"}));
  EXPECT_EQ(per_part['R'], (std::vector<std::string>{"RI", "BE", "TI", "DE"}));
  // Every structure has components, unique within it, and every component's structure exists.
  std::set<std::string> seen;
  std::map<std::string, int> count;
  for (const auto& c : component_table()) {
    expect_names(c.name, 2);
    const std::string key = std::string(1, c.part) + c.structure;
    EXPECT_TRUE(seen.insert(key + c.name.code).second) << "duplicate component " << key << c.name.code;
    ++count[key];
  }
  for (const auto& s : structure_table()) EXPECT_GE(count[std::string(1, s.part) + s.name.code], 2) << s.name.code;
  EXPECT_EQ(count.size(), structure_table().size());
  std::vector<std::string> de;
  for (const auto& c : component_table())
    if (c.part == 'R' && std::string(c.structure) == "DE") de.emplace_back(c.name.code);
  EXPECT_EQ(de, (std::vector<std::string>{"WS", "ZS", "CS", "TS", "DO"}));
}

TEST(Codes, TheExampleCode) {
  const ComponentCode c = parse_code("DHRDEWS01");
  EXPECT_EQ(c.roof_type, "DH");
  EXPECT_EQ(c.part, 'R');
  EXPECT_EQ(c.structure, "DE");
  EXPECT_EQ(c.component, "WS");
  EXPECT_EQ(c.flow, 1);
  EXPECT_EQ(format_code(c), "DHRDEWS01");
  const CodeDescription d = describe_code(c);
  EXPECT_STREQ(d.roof_type->english, "double-eave hip roof");
  EXPECT_STREQ(d.part->pinyin, "wuding");
  EXPECT_STREQ(d.structure->hanzi, "脊饰");
  EXPECT_STREQ(d.component->hanzi, "吻兽");
}

TEST(Codes, EveryTableCombinationRoundTrips) {
  int n = 0;
  for (const auto& r : roof_type_table())
    for (const auto& c : component_table())
      for (int flow : {1, 42, 99}) {
        const ComponentCode code{r.code, c.part, c.structure, c.name.code, flow};
        const std::string text = format_code(code);
        ASSERT_EQ(text.size(), 9u);
        EXPECT_EQ(parse_code(text), code) << text;
        EXPECT_TRUE(is_valid_code(text));
        ++n;
      }
  EXPECT_EQ(n, int(roof_type_table().size() * component_table().size() * 3));
}

TEST(Codes, WrongLength) {
  expect_bad("", CodeBlock::whole, {"must be 9 characters", "got 0"});
  expect_bad("DHRDEWS1", CodeBlock::whole, {"DHRDEWS1", "got 8"});
  expect_bad("DHRDEWS001", CodeBlock::whole, {"got 10"});
  expect_bad(std::string(500, 'A'), CodeBlock::whole, {"got 500", "..."});
}

TEST(Codes, LowerCaseNamesTheBlock) {
  expect_bad("dhRDEWS01", CodeBlock::roof_type, {"roof type 'dh' must be upper case", "'DH'"});
  expect_bad("DHrDEWS01", CodeBlock::part, {"part 'r' must be upper case"});
  expect_bad("DHRdeWS01", CodeBlock::structure, {"structure 'de' must be upper case"});
  expect_bad("DHRDEws01", CodeBlock::component, {"component 'ws' must be upper case"});
}

TEST(Codes, UnknownRoofPartStructureComponent) {
  expect_bad("DXRDEWS01", CodeBlock::roof_type,
             {"code 'DXRDEWS01': roof type 'DX' is not one of DH DG DP SH SA SP SO SG SF"});
  expect_bad("DHXDEWS01", CodeBlock::part, {"part 'X' is not one of P C D R"});
  expect_bad("DHPDEWS01", CodeBlock::structure, {"structure 'DE' is not valid for part P", "IP ST CU CP"});
  expect_bad("DHDRIWS01", CodeBlock::structure, {"structure 'RI' is not valid for part D", "CS LI IS"});
  expect_bad("DHRDEGT01", CodeBlock::component, {"component 'GT' is not valid for structure RDE", "WS ZS CS TS DO"});
  expect_bad("DHRTIWS01", CodeBlock::component, {"component 'WS' is not valid for structure RTI", "GT DS"});
}

TEST(Codes, FlowCode) {
  expect_bad("DHRDEWS00", CodeBlock::flow, {"flow code '00' must be 01-99"});
  expect_bad("DHRDEWS0A", CodeBlock::flow, {"flow code '0A' must be two digits"});
  expect_bad("DHRDEWS-1", CodeBlock::flow, {"flow code '-1'"});
  expect_bad("DHRDEWS 1", CodeBlock::flow, {"flow code ' 1'"});
  EXPECT_EQ(parse_code("DHRDEWS99").flow, 99);
  ComponentCode c = parse_code("DHRDEWS01");
  c.flow = 100;
  EXPECT_THROW(validate_code(c), CodeError);
  c.flow = 0;
  try {
    format_code(c);
    FAIL();
  } catch (const CodeError& e) {
    EXPECT_EQ(e.block(), CodeBlock::flow);
  }
}

TEST(Codes, NonAsciiBytesAreShownEscaped) {
  const std::string bad = "DH\xE5\x90\xBBWS01x";  // 9 bytes with a UTF-8 hanzi in the part/structure
  ASSERT_EQ(bad.size(), 10u);
  expect_bad(bad.substr(0, 9), CodeBlock::part, {"\\xE5"});
  expect_bad(std::string("DHR\0EWS01", 9), CodeBlock::structure, {"\\x00"});
}

TEST(Codes, CodeErrorIsADataError) {
  try {
    parse_code("SHRDEZS00");
    FAIL();
  } catch (const DataError& e) {
    EXPECT_EQ(e.code(), ExitCode::data);
  }
  EXPECT_FALSE(is_valid_code("shrdezs01"));
  EXPECT_EQ(to_string(CodeBlock::component), "component");
}

TEST(Codes, ValidateStructWithWrongSizes) {
  ComponentCode c{"DHH", 'R', "DE", "WS", 1};
  try {
    validate_code(c);
    FAIL();
  } catch (const CodeError& e) {
    EXPECT_EQ(e.block(), CodeBlock::whole);
  }
}
