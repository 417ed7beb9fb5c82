// `jishou synth`: synthetic surveyed buildings (one, the Gate of Supreme Harmony preset, or a complex).
#include <fmt/format.h>
#include <oneapi/tbb/task_arena.h>

#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>

#include "detection/imaging_module.hpp"
#include "library/cpus.hpp"
#include "library/atomic_file.hpp"
#include "library/error.hpp"
#include "synth/synth.hpp"
#include "tools/command_registry.hpp"
#include "tools/library_choice.hpp"

namespace jishou::cli {
namespace {

struct SynthOptions {
  std::string out, library, roof_type = "DG", preset, id, survey = "uav";
  double spacing = 0.03, size_grade = 0, site_yaw = std::numeric_limits<double>::quiet_NaN();
  bool no_clutter = false;
  int grade = -1, complex = 0, threads = 0, false_positives = 2;
  std::uint64_t seed = 1;
  bool no_tile_ends = false, json = false, perfect = false, photos = false, force = false;
};

nlohmann::json report_json(const SynthReport& r) {
  nlohmann::json j = {{"dir", r.dir.string()}, {"components", r.components}, {"detections", r.detections}, {"points", r.points}};
  if (r.photos) j["photos"] = r.photos, j["image_boxes"] = r.image_boxes;
  return j;
}

void run(const SynthOptions& o) {
  refuse_non_empty_folder(o.out, o.force);  // never over a survey already there
  const Library lib = cli::open_library_or_starter(o.library);
  SynthSettings s;
  if (o.preset == "taihemen") s = gate_of_supreme_harmony();
  else if (!o.preset.empty()) throw UsageError(fmt::format("synth: unknown preset '{}' (known: taihemen)", o.preset));
  else {
    s.roof_type = o.roof_type;
    s.grade = o.grade >= 0 ? o.grade : default_grade(o.roof_type);
    s.seed = o.seed;
  }
  if (!o.id.empty()) s.id = o.id;
  s.tile_ends = !o.no_tile_ends;
  s.false_positives = o.false_positives;
  s.photos = o.photos;
  if (s.photos) (void)imaging();  // photos are JPEGs: a broken install fails before anything is written
  s.survey = o.survey;
  s.survey_spacing = o.spacing;
  s.size_grade = o.size_grade;
  s.site_yaw_deg = o.site_yaw;
  s.clutter = !o.no_clutter;
  if (o.perfect) s.miss_rate = s.low_confidence_rate = s.wrong_class_rate = 0;
  tbb::task_arena arena(o.threads > 0 ? o.threads : granted_cpus());
  nlohmann::json out;
  arena.execute([&] {
    if (o.complex > 0) {
      const ComplexReport rep = synth_complex(lib, o.complex, o.seed, o.out, s);
      out["manifest"] = rep.manifest.string();
      out["buildings"] = nlohmann::json::array();
      for (const auto& b : rep.buildings) out["buildings"].push_back(report_json(b));
    } else {
      out = report_json(synth_building(lib, s, o.out));
    }
  });
  if (o.json) std::cout << out.dump(1) << "\n";
  else if (o.complex > 0)
    std::cout << fmt::format("complex of {} buildings: {}\n", out["buildings"].size(), out["manifest"].get<std::string>());
  else
    std::cout << fmt::format("{}: {} components, {} detections, {} points{}\n", o.out, out["components"].get<int>(),
                             out["detections"].get<int>(), out["points"].get<long>(),
                             o.photos ? fmt::format(", {} photos with {} image boxes", out["photos"].get<int>(),
                                                    out["image_boxes"].get<int>())
                                      : "");
}

void setup(CLI::App& app, int&) {
  auto o = std::make_shared<SynthOptions>();
  auto* sub = app.add_subcommand("synth", "Make a synthetic surveyed building (or a complex) with truth and detections");
  sub->add_option("--out", o->out, "Output folder (the building folder, or the complex folder)")->required();
  auto* roof = sub->add_option("--roof-type", o->roof_type, "Roof type: DH DG DP SH SA SP SO SG SF");
  auto* grade = sub->add_option("--grade", o->grade, "Zou shou behind the immortal on each beast ridge (odd, ≤ 9; 10 on DH)");
  auto* preset = sub->add_option("--preset", o->preset, "A preset building: taihemen (Gate of Supreme Harmony, DG, 7 beasts, 58 components)");
  auto* complex = sub->add_option("--complex", o->complex, "Make a complex of N buildings of mixed types (DIR/complex.toml)");
  auto* seed = sub->add_option("--seed", o->seed, "Random seed (not with --preset: the preset fixes its own)");
  auto* id = sub->add_option("--id", o->id, "Building id (folder name in truth.json; default: building, or the preset's)");
  // A preset fixes its building (type, grade, seed) and is one building; a complex mixes types and
  // grades and names its buildings. Options they would ignore are refused, not dropped silently.
  preset->excludes(complex)->excludes(roof)->excludes(grade)->excludes(seed);
  complex->excludes(roof)->excludes(grade)->excludes(id);
  sub->add_option("--library", o->library, "Library folder (default: the starter library)");
  sub->add_option("--false-positives", o->false_positives, "False detections per building")->check(CLI::Range(0, 50));
  sub->add_option("--survey", o->survey,
                  "uav: flight lines and ground stations like a real survey (default); close: also three close views of "
                  "every component (denser than any survey)")->check(CLI::IsMember({"uav", "close"}));
  sub->add_option("--spacing", o->spacing, "uav survey: mean point spacing on a level roof in metres (default 0.03)")
      ->check(CLI::Range(0.01, 0.1));
  sub->add_option("--size-grade", o->size_grade, "The building's component scale (样), 0.5..2 (default: drawn in 0.85..1.25)")
      ->check(CLI::Range(0.5, 2.0));
  sub->add_option("--site-yaw", o->site_yaw, "The building's heading on the survey grid in degrees (default: drawn)")
      ->check(CLI::Range(-360.0, 360.0));
  sub->add_flag("--no-clutter", o->no_clutter, "Leave out the trees and the grass on the tiles");
  sub->add_flag("--no-tile-ends", o->no_tile_ends, "Leave out the round tile ends along the eaves");
  sub->add_flag("--force", o->force, "Write into a non-empty --out (over the files of the same names there)");
  sub->add_flag("--photos", o->photos, "Also render photos with COLMAP poses and image boxes (the run then uses them)");
  sub->add_flag("--perfect-detector", o->perfect, "No misses, low confidences or wrong classes (false positives stay)");
  sub->add_option("--threads", o->threads, "Threads (default: the CPUs granted)")->check(CLI::Range(1, 4096));
  sub->add_flag("--json", o->json, "Print what was written as JSON");
  sub->footer(example("jishou synth --preset taihemen --out taihemen\n  jishou synth --preset taihemen --photos --out taihemen-photos\n  jishou synth --complex 20 --seed 7 --out site"));
  sub->callback([o] { run(*o); });
}

}  // namespace
}  // namespace jishou::cli

JISHOU_REGISTER_COMMAND(300, jishou::cli::setup);
