// Library-wide rules as data: beasts and ridge row, count rule, detector classes, LoD tolerances,
// proportion rules (seed's Table 3).
#include <fmt/format.h>

#include <cmath>
#include <iterator>
#include <limits>

#include "library/catalogue.hpp"
#include "library/error.hpp"

namespace jishou {
namespace {

constexpr BeastInfo kRow[] = {
    {Beast::immortal, "immortal riding a phoenix", "xianren", "仙人"},
    {Beast::dragon, "dragon", "long", "龙"},
    {Beast::phoenix, "phoenix", "feng", "凤"},
    {Beast::lion, "lion", "shizi", "狮子"},
    {Beast::tian_ma, "heavenly horse", "tianma", "天马"},
    {Beast::hai_ma, "sea horse", "haima", "海马"},
    {Beast::suan_ni, "suan ni (lion-like beast)", "suanni", "狻猊"},
    {Beast::xia_yu, "xia yu (sea fish beast)", "xiayu", "狎鱼"},
    {Beast::xie_zhi, "xie zhi (one-horned beast)", "xiezhi", "獬豸"},
    {Beast::dou_niu, "dou niu (horned dragon-fish)", "douniu", "斗牛"},
    {Beast::xing_shi, "xing shi (winged monkey-faced figure)", "xingshi", "行什"},
};

constexpr DetectorClass kDetector[] = {
    {0, "xianren", "仙人", Category::zou_shou, Beast::immortal},
    {1, "long", "龙", Category::zou_shou, Beast::dragon},
    {2, "feng", "凤", Category::zou_shou, Beast::phoenix},
    {3, "shizi", "狮子", Category::zou_shou, Beast::lion},
    {4, "haima", "海马", Category::zou_shou, Beast::hai_ma},
    {5, "tianma", "天马", Category::zou_shou, Beast::tian_ma},
    {6, "xiayu", "狎鱼", Category::zou_shou, Beast::xia_yu},
    {7, "suanni", "狻猊", Category::zou_shou, Beast::suan_ni},
    {8, "xiezhi", "獬豸", Category::zou_shou, Beast::xie_zhi},
    {9, "douniu", "斗牛", Category::zou_shou, Beast::dou_niu},
    {10, "hangshi", "行什", Category::zou_shou, Beast::xing_shi},
    {11, "chuishou", "垂兽", Category::chui_shou, Beast::none},
    {12, "wenshou", "吻兽", Category::wen_shou, Beast::none},
    {13, "taoshou", "套兽", Category::tao_shou, Beast::none},
};

// LoD 300 is 0.02 m here (the project brief's acceptance tolerance; the seed lists 0.01 m).
constexpr LodTolerance kLod[] = {{100, 0.05}, {200, 0.02}, {300, 0.02}, {400, 0.01}, {500, 0.005}};

constexpr ProportionRule kRules[] = {
    {"chui_shou", Category::chui_shou, "width:height = 1-1.2 : 1 (width along x, height along z)", 1,
     {{Extent::x, Extent::z, 1.0, 1.2}, {}}},
    {"tao_shou", Category::tao_shou,
     "height:length = 1 : 1.4 and thickness = height (length along x, thickness along y, height along z)", 2,
     {{Extent::x, Extent::z, 1.4, 1.4}, {Extent::y, Extent::z, 1.0, 1.0}}},
    {"wen_shou", Category::wen_shou, "width:height = 7 : 10 (width along x, height along z)", 1,
     {{Extent::x, Extent::z, 0.7, 0.7}, {}}},
    {"zou_shou", Category::zou_shou, "width:height = 4-6 : 10 (width along x, height along z)", 1,
     {{Extent::x, Extent::z, 0.4, 0.6}, {}}},
    {"none", Category::other, "no proportion rule", 0, {{}, {}}},
};

const char* extent_name(Extent e) {
  switch (e) {
    case Extent::x: return "x";
    case Extent::y: return "y";
    case Extent::z: return "z";
  }
  return "?";
}

}  // namespace

std::string_view to_string(Category c) {
  switch (c) {
    case Category::wen_shou: return "wen_shou";
    case Category::zou_shou: return "zou_shou";
    case Category::chui_shou: return "chui_shou";
    case Category::tao_shou: return "tao_shou";
    case Category::other: return "other";
  }
  return "other";
}

std::optional<Category> category_from_string(std::string_view s) {
  for (Category c : {Category::wen_shou, Category::zou_shou, Category::chui_shou, Category::tao_shou, Category::other})
    if (to_string(c) == s) return c;
  return std::nullopt;
}

std::string_view to_string(Beast b) {
  switch (b) {
    case Beast::none: return "none";
    case Beast::immortal: return "immortal";
    case Beast::dragon: return "dragon";
    case Beast::phoenix: return "phoenix";
    case Beast::lion: return "lion";
    case Beast::tian_ma: return "tian_ma";
    case Beast::hai_ma: return "hai_ma";
    case Beast::suan_ni: return "suan_ni";
    case Beast::xia_yu: return "xia_yu";
    case Beast::xie_zhi: return "xie_zhi";
    case Beast::dou_niu: return "dou_niu";
    case Beast::xing_shi: return "xing_shi";
  }
  return "none";
}

std::optional<Beast> beast_from_string(std::string_view s) {
  if (s == "none") return Beast::none;
  for (const auto& b : kRow)
    if (to_string(b.beast) == s) return b.beast;
  return std::nullopt;
}

Category category_for_code(const ComponentCode& code) {
  if (code.part == 'R' && code.structure == "DE") {
    if (code.component == "WS") return Category::wen_shou;
    if (code.component == "ZS") return Category::zou_shou;
    if (code.component == "CS") return Category::chui_shou;
    if (code.component == "TS") return Category::tao_shou;
  }
  return Category::other;
}

std::span<const BeastInfo> ridge_row_order() { return {kRow, std::size(kRow)}; }

const BeastInfo& beast_info(Beast b) {
  for (const auto& info : kRow)
    if (info.beast == b) return info;
  throw UsageError("beast_info: 'none' is not a ridge beast");
}

RuleCheck check_ridge_count(std::string_view roof_type, int n) {
  RuleCheck r;
  auto fail = [&](std::string why) {
    r.ok = false;
    r.reasons.push_back(std::move(why));
  };
  if (n < 1) fail(fmt::format("{} beasts behind the immortal: a row has at least 1", n));
  if (n > 10) fail(fmt::format("{} beasts behind the immortal: at most 10 (10 only on a DH roof)", n));
  if (n == 10 && roof_type != "DH")
    fail(fmt::format("10 beasts only on the highest-rank double-eave hip roof DH, not on {}", roof_type));
  if (n >= 1 && n <= 9 && n % 2 == 0) fail(fmt::format("{} beasts behind the immortal: the count must be odd", n));
  return r;
}

RuleCheck check_ridge_row(std::string_view roof_type, std::span<const Beast> row) {
  RuleCheck r;
  if (row.empty() || row[0] != Beast::immortal) {
    r.ok = false;
    r.reasons.push_back("the row must start with the immortal (xianren)");
  }
  const std::size_t start = (!row.empty() && row[0] == Beast::immortal) ? 1 : 0;
  for (std::size_t i = start; i < row.size(); ++i) {
    const std::size_t slot = i - start + 1;  // index in the row order after the immortal
    if (slot >= std::size(kRow)) break;
    if (row[i] != kRow[slot].beast) {
      r.ok = false;
      r.reasons.push_back(fmt::format("position {} holds {}, the row order wants {}", i + 1, to_string(row[i]),
                                      to_string(kRow[slot].beast)));
    }
  }
  RuleCheck count = check_ridge_count(roof_type, int(row.size() - start));
  if (!count.ok) {
    r.ok = false;
    r.reasons.insert(r.reasons.end(), count.reasons.begin(), count.reasons.end());
  }
  return r;
}

std::span<const char* const> slot_component_names() {
  static const char* const names[] = {"goutou", "dishui", "baoding"};
  return names;
}

std::span<const DetectorClass> detector_classes() { return {kDetector, std::size(kDetector)}; }

std::span<const LodTolerance> lod_tolerance_table() { return {kLod, std::size(kLod)}; }

double lod_tolerance_m(int lod) {
  for (const auto& l : kLod)
    if (l.lod == lod) return l.tolerance_m;
  throw DataError(fmt::format("LoD {} is not one of 100 200 300 400 500", lod));
}

std::span<const ProportionRule> proportion_rules() { return {kRules, std::size(kRules)}; }

const ProportionRule& proportion_rule_for(Category c) {
  for (const auto& r : kRules)
    if (r.category == c) return r;
  return kRules[std::size(kRules) - 1];
}

const ProportionRule* find_proportion_rule(std::string_view id) {
  for (const auto& r : kRules)
    if (id == r.id) return &r;
  return nullptr;
}

RuleCheck check_proportions(const ProportionRule& rule, const Mesh& mesh) {
  RuleCheck r;
  const auto [lo, hi] = mesh.local_bounds();
  const Eigen::Vector3d ext = (hi - lo).cast<double>();
  for (int t = 0; t < rule.term_count; ++t) {
    const ProportionTerm& term = rule.terms[t];
    const double num = ext[int(term.numerator)], den = ext[int(term.denominator)];
    const double ratio = den > 0 ? num / den : std::numeric_limits<double>::infinity();
    const double min_ok = term.min_ratio * (1 - kProportionTolerance);
    const double max_ok = term.max_ratio * (1 + kProportionTolerance);
    if (!(ratio >= min_ok && ratio <= max_ok)) {
      r.ok = false;
      r.reasons.push_back(fmt::format(
          "proportion rule {} ({}) broken: extent {}/{} = {:.4f}/{:.4f} m = {:.3f}, allowed {:.3f}-{:.3f} (+-{:.0f} %)",
          rule.id, rule.description, extent_name(term.numerator), extent_name(term.denominator), num, den, ratio,
          term.min_ratio, term.max_ratio, kProportionTolerance * 100));
    }
  }
  return r;
}

}  // namespace jishou
