// Coarse registration: SAC-IA (Rusu et al. 2009) with scale. Each hypothesis draws three scan
// samples at least a minimum distance apart, pairs each with one of its k most similar template
// features, rejects cheaply on edge-length ratios, fits a similarity (Umeyama) and is scored by the
// seed's Huber penalty (Eq. 2–3) of template→scan nearest distances. Hypothesis h draws from
// CounterRng(seed, h) and batches are reduced in index order: bit-identical at any thread count.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <utility>
#include <span>
#include <vector>

#include "engine/feature_match.hpp"
#include "engine/similarity.hpp"

namespace jishou {

class KdTree;
class PoseScorer;

struct SacIaSettings {
  std::uint64_t seed = 1;          // the random stream (printed in reports)
  int min_hypotheses = 1000;       // never stop before this many
  int max_hypotheses = 100000;     // iteration cap (drawn; most are prerejected cheaply)
  int batch = 512;                 // hypotheses evaluated in parallel between stop checks
  double confidence = 0.999;       // early stop when P(missed an all-inlier sample) < 1 − confidence
  double min_sample_distance = 0.05;  // m: scan samples of one hypothesis at least this far apart
  double edge_tolerance = 0.2;     // prerejection: edge-length ratios within this relative spread
  double scale_lo = 0.7;           // accepted isotropic scale of a hypothesis (template → scan)
  double scale_hi = 1.45;
  double huber_delta = 0.01;       // m: δ of the Huber penalty
  double penalty_cap = 0.05;       // m: distances are capped here (parts the scan never saw)
  double inlier_distance = 0.01;   // m: a correspondence agrees with a pose within this distance
  std::optional<Eigen::Vector3d> up_axis;  // template axis that must map near world +z (up prior)
  bool up_any_axis = false;        // weaker prior: SOME template axis (±x, ±y, ±z) maps near world ±z
  double max_tilt_deg = 12;        // with an up prior: the largest accepted tilt
  // Location prior: the template point `anchor` (template frame) must land inside these bounds
  // (scan frame, axis-aligned lo/hi) — the detection says where the component is.
  std::optional<std::pair<Eigen::Vector3d, Eigen::Vector3d>> anchor_within;
  Eigen::Vector3d anchor = Eigen::Vector3d::Zero();
  int keep = 5;                    // best distinct hypotheses returned
};

struct Hypothesis {
  Similarity T;               // template → scan
  double penalty = 0;         // mean Huber penalty over the score points (m²)
  double agreement = 0;       // fraction of score points within inlier_distance
  std::uint64_t index = 0;    // which hypothesis of the stream
};

struct SacIaResult {
  std::vector<Hypothesis> best;      // best first, distinct poses
  int evaluated = 0;                 // hypotheses drawn
  int prerejected = 0;               // rejected by edge ratios, scale or up prior before scoring
  double correspondence_inliers = 0; // estimated inlier ratio of the correspondences (best pose)
  bool stopped_early = false;        // met the confidence before the cap
};

// What a pose is scored on: template points looked up in the scan.
struct ScoreSet {
  std::span<const Eigen::Vector3f> points;  // template frame
  const KdTree* scan_tree = nullptr;        // scan local frame
};

// templ_points[i] has descriptor matched by `matches` for scan keypoint q (scan_keypoints[q]).
// Samples are drawn from `pool` (indices of scan keypoints; empty = all of them). With `scorer`
// (an OpenCL or CPU batch scorer of the same penalty), each batch is scored in one call.
SacIaResult sac_ia(std::span<const Eigen::Vector3f> templ_points, std::span<const Eigen::Vector3f> scan_keypoints,
                   const FeatureMatches& matches, const ScoreSet& score, const SacIaSettings& settings,
                   std::span<const std::uint32_t> pool = {}, const PoseScorer* scorer = nullptr);

// Mean Huber penalty and agreement of a pose (the score SAC-IA uses), for re-ranking after ICP.
Hypothesis score_pose(const Similarity& T, const ScoreSet& score, const SacIaSettings& settings);

}  // namespace jishou
