#include "synth/truth_scoring.hpp"
#include "library/json_io.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string>

#include "library/atomic_file.hpp"
#include "library/catalogue.hpp"

namespace jishou {
using Eigen::Vector3d;

namespace {

Vector3d apply(const Eigen::Matrix4d& T, const Vector3d& v) {
  return T.topLeftCorner<3, 3>() * v + T.topRightCorner<3, 1>();
}

class TruthScorer final : public OutcomeScorer {
 public:
  explicit TruthScorer(std::filesystem::path file) : file_(std::move(file)), truth_(read_truth(file_)) {}
  nlohmann::ordered_json accuracy(const std::vector<ComponentOutcome>& comps, const MeshLookup& mesh) const override {
    return accuracy_against_truth(truth_, comps, mesh);
  }
  nlohmann::ordered_json photos(const nlohmann::ordered_json& report, const std::vector<Detection>& detections,
                                const std::vector<ComponentOutcome>& outcomes, const Library& lib,
                                const MeshLookup& mesh) const override {
    return photo_truth(file_, truth_, report, detections, outcomes, lib, mesh);
  }

 private:
  std::filesystem::path file_;
  std::vector<TruthComponent> truth_;
};

}  // namespace

nlohmann::ordered_json accuracy_against_truth(const std::vector<TruthComponent>& truth,
                                              const std::vector<ComponentOutcome>& comps, const MeshLookup& mesh) {
  const double tol = lod_tolerance_m(300);
  std::vector<bool> matched(truth.size(), false);
  int within = 0, misplaced = 0, false_placements = 0;
  nlohmann::json errors = nlohmann::json::array();
  nlohmann::json misplaced_ids = nlohmann::json::array(), false_ids = nlohmann::json::array();
  nlohmann::ordered_json error_of = nlohmann::ordered_json::object();  // detection → its error (m)
  for (const auto& c : comps) {
    if (c.status != ComponentStatus::placed) continue;
    const Mesh& m = mesh(c.code);
    double best = 1e300;
    std::size_t best_i = truth.size();
    double nearest = 1e300;
    const Vector3d pc = c.T.topRightCorner<3, 1>();
    for (std::size_t i = 0; i < truth.size(); ++i) {
      nearest = std::min(nearest, (truth[i].T.topRightCorner<3, 1>() - pc).norm());
      if (matched[i] || truth[i].code != c.code) continue;
      const Eigen::Matrix4d D = c.T - truth[i].T;
      double sum = 0;
      const std::size_t step = std::max<std::size_t>(1, m.vertices.size() / 2000);
      std::size_t n = 0;
      for (std::size_t v = 0; v < m.vertices.size(); v += step, ++n) sum += apply(D, m.vertex(v)).squaredNorm();
      const double err = std::sqrt(sum / double(std::max<std::size_t>(1, n)));
      if (err < best) best = err, best_i = i;
    }
    if (best_i < truth.size() && best <= tol) {
      matched[best_i] = true;
      ++within;
      errors.push_back(best);
      error_of[c.detection] = best;
    } else if (nearest < 0.5) {
      ++misplaced;
      misplaced_ids.push_back(c.detection);
    } else {
      ++false_placements;
      false_ids.push_back(c.detection);
    }
  }
  const int missed = int(std::count(matched.begin(), matched.end(), false));
  // Each truth component not placed within tolerance, with the detection nearest to it (if any
  // within 0.5 m) and what became of it.
  nlohmann::json missed_list = nlohmann::json::array();
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (matched[i]) continue;
    nlohmann::json m;
    m["truth_index"] = i;
    m["code"] = truth[i].code;
    const Vector3d pt = truth[i].T.topRightCorner<3, 1>();
    const ComponentOutcome* near = nullptr;
    double dmin = 0.5;
    for (const auto& c : comps)
      if (c.has_pose && (c.T.topRightCorner<3, 1>() - pt).norm() < dmin) dmin = (c.T.topRightCorner<3, 1>() - pt).norm(), near = &c;
    if (near) m["nearest_detection"] = near->detection, m["status"] = to_string(near->status), m["placed_code"] = near->code;
    missed_list.push_back(m);
  }
  nlohmann::ordered_json j;
  j["truth_components"] = truth.size();
  j["placed_within_lod300"] = within;
  j["misplaced"] = misplaced;
  j["false_placements"] = false_placements;
  j["missed"] = missed;
  j["fraction_within_lod300"] = truth.empty() ? 0.0 : double(within) / double(truth.size());
  std::vector<double> e = errors.get<std::vector<double>>();
  std::sort(e.begin(), e.end());
  j["median_error_m"] = e.empty() ? 0.0 : e[e.size() / 2];
  j["placed_errors_m"] = error_of;
  j["misplaced_detections"] = misplaced_ids;
  j["false_placement_detections"] = false_ids;
  j["missed_components"] = missed_list;
  return j;
}

