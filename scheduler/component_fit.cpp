#include "scheduler/component_fit.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "detection/crop.hpp"
#include "engine/registration.hpp"
#include "engine/sampling.hpp"
#include "library/random.hpp"
#include "roof/outward_heading.hpp"
#include "roof/ridge_run_in.hpp"
#include "scheduler/outputs.hpp"

namespace jishou {

namespace {

constexpr double kRunInMinReachM = 0.02;  // a ridge point's repeat lies within the survey spacing, and never closer than this (m)

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ull;
  return h;
}

int roof_rank(const std::string& rt) {
  const auto t = roof_type_table();
  for (std::size_t i = 0; i < t.size(); ++i)
    if (rt == t[i].code) return int(i);
  return 0;
}

// Per-axis scale freedom a rule leaves: one that fixes every ratio between the three extents (tao
// shou: length, thickness and height) lets an instance differ from its template only by the
// library's proportion tolerance; otherwise `fallback`. (A sleeve seen only from the front
// otherwise shortens along the beam.)
double aniso_bound_for(const ProportionRule& rule, double fallback) {
  if (rule.term_count < 2) return fallback;
  for (int t = 0; t < rule.term_count; ++t)
    if (rule.terms[t].min_ratio != rule.terms[t].max_ratio) return fallback;
  return std::min(fallback, kProportionTolerance);
}

// The template keeps its category's proportions (seed's Table 3): an accepted fit that distorts a
// ruled ratio by more than st.max_proportion_change is leaning on something else, so rejected.
void check_proportions(const Entry& e, double max_change, RegistrationResult& r) {
  const ProportionRule& rule = proportion_rule_for(e.category);
  for (int t = 0; t < rule.term_count && r.status == FitStatus::accepted; ++t) {
    const double change = r.scale(int(rule.terms[t].numerator)) / r.scale(int(rule.terms[t].denominator));
    if (std::abs(std::log(change)) > std::log(1 + max_change)) {
      r.status = FitStatus::rejected;
      r.reason = fmt::format("the fit changes the {} proportion ({}) by a factor {:.3f} (at most {:.0f} %)", rule.id,
                             rule.description, change, 100 * max_change);
    }
  }
}

// Wen, chui and zou shou stand level on their ridges (on a seat where the ridge slopes); tao shou
// pitch with the corner beam and tile ends hang with the eave.
bool stands_level(Category c) { return c == Category::wen_shou || c == Category::chui_shou || c == Category::zou_shou; }

// Components that face out of the roof at their spot (tile ends off the eave, zou shou and chui
// shou down the hip); a wen shou faces along its main ridge, a tao shou along its corner beam.
bool faces_off_the_roof(Category c) { return c == Category::other || c == Category::zou_shou || c == Category::chui_shou; }

// Scan points a fit of the category needs. A tile end (≈ 0.18 m, the smallest component) hangs on
// its eave facing out under its heading prior, seen face-on: 15 points place it (given, six
// complexes: 57 more within LoD 300 for 2 more near misses). A ridge beast seen from above trades
// its height against its scale and keeps the 30 (at 15: 64 more right but 17 more wrong).
double inliers_needed(Category c, const RunSettings& st) {
  return c == Category::other ? st.min_inliers_edge : AcceptanceSettings{}.min_inliers;
}

// Registers one candidate code into the crop with the run's priors (nominal scale, z up, the
// detection's region as location prior, `facing` as heading prior where there is one).
RegistrationResult fit_code(const std::string& code, const Detection& d, const Cloud& crop, double scan_spacing,
                            std::uint64_t seed, const RunSettings& st, const Library& lib, TemplateStore& store,
                            const FitPriors& priors, const std::optional<Eigen::Vector3d>& facing) {
  const Entry& e = *lib.find(code);
  const Mesh& m = store.mesh(code);
  RegistrationSettings rs;
  rs.seed = seed;
  rs.scale_prior = nominal_scale(e, m);
  rs.acceptance.tolerance_m = lod_tolerance_m(e.lod);
  rs.acceptance.min_inliers = inliers_needed(e.category, st);
  rs.up_axis = Eigen::Vector3d::UnitZ();
  rs.upright = st.upright_ridge_beasts && stands_level(e.category);
  rs.region = d.region.bounds(0);
  rs.region_slack = st.centre_slack_fraction;
  rs.facing = facing;
  // The run's priors (region, up axis, heading, then the building's grade and consistency checks)
  // decide among turned poses; the uniqueness test would call a sparse row beast's flat ties
  // ambiguous and place fewer right ones (roof_bench seed 5, given: 71.6 → 61.0 % within LoD 300).
  rs.uniqueness.enabled = false;
  rs.aniso_bound = aniso_bound_for(proportion_rule_for(e.category), rs.aniso_bound);
  rs.backend = store.backend();
  const double nominal = rs.scale_prior;
  if (priors.size_grade > 0) {  // the building's grade: a tight scale, per-axis within the same band
    rs.scale_prior = nominal * priors.size_grade;
    rs.scale.lo = 1 - priors.grade_band;
    rs.scale.hi = 1 + priors.grade_band;
    rs.aniso_bound = std::min(rs.aniso_bound, priors.grade_band);
  }
  auto model = store.model(code, density_bucket(scan_spacing, rs.scale_prior), st.seed);
  RegistrationResult r = register_template(*model, crop, rs);
  if (r.status == FitStatus::accepted) check_proportions(e, st.max_proportion_change, r);
  return r;
}

// The outcome's type and confidence before fitting: the most confident candidate (ties by code).
void take_top_candidate(const std::vector<Candidate>& cands, ComponentOutcome& o) {
  if (cands.empty()) return;
  const auto top = std::max_element(cands.begin(), cands.end(), [](const Candidate& x, const Candidate& y) {
    return x.confidence != y.confidence ? x.confidence < y.confidence : x.code > y.code;
  });
  o.code = top->code;
  o.confidence = top->confidence;
}

// The outcome after the rule: the kept fit, else the best rejected fit (most coverage) for the record.
void take_rule_outcome(const RuleOutcome& ro, const std::map<std::string, RegistrationResult>& results,
                       const std::vector<Candidate>& cands, const Library& lib, const RunSettings& st, ComponentOutcome& o) {
  o.tried = ro.tried;
  o.reason = ro.reason;
  const RegistrationResult* chosen = nullptr;
  if (ro.status == FitStatus::accepted) {
    o.status = ComponentStatus::placed;
    o.code = ro.code;
    chosen = &results.at(ro.code);
  } else {
    for (const auto& code : ro.tried) {
      const RegistrationResult& r = results.at(code);
      if (r.has_pose && (!chosen || r.quality.coverage > chosen->quality.coverage)) {
        chosen = &r;
        o.code = code;
      }
    }
    o.status = ro.tried.empty() ? ComponentStatus::skipped : ComponentStatus::rejected;
    // Data too sparse for the LoD, not a wrong fit: no tried type got enough supporting points.
    const double need = inliers_needed(lib.find(ro.tried.empty() ? o.code : ro.tried.front())->category, st);
    std::size_t most = 0;
    bool sparse = !ro.tried.empty();
    for (const auto& code : ro.tried) {
      const RegistrationResult& r = results.at(code);
      sparse = sparse && r.has_pose && double(r.quality.inliers) < need;
      most = std::max(most, r.quality.inliers);
    }
    if (sparse) {
      o.status = ComponentStatus::skipped;
      o.reason = fmt::format("too sparse for an LoD fit: at most {} scan points support any fit of the {} type(s) tried "
                             "(need {:.0f}); {}",
                             most, ro.tried.size(), need, ro.reason);
    }
  }
  for (const auto& c : cands)
    if (c.code == o.code) o.confidence = c.confidence;
  o.cls = detector_label(lib, o.code);
  if (chosen && chosen->has_pose) {
    o.has_pose = true;
    o.T = chosen->T;
    o.scale = chosen->scale;
    o.rms_m = chosen->quality.rms_m;
    o.coverage = chosen->quality.coverage;
  }
  o.lod = o.status == ComponentStatus::placed ? lod_reached(o.rms_m) : 0;
}

// A wen shou's mouth takes the main ridge: its crop without the ridge (and the slopes beside it)
// repeated along the ridge beyond the crop, so they neither drag the fit nor count in its RMS.
Cloud mask_ridge(const LoadedBuilding& b, const Detection& d, const RunSettings& st, double scan_spacing, const Cloud& crop,
                 std::size_t& masked) {
  const RidgeRunInSettings rs;
  const double reach = std::max(kRunInMinReachM, scan_spacing);
  const Cloud around = crop_region(*b.cloud, d.region, {st.crop_margin_fraction, st.crop_margin_m + rs.far_probe_m + reach});
  const auto [lo, hi] = crop.bounds();
  const RidgeRunIn ridge = find_ridge_run_in(crop, around, lo, hi, reach, rs);
  Cloud kept = without_ridge(crop, ridge);
  if (kept.size() < kMinCropPoints) return crop;
  masked = ridge.count;
  return kept;
}

}  // namespace

