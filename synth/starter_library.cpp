// The starter library: the list of its templates (data), scaling each raw shape to its rule and
// size, writing the folder, and its cached copy.
#include "synth/starter_library.hpp"

#include <fmt/format.h>
#include <oneapi/tbb/parallel_for.h>
#include <unistd.h>

#include <atomic>
#include <cmath>

#include "library/cache_dir.hpp"
#include "library/error.hpp"
#include "library/log.hpp"
#include "library/mesh_io.hpp"
#include "library/sha256.hpp"
#include "synth/starter_shapes.hpp"

namespace jishou {
namespace fs = std::filesystem;
using starter::Shape;

namespace {

constexpr std::uint64_t kStarterSeed = 0x4A495348'4F550001ull;  // "JISHOU" + 1

// One template of the starter list.
struct Spec {
  Shape shape;
  Category category;
  Beast beast;
  const char* roof;
  const char* component;  // "RDEZS", "RTIGT", ...: part + structure + component
  int variant;            // 0-based within its shape
  double size_lo, size_hi;  // nominal size range (m)
  std::string english;
  const char* pinyin;
  const char* hanzi;
};

// Where, what for, and what it means, per kind of component.
struct Notes {
  const char* location;
  const char* function;
  const char* note;
};

Notes notes_for(Shape s) {
  switch (s) {
    case Shape::zou_shou:
      return {"in a row on the hip (chui ji) or corner (qiang ji) ridge, in front of the chui shou",
              "covers the iron nails that hold the lowest ridge tiles, keeping rain out of the nail holes",
              "the number of beasts shows the rank of the building"};
    case Shape::chui_shou:
      return {"on the hip ridge, dividing the beast section (shou qian) from the rear section (shou hou)",
              "anchors and covers the hip-ridge tiles so they cannot slide down the slope",
              "a horned dragon-headed guardian facing out over the eave corner"};
    case Shape::tao_shou:
      return {"on the end of the corner beam (zi jiao liang) under the eave corner",
              "sleeves over the beam end and keeps rain off its end grain",
              "a lion or dragon head, the lowest of the roof beasts"};
    case Shape::wen_shou:
      return {"at both ends of the main ridge (zheng ji)",
              "locks the ends of the main ridge and seals the joint of the two slopes against rain",
              "chiwen, a son of the dragon said to swallow the ridge and ward off fire; the sword handle pins it in place"};
    case Shape::gou_tou:
      return {"at the eave end of each cover-tile (tong wa) row",
              "closes the end of the cover-tile row and sheds water off the eave",
              "the round face (wa dang) carries a dragon, character or flower motif"};
    case Shape::di_shui:
      return {"at the eave end of each pan-tile (ban wa) gutter row",
              "its pointed lip drips rain clear of the eave and the walls",
              "drip tiles alternate with round tile ends along the eave"};
    case Shape::bao_ding:
      return {"at the apex of a pyramidal (cuan jian) roof",
              "gathers and covers the ridges and rafters meeting at the apex",
              "its shape (gourd, pearl, pagoda) marks the building's purpose"};
    case Shape::jian_ba:
      return {"inserted into the top of the wen shou", "pins the wen shou to the main ridge",
              "the sword is said to keep the chiwen from fleeing the ridge"};
    case Shape::bei_shou:
      return {"on the back of the wen shou", "covers the joint of the wen shou's parts",
              "a small dragon head watching over the ridge"};
    case Shape::ji_hua:
      return {"along the main ridge, between the ridge tiles", "ornaments the ridge and closes its top joints",
              "flower-and-scroll ridge tiles of palace and temple halls"};
    case Shape::wang_shou:
      return {"at the gable end of the main ridge, looking outwards",
              "closes the gable end of the ridge", "the gazing beast watches the outside of the compound"};
  }
  return {"", "", ""};
}

const char* beast_note(Beast b) {
  switch (b) {
    case Beast::immortal: return "the immortal riding a phoenix leads the row; nothing may pass beyond him";
    case Beast::dragon: return "emblem of the emperor, of power and of rain";
    case Beast::phoenix: return "emblem of the empress and of auspicious virtue";
    case Beast::lion: return "courage and the protection of the Buddhist law";
    case Beast::tian_ma: return "the heavenly horse: imperial majesty reaching the sky";
    case Beast::hai_ma: return "the sea horse: imperial majesty reaching the seas";
    case Beast::suan_ni: return "a lion-like beast fond of smoke and fire, a guard against fire";
    case Beast::xia_yu: return "a sea beast that raises clouds and rain, a guard against fire";
    case Beast::xie_zhi: return "the one-horned beast of justice that butts the guilty";
    case Beast::dou_niu: return "a horned dragon-fish that brings rain and wards off disaster";
    case Beast::xing_shi: return "the winged thunder figure with a vajra, against lightning; only on the Taihedian";
    case Beast::none: break;
  }
  return "";
}

std::vector<Spec> starter_specs() {
  std::vector<Spec> specs;
  // Zou shou: immortal and nine beasts in three variants (DH, DG, SA roofs, falling sizes);
  // xing shi only on DH roofs (the tenth beast), in two variants.
  const char* zs_roofs[] = {"DH", "DG", "SA"};
  const double zs_size[][2] = {{0.38, 0.5}, {0.28, 0.38}, {0.2, 0.28}};
  for (const BeastInfo& b : ridge_row_order()) {
    const int variants = b.beast == Beast::xing_shi ? 2 : 3;
    for (int v = 0; v < variants; ++v) {
      const int r = b.beast == Beast::xing_shi ? 0 : v;
      specs.push_back({Shape::zou_shou, Category::zou_shou, b.beast, zs_roofs[r], "RDEZS", v, zs_size[r][0],
                       zs_size[r][1] - (b.beast == Beast::xing_shi ? 0.02 * v : 0.0),
                       fmt::format("{} (zou shou), variant {}", b.english, v + 1), b.pinyin, b.hanzi});
    }
  }
  const char* cs_roofs[] = {"DH", "DG", "DP", "SH", "SA", "SP", "SO", "SG"};
  for (int v = 0; v < 16; ++v)
    specs.push_back({Shape::chui_shou, Category::chui_shou, Beast::none, cs_roofs[v % 8], "RDECS", v,
                     v % 8 < 3 ? 0.7 : 0.4, v % 8 < 3 ? 1.0 : 0.7, fmt::format("chui shou (hip-ridge beast), variant {}", v + 1),
                     "chuishou", "垂兽"});
  const char* ts_roofs[] = {"DH", "DG", "DP", "SH", "SA", "SP"};
  for (int v = 0; v < 12; ++v)
    specs.push_back({Shape::tao_shou, Category::tao_shou, Beast::none, ts_roofs[v % 6], "RDETS", v,
                     v % 6 < 3 ? 0.45 : 0.3, v % 6 < 3 ? 0.6 : 0.45,
                     fmt::format("tao shou (corner-beam cap beast), variant {}", v + 1), "taoshou", "套兽"});
  const char* ws_roofs[] = {"DH", "DG", "SH", "SA", "SO", "SG", "SF"};
  const double ws_size[][2] = {{2.8, 3.4}, {2.2, 2.8}, {2.0, 2.6}, {1.5, 2.2}, {1.0, 1.5}, {1.0, 1.4}, {1.0, 1.5}};
  for (int v = 0; v < 18; ++v)
    specs.push_back({Shape::wen_shou, Category::wen_shou, Beast::none, ws_roofs[v % 7], "RDEWS", v, ws_size[v % 7][0],
                     ws_size[v % 7][1], fmt::format("wen shou (chiwen), variant {}", v + 1), "wenshou", "吻兽"});
  const char* all_roofs[] = {"DH", "DG", "DP", "SH", "SA", "SP", "SO", "SG", "SF"};
  const char* motifs[] = {"coiled dragon", "shou character", "lotus", "beast face", "S scroll", "rings and dots",
                          "phoenix"};
  for (int v = 0; v < 7; ++v)
    specs.push_back({Shape::gou_tou, Category::other, Beast::none, all_roofs[v % 9], "RTIGT", v, 0.15, 0.2,
                     fmt::format("round tile end (gou tou), {} motif", motifs[v % 7]), "goutou", "勾头"});
  for (int v = 0; v < 7; ++v)
    specs.push_back({Shape::di_shui, Category::other, Beast::none, all_roofs[(v + 4) % 9], "RTIDS", v, 0.14, 0.2,
                     fmt::format("drip tile (di shui), {} motif", motifs[(v + 3) % 7]), "dishui", "滴水"});
  const char* finials[] = {"gourd", "pearl", "tiered pagoda", "lotus bud", "vase", "octagonal drum"};
  for (int v = 0; v < 6; ++v)
    specs.push_back({Shape::bao_ding, Category::other, Beast::none, v % 2 ? "SP" : "DP", "RDEDO", v, 0.6, 1.2,
                     fmt::format("finial (bao ding), {}", finials[v]), "baoding", "宝顶"});
  for (int v = 0; v < 2; ++v)
    specs.push_back({Shape::jian_ba, Category::other, Beast::none, v ? "SA" : "DH", "RDEDO", v, v ? 0.3 : 0.45,
                     v ? 0.4 : 0.6, fmt::format("sword handle (jian ba) of a wen shou, variant {}", v + 1), "jianba", "剑把"});
  for (int v = 0; v < 2; ++v)
    specs.push_back({Shape::bei_shou, Category::other, Beast::none, v ? "SH" : "DH", "RDEDO", v, 0.2, 0.4,
                     fmt::format("back beast (bei shou) of a wen shou, variant {}", v + 1), "beishou", "背兽"});
  for (int v = 0; v < 2; ++v)
    specs.push_back({Shape::ji_hua, Category::other, Beast::none, v ? "SF" : "SA", "RDEDO", v, 0.3, 0.5,
                     fmt::format("ridge flower tile (ji hua), variant {}", v + 1), "jihua", "脊花"});
  specs.push_back({Shape::wang_shou, Category::other, Beast::none, "SF", "RDEDO", 0, 0.3, 0.5,
                   "gazing beast (wang shou) of a gable ridge", "wangshou", "望兽"});
  return specs;
}

// Scales a raw shape to its proportion rule and nominal size: base at z = 0, centred in x and y.
Mesh finish(const shapes::Part& part, Category category, double nominal, CounterRng& rng) {
  Eigen::Vector3d lo = part.v[0], hi = part.v[0];
  for (const auto& p : part.v) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3d centre(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()), lo.z());
  Eigen::Vector3d ext = hi - lo;
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
  const ProportionRule& rule = proportion_rule_for(category);
  for (int t = 0; t < rule.term_count; ++t) {
    const ProportionTerm& term = rule.terms[t];
    const double ratio = term.min_ratio + (term.max_ratio - term.min_ratio) * rng.uniform();
    const int n = int(term.numerator), d = int(term.denominator);
    scale[n] = ratio * ext[d] / ext[n];
  }
  ext = ext.cwiseProduct(scale);
  scale *= nominal / ext.maxCoeff();
  Mesh m;
  m.vertices.reserve(part.v.size());
  for (const auto& p : part.v) m.vertices.push_back((p - centre).cwiseProduct(scale).cast<float>());
  m.faces = part.f;
  return m;
}

int counter_for(std::vector<std::pair<std::string, int>>& counters, const std::string& prefix) {
  for (auto& [p, n] : counters)
    if (p == prefix) return ++n;
  counters.emplace_back(prefix, 1);
  return 1;
}

fs::path unique_sibling(const fs::path& root, const std::string& tag) {
  static std::atomic<unsigned> n{0};
  return root / fmt::format(".{}.{}.{}.{}", kStarterVersion, tag, ::getpid(), n++);
}

}  // namespace

