// `jishou library`: the template library (init, list, show, validate, import, export).
#include <fmt/format.h>

#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "library/catalogue.hpp"
#include "library/error.hpp"
#include "library/log.hpp"
#include "library/mesh_io.hpp"
#include "synth/starter_library.hpp"
#include "tools/command_registry.hpp"
#include "tools/library_choice.hpp"

namespace {
namespace fs = std::filesystem;
using namespace jishou;
using ojson = nlohmann::ordered_json;

struct LibraryOption {
  std::string dir;
  CLI::Option* opt = nullptr;
  void add(CLI::App* sub) {
    opt = sub->add_option("--library", dir, "Library folder (default: the starter library built into jishou)");
  }
  Library open() const { return cli::open_library_or_starter(opt->count() ? dir : std::string()); }
};

ojson names_json(const CodeName* n) {
  return {{"code", n->code}, {"english", n->english}, {"pinyin", n->pinyin}, {"hanzi", n->hanzi}};
}

void setup_init(CLI::App* lib) {
  auto dir = std::make_shared<std::string>();
  auto lib_dir = std::make_shared<std::string>();
  auto* sub = lib->add_subcommand("init", "Write the starter library (105 templates) into a new or empty folder");
  auto* pos = sub->add_option("DIR", *dir, "Folder to create (must be absent or empty)");
  auto* opt = sub->add_option("--library", *lib_dir, "Same as DIR");
  pos->excludes(opt);
  sub->footer(cli::example("jishou library init ./my-library"));
  sub->callback([dir, lib_dir] {
    const std::string target = dir->empty() ? *lib_dir : *dir;
    if (target.empty()) throw UsageError("library init needs the folder to write: jishou library init DIR");
    const Library l = write_starter_library(target);
    log_info("wrote {} templates to {}", l.entries.size(), target);
  });
}

void setup_list(CLI::App* lib) {
  auto opt = std::make_shared<LibraryOption>();
  auto json_out = std::make_shared<bool>(false);
  auto* sub = lib->add_subcommand("list", "List the templates of a library");
  opt->add(sub);
  sub->add_flag("--json", *json_out, "JSON array of the catalogue entries on stdout");
  sub->footer(cli::example("jishou library list --json"));
  sub->callback([opt, json_out] {
    const Library l = opt->open();
    if (*json_out) {
      ojson arr = ojson::array();
      for (const auto& e : l.entries) arr.push_back(entry_to_json(e));
      std::cout << arr.dump(2) << "\n";
      return;
    }
    std::cout << fmt::format("{:<10} {:<10} {:<9} {:>8}  {}\n", "code", "category", "beast", "size_m", "name");
    for (const auto& e : l.entries)
      std::cout << fmt::format("{:<10} {:<10} {:<9} {:>8.3f}  {} {}\n", e.code, to_string(e.category),
                               e.beast == Beast::none ? "-" : std::string(to_string(e.beast)), e.nominal_size_m,
                               e.names.english, e.names.hanzi);
  });
}

void setup_show(CLI::App* lib) {
  auto opt = std::make_shared<LibraryOption>();
  auto code = std::make_shared<std::string>();
  auto json_out = std::make_shared<bool>(false);
  auto* sub = lib->add_subcommand("show", "Show one template: catalogue entry, code blocks, mesh statistics");
  sub->add_option("CODE", *code, "Component code, e.g. DHRDEWS01")->required();
  opt->add(sub);
  sub->add_flag("--json", *json_out, "JSON object on stdout");
  sub->footer(cli::example("jishou library show DHRDEZS02 --json"));
  sub->callback([opt, code, json_out] {
    const ComponentCode parsed = parse_code(*code);
    const Library l = opt->open();
    const Entry* e = l.find(*code);
    if (!e) throw UsageError(fmt::format("no template {} in the library {}", *code, l.dir.string()));
    const Mesh m = load_mesh(l, *e);
    const auto [lo, hi] = m.local_bounds();
    const Eigen::Vector3d ext = (hi - lo).cast<double>();
    const CodeDescription d = describe_code(parsed);
    const RuleCheck rule = check_proportions(proportion_rule_for(e->category), m);
    ojson j = entry_to_json(*e);
    j["code_blocks"] = {{"roof_type", names_json(d.roof_type)}, {"part", names_json(d.part)},
                        {"structure", names_json(d.structure)}, {"component", names_json(d.component)},
                        {"flow", parsed.flow}};
    j["lod_tolerance_m"] = lod_tolerance_m(e->lod);
    j["mesh_stats"] = {{"vertices", m.vertices.size()}, {"triangles", m.faces.size()},
                       {"extent_m", {ext.x(), ext.y(), ext.z()}}, {"area_m2", m.area()}};
    j["proportion_check"] = {{"ok", rule.ok}, {"reasons", rule.reasons}};
    if (*json_out) {
      std::cout << j.dump(2) << "\n";
      return;
    }
    std::cout << fmt::format("{}  {} / {} / {}\n", e->code, e->names.english, e->names.pinyin, e->names.hanzi);
    std::cout << fmt::format("  roof type  {}  {} ({} {})\n", d.roof_type->code, d.roof_type->english, d.roof_type->pinyin,
                             d.roof_type->hanzi);
    std::cout << fmt::format("  part       {}   {} ({} {})\n", d.part->code, d.part->english, d.part->pinyin, d.part->hanzi);
    std::cout << fmt::format("  structure  {}  {} ({} {})\n", d.structure->code, d.structure->english,
                             d.structure->pinyin, d.structure->hanzi);
    std::cout << fmt::format("  component  {}  {} ({} {})\n", d.component->code, d.component->english,
                             d.component->pinyin, d.component->hanzi);
    std::cout << fmt::format("  flow       {:02d}\n", parsed.flow);
    std::cout << fmt::format("  category {}{}, LoD {} (tolerance {} m), nominal size {} m\n", to_string(e->category),
                             e->beast == Beast::none ? "" : " (" + std::string(to_string(e->beast)) + ")", e->lod,
                             lod_tolerance_m(e->lod), e->nominal_size_m);
    std::cout << fmt::format("  mesh {}: {} vertices, {} triangles, extent {:.3f} x {:.3f} x {:.3f} m\n", e->mesh,
                             m.vertices.size(), m.faces.size(), ext.x(), ext.y(), ext.z());
    std::cout << fmt::format("  proportion rule {}: {}\n", e->proportion_rule, rule.ok ? "holds" : rule.reasons.front());
    std::cout << fmt::format("  location: {}\n  function: {}\n  note: {}\n", e->location, e->function, e->cultural_note);
  });
}

void setup_validate(CLI::App* lib, int& exit_code) {
  auto opt = std::make_shared<LibraryOption>();
  auto json_out = std::make_shared<bool>(false);
  auto* sub = lib->add_subcommand(
      "validate", "Check a library: codes, duplicates, mesh paths, hashes, meshes, proportion rules (exit 65 if refused)");
  opt->add(sub);
  sub->add_flag("--json", *json_out, "JSON report on stdout");
  sub->footer(cli::example("jishou library validate --library ./my-library"));
  sub->callback([opt, json_out, &exit_code] {
    const fs::path dir = cli::library_dir_or_starter(opt->opt->count() ? opt->dir : std::string());
    const ValidationReport rep = validate_library(dir);
    if (*json_out) {
      ojson issues = ojson::array();
      for (const auto& i : rep.issues)
        issues.push_back({{"kind", to_string(i.kind)}, {"code", i.code}, {"message", i.message}});
      std::cout << ojson{{"library", dir.string()}, {"ok", rep.ok()}, {"entries_checked", rep.entries_checked},
                         {"issues", issues}}
                       .dump(2)
                << "\n";
    } else if (rep.ok()) {
      std::cout << fmt::format("ok: {} templates in {}\n", rep.entries_checked, dir.string());
    } else {
      for (const auto& i : rep.issues) std::cout << fmt::format("{}: {}\n", to_string(i.kind), i.message);
    }
    if (!rep.ok()) {
      log_error("{}: library refused: {} problem(s)", dir.string(), rep.issues.size());
      exit_code = int(ExitCode::data);
    }
  });
}

void setup_import(CLI::App* lib) {
  struct Args {
    LibraryOption lib;
    std::string mesh, code, beast, lod_text;
    int lod = 300;
    double size = 0;
    ImportSpec spec;
    CLI::Option *lod_opt = nullptr, *size_opt = nullptr, *beast_opt = nullptr;
  };
  auto a = std::make_shared<Args>();
  auto* sub = lib->add_subcommand("import", "Add a mesh (PLY, OBJ, STL, OFF, glTF/GLB) to a library under a new code");
  sub->add_option("MESH", a->mesh, "Mesh file (template frame: z up unless --up-axis, base at z = 0)")->required();
  sub->add_option("--code", a->spec.code, "Component code of the new template, e.g. SARDEZS12")->required();
  a->lib.add(sub);
  sub->add_option("--name-en", a->spec.names.english, "English name (default: the component's table name)");
  sub->add_option("--name-pinyin", a->spec.names.pinyin, "Pinyin name");
  sub->add_option("--name-hanzi", a->spec.names.hanzi, "Hanzi name");
  a->lod_opt = sub->add_option("--lod", a->lod, "LoD 100, 200, 300, 400 or 500 (default 300)");
  a->size_opt = sub->add_option("--nominal-size", a->size, "Largest extent in metres (default: measured)");
  a->beast_opt = sub->add_option("--beast", a->beast, "Zou shou beast: immortal dragon phoenix lion tian_ma hai_ma "
                                                      "suan_ni xia_yu xie_zhi dou_niu xing_shi");
  sub->add_option("--units", a->spec.units, "Units of the mesh file: m, cm or mm (default m)");
  sub->add_option("--up-axis", a->spec.up_axis, "Up axis of the mesh file: +z or +y (default +z)");
  sub->add_option("--location", a->spec.location, "Where on the roof it sits");
  sub->add_option("--function", a->spec.function, "What it does");
  sub->add_option("--note", a->spec.cultural_note, "Cultural note");
  sub->footer(cli::example("jishou library import lion.ply --code SARDEZS12 --beast lion --library ./my-library"));
  sub->callback([a] {
    if (!a->lib.opt->count())
      throw UsageError("import needs --library DIR (the built-in starter library is read-only)");
    if (a->lod_opt->count()) a->spec.lod = a->lod;
    if (a->size_opt->count()) a->spec.nominal_size_m = a->size;
    if (a->beast_opt->count()) {
      auto b = beast_from_string(a->beast);
      if (!b) throw UsageError(fmt::format("--beast '{}' is not one of immortal dragon phoenix lion tian_ma hai_ma "
                                           "suan_ni xia_yu xie_zhi dou_niu xing_shi", a->beast));
      a->spec.beast = *b;
    }
    const Entry e = import_template(a->lib.dir, a->mesh, a->spec);
    log_info("imported {} as {} ({} m, sha256 {})", a->mesh, e.code, e.nominal_size_m, e.sha256);
    std::cout << entry_to_json(e).dump(2) << "\n";
  });
}

void setup_export(CLI::App* lib) {
  auto opt = std::make_shared<LibraryOption>();
  auto code = std::make_shared<std::string>();
  auto format = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto* sub = lib->add_subcommand("export", "Write a template's mesh (metres, z up) as GLB or PLY");
  sub->add_option("CODE", *code, "Component code")->required();
  opt->add(sub);
  sub->add_option("--format", *format, "glb or ply (default: from the --out extension)");
  sub->add_option("--out", *out, "Output file")->required();
  sub->footer(cli::example("jishou library export DHRDEWS01 --format glb --out chiwen.glb"));
  sub->callback([opt, code, format, out] {
    parse_code(*code);
    std::string ext = fs::path(*out).extension().string();
    for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
    if (!format->empty() && *format != "glb" && *format != "ply")
      throw UsageError(fmt::format("--format '{}' is not one of glb ply", *format));
    const std::string fmt_name = format->empty() ? ext.substr(ext.empty() ? 0 : 1) : *format;
    if (fmt_name != "glb" && fmt_name != "ply")
      throw UsageError(fmt::format("--out '{}': give --format glb|ply or a .glb/.ply file name", *out));
    if (ext != "." + fmt_name)
      throw UsageError(fmt::format("--out '{}' must end in .{} for --format {}", *out, fmt_name, fmt_name));
    const Library l = opt->open();
    const Entry* e = l.find(*code);
    if (!e) throw UsageError(fmt::format("no template {} in the library {}", *code, l.dir.string()));
    write_mesh(*out, load_mesh(l, *e));
    log_info("wrote {} to {}", *code, *out);
  });
}

void setup(CLI::App& app, int& exit_code) {
  auto* lib = app.add_subcommand("library", "The template library: init, list, show, validate, import, export");
  lib->require_subcommand(1);
  lib->footer(cli::example("jishou library list"));
  setup_init(lib);
  setup_list(lib);
  setup_show(lib);
  setup_validate(lib, exit_code);
  setup_import(lib);
  setup_export(lib);
}

}  // namespace
JISHOU_REGISTER_COMMAND(100, setup);