std::vector<Candidate> candidates_for(const Detection& d, const Library& lib, const std::string& roof, int grade,
                                      std::vector<std::string>& unknown) {
  std::map<std::string, Candidate> best;
  const auto row = ridge_row_order();
  auto keep = [&](const std::string& code, double conf, const std::string& type) {
    const Entry& e = *lib.find(code);
    if (grade > 0 && e.category == Category::zou_shou) {
      const auto at = std::find_if(row.begin(), row.end(), [&](const BeastInfo& b) { return b.beast == e.beast; });
      if (at != row.end() && at - row.begin() > grade) {
        unknown.push_back(fmt::format("{} (beast {} of the row on a grade-{} roof)", code, at - row.begin(), grade));
        return;
      }
    }
    auto it = best.find(code);
    if (it == best.end() || conf > it->second.confidence) best[code] = {code, conf, type};
  };
  auto add = [&](const std::string& code, const std::string& label, double conf) {
    if (!code.empty()) {
      if (!lib.find(code)) {
        unknown.push_back(code);
        return;
      }
      keep(code, conf, "");
      return;
    }
    const DetectorClass* dc = nullptr;
    for (const auto& c : detector_classes())
      if (label == c.label) dc = &c;
    std::map<int, std::vector<std::string>> by_distance;
    for (const Entry& e : lib.entries)
      if (dc ? e.category == dc->category && e.beast == dc->beast : e.category == Category::other && e.names.pinyin == label)
        by_distance[std::abs(roof_rank(e.code.substr(0, 2)) - roof_rank(roof))].push_back(e.code);
    if (by_distance.empty()) {
      unknown.push_back(label);
      return;
    }
    for (const auto& c : by_distance.begin()->second) keep(c, conf, label);
  };
  add(d.code, d.label, d.confidence);
  for (const auto& a : d.alternatives) add(a.code, a.label, a.confidence);
  std::vector<Candidate> out;
  for (const auto& [code, c] : best) out.push_back(c);
  return out;
}