nlohmann::ordered_json photo_truth(const std::filesystem::path& truth_file, const std::vector<TruthComponent>& truth,
                                   const nlohmann::ordered_json& report, const std::vector<Detection>& detections,
                                   const std::vector<ComponentOutcome>& outcomes, const Library& lib,
                                   const MeshLookup& mesh) {
  if (truth.empty()) return nullptr;
  std::map<std::string, const ComponentOutcome*> by_id;
  for (const auto& o : outcomes) by_id[o.detection] = &o;
  // The true components' centres (centre of the template's box, placed by T).
  std::vector<Vector3d> centre(truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const Mesh& m = mesh(truth[i].code);
    const auto [lo, hi] = m.local_bounds();
    const Vector3d c = m.origin + 0.5 * (lo + hi).cast<double>();
    centre[i] = truth[i].T.topLeftCorner<3, 3>() * c + truth[i].T.topRightCorner<3, 1>();
  }
  std::set<std::string> classes;
  for (const auto& c : report["classes"]) classes.insert(c.get<std::string>());
  int boxed_classes = 0, covered = 0, empty_regions = 0, placed_matched = 0, wrong_placed = 0, wrong_with_true_in_top = 0;
  std::vector<bool> cov(truth.size(), false);
  for (std::size_t k = 0; k < detections.size(); ++k) {
    const Detection& d = detections[k];
    int best = -1;
    double best_dist = 1e300;
    const Vector3d mid = 0.5 * (d.region.lo + d.region.hi);
    for (std::size_t i = 0; i < truth.size(); ++i)
      if ((centre[i].array() >= d.region.lo.array()).all() && (centre[i].array() <= d.region.hi.array()).all()) {
        cov[i] = true;
        if ((centre[i] - mid).norm() < best_dist) best_dist = (centre[i] - mid).norm(), best = int(i);
      }
    if (best < 0) {
      ++empty_regions;
      continue;
    }
    auto it = by_id.find(d.id);
    if (it == by_id.end() || it->second->status != ComponentStatus::placed) continue;
    ++placed_matched;
    const std::string& true_cls = truth[std::size_t(best)].cls;
    std::set<std::string> top{d.code.empty() ? d.label : detector_label(lib, d.code)};
    for (const auto& a : d.alternatives) top.insert(a.code.empty() ? a.label : detector_label(lib, a.code));
    if (it->second->cls != true_cls) {
      ++wrong_placed;
      if (top.count(true_cls)) ++wrong_with_true_in_top;
    }
  }
  for (std::size_t i = 0; i < truth.size(); ++i)
    if (classes.count(truth[i].cls)) {
      ++boxed_classes;
      covered += cov[i] ? 1 : 0;
    }
  nlohmann::ordered_json t;
  t["truth_components_of_box_classes"] = boxed_classes;
  t["covered_by_a_region"] = covered;
  t["regions_without_truth"] = empty_regions;
  t["placed_on_truth"] = placed_matched;
  t["placed_wrong_class"] = wrong_placed;
  t["placed_wrong_class_true_in_top3"] = wrong_with_true_in_top;
  // The exact goals, when truth.json maps the boxes to their components.
  nlohmann::json tj = read_json_file(truth_file);
  if (tj.contains("image_boxes") && tj["image_boxes"].is_array() && tj["image_boxes"].size() == report["boxes"].get<std::size_t>()) {
    const std::vector<int> box_truth = tj["image_boxes"].get<std::vector<int>>();
    std::map<std::size_t, std::size_t> det_of_box;
    for (std::size_t d = 0; d < report["detections"].size(); ++d)
      for (const auto& x : report["detections"][d]["boxes"]) det_of_box[x.get<std::size_t>()] = d;
    std::map<int, std::map<std::size_t, int>> votes;
    std::set<int> boxed;
    for (std::size_t x = 0; x < box_truth.size(); ++x) {
      if (box_truth[x] < 0 || box_truth[x] >= int(truth.size())) continue;
      boxed.insert(box_truth[x]);
      if (det_of_box.count(x)) ++votes[box_truth[x]][det_of_box[x]];
    }
    int contained = 0, placed = 0, wrong_top3 = 0;
    for (int ti : boxed) {
      if (!votes.count(ti)) continue;
      std::size_t best = 0;
      int most = -1;
      for (const auto& [d, n] : votes[ti])
        if (n > most) most = n, best = d;
      const auto& dj = report["detections"][best];
      const Vector3d& c = centre[std::size_t(ti)];
      bool in = true;
      for (int a = 0; a < 3; ++a) in = in && c(a) >= dj["min"][a].get<double>() && c(a) <= dj["max"][a].get<double>();
      contained += in ? 1 : 0;
      auto it = by_id.find(dj["id"].get<std::string>());
      if (it == by_id.end() || it->second->status != ComponentStatus::placed) continue;
      ++placed;
      std::set<std::string> top;
      for (const auto& r : dj["ranked"]) top.insert(r[0].get<std::string>());
      const std::string& tc = truth[std::size_t(ti)].cls;
      if (it->second->cls != tc && top.count(tc)) ++wrong_top3;
    }
    t["goals"] = {{"boxed_components", boxed.size()},
                  {"region_contains_true_component", contained},
                  {"fraction_contained", boxed.empty() ? 0.0 : double(contained) / double(boxed.size())},
                  {"placed", placed},
                  {"wrong_type_placed_true_in_top3", wrong_top3}};
  }
  return t;
}

std::shared_ptr<const OutcomeScorer> truth_scorer(const std::filesystem::path& truth_file) {
  return std::make_shared<TruthScorer>(truth_file);
}

OutcomeScorerFactory truth_scorer_factory() {
  return [](const std::filesystem::path& f) { return truth_scorer(f); };
}

}  // namespace jishou