std::vector<StarterTemplate> generate_starter_templates() {
  const std::vector<Spec> specs = starter_specs();
  std::vector<StarterTemplate> out(specs.size());
  // Codes first (sequential: flow numbers count up per code prefix).
  std::vector<std::pair<std::string, int>> counters;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const Spec& s = specs[i];
    const std::string prefix = std::string(s.roof) + s.component;
    const std::string code = fmt::format("{}{:02d}", prefix, counter_for(counters, prefix));
    parse_code(code);  // a typo in the table above fails loudly here
    Entry& e = out[i].entry;
    e.code = code;
    e.names = {s.english, s.pinyin, s.hanzi};
    e.category = s.category;
    e.beast = s.beast;
    e.lod = 300;
    e.proportion_rule = proportion_rule_for(s.category).id;
    const Notes n = notes_for(s.shape);
    e.location = n.location;
    e.function = n.function;
    e.cultural_note = s.beast != Beast::none ? beast_note(s.beast) : n.note;
    e.mesh = "meshes/" + code + ".ply";
  }
  tbb::parallel_for(std::size_t(0), specs.size(), [&](std::size_t i) {
    const Spec& s = specs[i];
    CounterRng rng(kStarterSeed, i);
    const double nominal = std::round((s.size_lo + (s.size_hi - s.size_lo) * rng.uniform()) * 1000.0) / 1000.0;
    CounterRng shape_rng(kStarterSeed, 1000 + i);
    const shapes::Part part = starter::build_shape(s.shape, s.beast, s.variant, shape_rng);
    out[i].mesh = finish(part, s.category, nominal, rng);
    out[i].entry.nominal_size_m = nominal;
  });
  return out;
}

