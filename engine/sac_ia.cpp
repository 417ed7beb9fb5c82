#include "engine/sac_ia.hpp"

#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "engine/backend.hpp"
#include "engine/kdtree.hpp"
#include "engine/robust_loss.hpp"
#include "library/random.hpp"

namespace jishou {

namespace {

// Two hypotheses are the same pose when their translations are within this × the template size
// and their rotations within kSameRotationDeg (the kept hypotheses are distinct).
constexpr double kSameTranslationOfSize = 0.1, kSameRotationDeg = 10.0;
// Draws per hypothesis for samples the minimum distance apart before taking what was drawn.
constexpr int kSampleDrawTries = 30;
// The early stop counts a correspondence as an inlier within twice the inlier distance (squared: 4).
constexpr float kEarlyStopInlierDistance2 = 4.0f;
// Relative slack of the bounded searches at the cap (the exact test follows).
constexpr float kSearchSlack = 1e-6f;
// A sampled template edge shorter than this (m) makes the triple degenerate: prerejected.
constexpr double kDegenerateEdge = 1e-9;
// The early stop's floor on the chance of missing every all-inlier triple (keeps its log finite).
constexpr double kSmallestMissProbability = 1e-12;
// Hypotheses per task of the parallel batch (results do not depend on it: index-order reduction).
constexpr std::size_t kBatchGrain = 8;

struct Scored {
  Hypothesis h;
  bool valid = false;
  bool prerejected = false;
};

// Penalty sum with early exit once it exceeds `bound` (the best so far, fixed for the batch).
double penalty_sum(const Similarity& T, const ScoreSet& set, const SacIaSettings& s, double bound, std::size_t* agree) {
  const Eigen::Matrix3f L = T.linear().cast<float>();
  const Eigen::Vector3f t = T.t.cast<float>();
  const float cap = float(s.penalty_cap);
  const float in2 = float(s.inlier_distance * s.inlier_distance);
  double sum = 0;
  std::size_t a = 0;
  for (std::size_t i = 0; i < set.points.size(); ++i) {
    // Beyond the cap the penalty is flat: a search bounded by it gives the same sum, faster.
    const float d2 = set.scan_tree->nearest_within(L * set.points[i] + t, cap * (1 + kSearchSlack)).second;
    if (d2 <= in2) ++a;
    sum += huber(std::min(std::sqrt(d2), cap), s.huber_delta);
    if (sum > bound) {
      if (agree) *agree = a;
      return sum;
    }
  }
  if (agree) *agree = a;
  return sum;
}

bool same_pose(const Similarity& a, const Similarity& b, double size) {
  return (a.t - b.t).norm() < kSameTranslationOfSize * size && rotation_angle_deg(a.R, b.R) < kSameRotationDeg;
}

// Diagonal of the points' bounding box (the template size, for pose de-duplication).
double diagonal(std::span<const Eigen::Vector3f> points) {
  Eigen::Vector3f lo = points[0], hi = points[0];
  for (const auto& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return double((hi - lo).norm());
}

// One SAC-IA search: the stages of a hypothesis (sample, prerejection, fit, score) and the loop
// over batches (score, keep the best, stop when confident).
class SacIaSearch {
 public:
  SacIaSearch(std::span<const Eigen::Vector3f> templ_points, std::span<const Eigen::Vector3f> scan_keypoints,
              const FeatureMatches& matches, const ScoreSet& score, const SacIaSettings& s,
              std::span<const std::uint32_t> pool)
      : templ_(templ_points), scan_(scan_keypoints), matches_(matches), score_(score), s_(s), pool_(pool),
        k_(matches.k), size_(diagonal(score.points)), min_d2_(s.min_sample_distance * s.min_sample_distance),
        cos_tilt_(std::cos(s.max_tilt_deg * M_PI / 180.0)), n_score_(double(score.points.size())) {}

  SacIaResult run(const PoseScorer* scorer);

 private:
  std::uint32_t draw(CounterRng& rng) const {
    const std::size_t np = pool_.empty() ? scan_.size() : pool_.size();
    const std::size_t i = rng.below(np);
    return pool_.empty() ? std::uint32_t(i) : pool_[i];
  }
  std::array<std::uint32_t, 3> draw_sample(CounterRng& rng) const;
  bool edges_reject(const Eigen::Vector3d (&P)[3], const Eigen::Vector3d (&Q)[3]) const;
  bool pose_rejects(const Similarity& T) const;
  Scored evaluate(std::uint64_t h, double bound, bool scored_later) const;
  void score_batch(const PoseScorer& scorer, std::size_t count, double bound);
  void insert_best(const Hypothesis& h);
  bool confident(std::uint64_t drawn, SacIaResult& result) const;

  std::span<const Eigen::Vector3f> templ_, scan_;
  const FeatureMatches& matches_;
  const ScoreSet& score_;
  const SacIaSettings& s_;
  std::span<const std::uint32_t> pool_;
  std::size_t k_;
  double size_, min_d2_, cos_tilt_, n_score_;
  std::vector<Hypothesis> best_;
  std::vector<Scored> batch_;
};

// Three scan samples at least the minimum distance apart (or what kSampleDrawTries gave).
std::array<std::uint32_t, 3> SacIaSearch::draw_sample(CounterRng& rng) const {
  std::array<std::uint32_t, 3> qi{};
  int tries = 0;
  for (int c = 0; c < 3; ++c) {
    for (;;) {
      qi[c] = draw(rng);
      bool ok = true;
      for (int e = 0; e < c; ++e) ok = ok && (scan_[qi[c]] - scan_[qi[e]]).squaredNorm() >= min_d2_;
      if (ok || ++tries > kSampleDrawTries) break;
    }
  }
  return qi;
}

// Prerejection on edge-length ratios: a similarity scales every edge by the same factor.
bool SacIaSearch::edges_reject(const Eigen::Vector3d (&P)[3], const Eigen::Vector3d (&Q)[3]) const {
  double rmin = INFINITY, rmax = 0;
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3;
    const double lp = (P[a] - P[b]).norm(), lq = (Q[a] - Q[b]).norm();
    if (lp <= kDegenerateEdge) return true;
    rmin = std::min(rmin, lq / lp);
    rmax = std::max(rmax, lq / lp);
  }
  return rmax > rmin * (1 + s_.edge_tolerance) || rmin < s_.scale_lo * (1 - s_.edge_tolerance) ||
         rmax > s_.scale_hi * (1 + s_.edge_tolerance);
}

// The fitted pose against the scale bounds, the up prior and the location prior.
bool SacIaSearch::pose_rejects(const Similarity& T) const {
  const double sc = T.s.x();
  if (!(sc >= s_.scale_lo && sc <= s_.scale_hi) || !T.R.allFinite() || !T.t.allFinite()) return true;
  if (s_.up_axis && (T.R * s_.up_axis->normalized()).z() < cos_tilt_) return true;
  // Row 2 of R holds the world-z components of the template axes.
  if (s_.up_any_axis && T.R.row(2).cwiseAbs().maxCoeff() < cos_tilt_) return true;
  if (s_.anchor_within) {
    const Eigen::Vector3d a = T.apply(s_.anchor);
    if ((a.array() < s_.anchor_within->first.array()).any() || (a.array() > s_.anchor_within->second.array()).any())
      return true;
  }
  return false;
}

// Hypothesis h: its sample, correspondences, prerejection, fit and (unless the batch is scored
// later in one call) its penalty, bounded by `bound`.
Scored SacIaSearch::evaluate(std::uint64_t h, double bound, bool scored_later) const {
  Scored out;
  CounterRng rng(s_.seed, h);
  const std::array<std::uint32_t, 3> qi = draw_sample(rng);
  Eigen::Vector3d P[3], Q[3];
  for (int c = 0; c < 3; ++c) {
    const std::uint32_t t = matches_.target[std::size_t(qi[c]) * k_ + rng.below(k_)];
    P[c] = templ_[t].cast<double>();
    Q[c] = scan_[qi[c]].cast<double>();
  }
  if (edges_reject(P, Q)) {
    out.prerejected = true;
    return out;
  }
  const Similarity T = umeyama(std::span<const Eigen::Vector3d>(P, 3), std::span<const Eigen::Vector3d>(Q, 3));
  if (pose_rejects(T)) {
    out.prerejected = true;
    return out;
  }
  out.h.T = T;
  out.h.index = h;
  if (scored_later) {
    out.valid = true;
    return out;
  }
  std::size_t agree = 0;
  const double sum = penalty_sum(T, score_, s_, bound, &agree);
  out.valid = sum <= bound;
  out.h.penalty = sum / n_score_;
  out.h.agreement = double(agree) / n_score_;
  return out;
}

// The valid poses of the batch scored in one call of the batch scorer.
void SacIaSearch::score_batch(const PoseScorer& scorer, std::size_t count, double bound) {
  std::vector<Similarity> poses;
  std::vector<std::size_t> at;
  for (std::size_t i = 0; i < count; ++i)
    if (batch_[i].valid) {
      poses.push_back(batch_[i].h.T);
      at.push_back(i);
    }
  const std::vector<PoseScore> scores = poses.empty() ? std::vector<PoseScore>{} : scorer.score(poses);
  for (std::size_t j = 0; j < at.size(); ++j) {
    Scored& b = batch_[at[j]];
    b.valid = scores[j].penalty_sum <= bound;
    b.h.penalty = scores[j].penalty_sum / n_score_;
    b.h.agreement = double(scores[j].agree) / n_score_;
  }
}

// Keeps the `keep` best distinct poses, best first (ties by stream index).
void SacIaSearch::insert_best(const Hypothesis& h) {
  for (auto& b : best_)
    if (same_pose(b.T, h.T, size_)) {
      if (h.penalty < b.penalty) b = h;
      std::sort(best_.begin(), best_.end(), [](auto& x, auto& y) { return x.penalty < y.penalty; });
      return;
    }
  best_.push_back(h);
  std::sort(best_.begin(), best_.end(), [](auto& x, auto& y) {
    return x.penalty != y.penalty ? x.penalty < y.penalty : x.index < y.index;
  });
  if (int(best_.size()) > s_.keep) best_.pop_back();
}

// Early stop: inlier ratio w of the correspondences under the best pose; P(all-inlier triple) = w³;
// confident once `drawn` hypotheses make missing every such triple less likely than 1 − confidence.
bool SacIaSearch::confident(std::uint64_t drawn, SacIaResult& result) const {
  const Similarity& T = best_.front().T;
  const Eigen::Matrix3f L = T.linear().cast<float>();
  const Eigen::Vector3f t = T.t.cast<float>();
  const float in2 = float(s_.inlier_distance * s_.inlier_distance) * kEarlyStopInlierDistance2;
  const std::size_t nq = scan_.size();
  std::size_t good = 0;
  for (std::size_t q = 0; q < nq; ++q)
    for (std::size_t j = 0; j < k_; ++j)
      good += (L * templ_[matches_.target[q * k_ + j]] + t - scan_[q]).squaredNorm() <= in2;
  const double w = double(good) / double(nq * k_);
  result.correspondence_inliers = w;
  const double p_good = w * w * w;
  if (p_good <= 0) return false;
  const double needed = std::log(1 - s_.confidence) / std::log(std::max(kSmallestMissProbability, 1 - p_good));
  return double(drawn) >= needed;
}

SacIaResult SacIaSearch::run(const PoseScorer* scorer) {
  SacIaResult result;
  batch_.resize(std::size_t(std::max(1, s_.batch)));
  std::uint64_t next = 0;
  while (int(next) < s_.max_hypotheses) {
    const std::size_t count = std::min<std::size_t>(batch_.size(), std::size_t(s_.max_hypotheses) - next);
    // The bound admits anything that could enter the kept list: the worst kept penalty.
    const double bound = int(best_.size()) < s_.keep ? INFINITY : best_.back().penalty * n_score_;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, kBatchGrain), [&](const auto& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i) batch_[i] = evaluate(next + i, bound, scorer != nullptr);
    });
    if (scorer) score_batch(*scorer, count, bound);
    for (std::size_t i = 0; i < count; ++i) {
      result.prerejected += batch_[i].prerejected;
      if (batch_[i].valid) insert_best(batch_[i].h);
    }
    next += count;
    result.evaluated = int(next);
    if (!best_.empty() && int(next) >= s_.min_hypotheses && confident(next, result)) {
      result.stopped_early = int(next) < s_.max_hypotheses;
      break;
    }
  }
  result.best = std::move(best_);
  return result;
}

}  // namespace

Hypothesis score_pose(const Similarity& T, const ScoreSet& score, const SacIaSettings& settings) {
  Hypothesis h;
  h.T = T;
  std::size_t agree = 0;
  const double sum = penalty_sum(T, score, settings, INFINITY, &agree);
  const double n = double(std::max<std::size_t>(1, score.points.size()));
  h.penalty = sum / n;
  h.agreement = double(agree) / n;
  return h;
}

SacIaResult sac_ia(std::span<const Eigen::Vector3f> templ_points, std::span<const Eigen::Vector3f> scan_keypoints,
                   const FeatureMatches& matches, const ScoreSet& score, const SacIaSettings& s,
                   std::span<const std::uint32_t> pool, const PoseScorer* scorer) {
  const std::size_t np = pool.empty() ? scan_keypoints.size() : pool.size();
  if (scan_keypoints.size() < 3 || np < 3 || matches.k == 0 || score.points.empty()) return {};
  return SacIaSearch(templ_points, scan_keypoints, matches, score, s, pool).run(scorer);
}

}  // namespace jishou