ComponentOutcome fit_component(const LoadedBuilding& b, const Detection& d, int index, const RunSettings& st,
                               const Library& lib, TemplateStore& store, const FitPriors& priors) {
  ComponentOutcome o;
  o.index = index;
  o.detection = d.id;
  o.code = d.code;
  o.confidence = d.confidence;
  // A code the library lacks is never replaced by one of the detection's alternatives.
  if (!d.code.empty() && !lib.find(d.code)) {
    o.cls = d.label;
    o.reason = fmt::format("code {} is not in the library {} (not substituted by an alternative)", d.code, lib.dir.string());
    return o;
  }
  std::vector<std::string> unknown;
  const std::vector<Candidate> cands = candidates_for(d, lib, b.input.roof_type, b.input.grade, unknown);
  take_top_candidate(cands, o);
  o.cls = detector_label(lib, o.code);
  if (o.cls.empty()) o.cls = d.label;
  if (!b.cloud) {
    o.reason = "building not loaded: " + b.load_error;
    return o;
  }
  if (cands.empty()) {
    o.reason = fmt::format("no candidate template for the detected type ({})", fmt::join(unknown, ", "));
    return o;
  }
  Cloud crop = crop_region(*b.cloud, d.region, {st.crop_margin_fraction, st.crop_margin_m});
  o.crop_points = crop.size();
  if (crop.size() < kMinCropPoints) {
    o.reason = fmt::format("only {} scan points in the region (need {})", crop.size(), kMinCropPoints);
    return o;
  }
  const std::uint64_t seed = mix64(st.seed ^ fnv1a(b.input.id + "/" + d.id));
  const double scan_spacing = median_spacing(crop, kSpacingQueries, seed);
  const Category category = lib.find(o.code)->category;  // the top candidate's (a detection's types share it)
  std::size_t ridge_masked = 0;
  if (st.mask_ridge_run_in && category == Category::wen_shou) crop = mask_ridge(b, d, st, scan_spacing, crop, ridge_masked);
  // A component at a roof's edge with no heading given faces out of the roof beside it: a tile end
  // off its eave (else its half turn, the disc seen and the tube behind it not, fits nearly as
  // well), a zou shou or chui shou down its hip (a sparse beast otherwise settles turned).
  std::optional<Eigen::Vector3d> facing = d.facing;
  if (!facing && faces_off_the_roof(category)) {
    const auto [lo, hi] = d.region.bounds(0);
    facing = outward_heading(*b.cloud, (lo + hi) / 2);
  }
  std::map<std::string, RegistrationResult> results;
  auto fit = [&](const std::string& code) -> TypeFit {
    const RegistrationResult& r = results[code] = fit_code(code, d, crop, scan_spacing, seed, st, lib, store, priors, facing);
    // Among passing types, the one whose template surface the scan supports best: a smaller
    // template sitting inside a bigger component has the lower RMS but leaves its own parts bare.
    return {{r.status, r.reason}, 1.0 - r.quality.coverage};
  };
  const RuleOutcome ro = apply_confidence_rule(cands, st.rule, fit);
  take_rule_outcome(ro, results, cands, lib, st, o);
  if (ridge_masked) o.reason += fmt::format(" ({} points of the ridge running into it masked)", ridge_masked);
  return o;
}

}  // namespace jishou