Library write_starter_library(const fs::path& dir) {
  if (fs::exists(dir) && (!fs::is_directory(dir) || !fs::is_empty(dir)))
    throw UsageError(dir.string() + ": not an empty folder (the starter library is written only into a new or empty folder)");
  fs::create_directories(dir / "meshes");
  std::vector<StarterTemplate> templates = generate_starter_templates();
  tbb::parallel_for(std::size_t(0), templates.size(), [&](std::size_t i) {
    StarterTemplate& t = templates[i];
    MeshWriteSettings ws;
    ws.comment = fmt::format("jishou {} template {}", kStarterVersion, t.entry.code);
    const fs::path file = dir / t.entry.mesh;
    write_mesh(file, t.mesh, ws);  // zero origin: float positions
    t.entry.sha256 = sha256_file_hex(file);
  });
  Library lib;
  lib.dir = dir;
  lib.name = std::string("jishou starter library (") + kStarterVersion + ")";
  lib.description =
      "Procedural templates of Ming and Qing roof decorative components: 16 chui shou, 12 tao shou, 18 wen shou, "
      "32 zou shou, 27 others. Metres, z up, base at z = 0, front towards +x.";
  for (auto& t : templates) lib.entries.push_back(std::move(t.entry));
  save_library(lib);
  return lib;
}

fs::path starter_cache_dir() { return cache_root() / kStarterVersion; }

Library starter_library() {
  const fs::path target = starter_cache_dir();
  const fs::path root = target.parent_path();
  if (fs::exists(target / kCatalogueFile)) {
    try {
      return load_library(target);
    } catch (const DataError& e) {
      log_warn("starter library cache {} is damaged ({}); rebuilding it", target.string(), e.what());
      const fs::path trash = unique_sibling(root, "broken");
      std::error_code ec;
      fs::rename(target, trash, ec);
      fs::remove_all(trash, ec);
    }
  }
  std::error_code ec;
  fs::create_directories(root, ec);
  if (ec) throw TemporaryFailure(root.string() + ": cannot create the cache folder: " + ec.message());
  const fs::path tmp = unique_sibling(root, "tmp");
  fs::remove_all(tmp, ec);
  log_info("materialising the starter library into {}", target.string());
  try {
    write_starter_library(tmp);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  fs::rename(tmp, target, ec);
  if (ec) {  // another process won the race: use its copy
    fs::remove_all(tmp, ec);
    if (!fs::exists(target / kCatalogueFile))
      throw TemporaryFailure(target.string() + ": cannot install the starter library cache");
  }
  return load_library(target);
}

}  // namespace jishou
