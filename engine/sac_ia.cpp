#include "engine/sac_ia.hpp"

#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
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
  const auto score_points = score.points;
  SacIaResult result;
  const std::size_t nq = scan_keypoints.size();
  const std::size_t k = matches.k;
  const std::size_t np = pool.empty() ? nq : pool.size();
  if (nq < 3 || np < 3 || k == 0 || score_points.empty()) return result;
  const auto draw = [&](CounterRng& rng) {
    const std::size_t i = rng.below(np);
    return pool.empty() ? std::uint32_t(i) : pool[i];
  };
  // Template size: for pose de-duplication.
  Eigen::Vector3f lo = score_points[0], hi = score_points[0];
  for (const auto& p : score_points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double size = double((hi - lo).norm());
  const double min_d2 = s.min_sample_distance * s.min_sample_distance;
  const double cos_tilt = std::cos(s.max_tilt_deg * M_PI / 180.0);
  const double n_score = double(score_points.size());
  std::vector<Hypothesis> best;
  std::vector<Scored> batch(std::size_t(std::max(1, s.batch)));
  const auto evaluate = [&](std::uint64_t h, double bound) {
    Scored out;
    CounterRng rng(s.seed, h);
    std::uint32_t qi[3];
    int tries = 0;
    for (int c = 0; c < 3; ++c) {
      for (;;) {
        qi[c] = draw(rng);
        bool ok = true;
        for (int e = 0; e < c; ++e)
          ok = ok && (scan_keypoints[qi[c]] - scan_keypoints[qi[e]]).squaredNorm() >= min_d2;
        if (ok || ++tries > kSampleDrawTries) break;
      }
    }
    Eigen::Vector3d P[3], Q[3];
    for (int c = 0; c < 3; ++c) {
      const std::uint32_t t = matches.target[std::size_t(qi[c]) * k + rng.below(k)];
      P[c] = templ_points[t].cast<double>();
      Q[c] = scan_keypoints[qi[c]].cast<double>();
    }
    // Prerejection on edge-length ratios: a similarity scales every edge by the same factor.
    double rmin = INFINITY, rmax = 0;
    for (int a = 0; a < 3; ++a) {
      const int b = (a + 1) % 3;
      const double lp = (P[a] - P[b]).norm(), lq = (Q[a] - Q[b]).norm();
      if (lp <= 1e-9) {
        out.prerejected = true;
        return out;
      }
      rmin = std::min(rmin, lq / lp);
      rmax = std::max(rmax, lq / lp);
    }
    if (rmax > rmin * (1 + s.edge_tolerance) || rmin < s.scale_lo * (1 - s.edge_tolerance) ||
        rmax > s.scale_hi * (1 + s.edge_tolerance)) {
      out.prerejected = true;
      return out;
    }
    const Similarity T = umeyama(std::span<const Eigen::Vector3d>(P, 3), std::span<const Eigen::Vector3d>(Q, 3));
    const double sc = T.s.x();
    if (!(sc >= s.scale_lo && sc <= s.scale_hi) || !T.R.allFinite() || !T.t.allFinite()) {
      out.prerejected = true;
      return out;
    }
    if (s.up_axis && (T.R * s.up_axis->normalized()).z() < cos_tilt) {
      out.prerejected = true;
      return out;
    }
    // Row 2 of R holds the world-z components of the template axes.
    if (s.up_any_axis && T.R.row(2).cwiseAbs().maxCoeff() < cos_tilt) {
      out.prerejected = true;
      return out;
    }
    if (s.anchor_within) {
      const Eigen::Vector3d a = T.apply(s.anchor);
      if ((a.array() < s.anchor_within->first.array()).any() || (a.array() > s.anchor_within->second.array()).any()) {
        out.prerejected = true;
        return out;
      }
    }
    out.h.T = T;
    out.h.index = h;
    if (scorer) {  // scored later, the whole batch in one call
      out.valid = true;
      return out;
    }
    std::size_t agree = 0;
    const double sum = penalty_sum(T, score, s, bound, &agree);
    out.valid = sum <= bound;
    out.h.penalty = sum / n_score;
    out.h.agreement = double(agree) / n_score;
    out.h.index = h;
    return out;
  };
  const auto insert_best = [&](const Hypothesis& h) {
    for (auto& b : best)
      if (same_pose(b.T, h.T, size)) {
        if (h.penalty < b.penalty) b = h;
        std::sort(best.begin(), best.end(), [](auto& x, auto& y) { return x.penalty < y.penalty; });
        return;
      }
    best.push_back(h);
    std::sort(best.begin(), best.end(), [](auto& x, auto& y) {
      return x.penalty != y.penalty ? x.penalty < y.penalty : x.index < y.index;
    });
    if (int(best.size()) > s.keep) best.pop_back();
  };
  std::uint64_t next = 0;
  while (int(next) < s.max_hypotheses) {
    const std::size_t count = std::min<std::size_t>(batch.size(), std::size_t(s.max_hypotheses) - next);
    // The bound admits anything that could enter the kept list: the worst kept penalty.
    const double bound = int(best.size()) < s.keep ? INFINITY : best.back().penalty * n_score;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, 8), [&](const auto& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i) batch[i] = evaluate(next + i, bound);
    });
    if (scorer) {
      std::vector<Similarity> poses;
      std::vector<std::size_t> at;
      for (std::size_t i = 0; i < count; ++i)
        if (batch[i].valid) {
          poses.push_back(batch[i].h.T);
          at.push_back(i);
        }
      const std::vector<PoseScore> scores = poses.empty() ? std::vector<PoseScore>{} : scorer->score(poses);
      for (std::size_t j = 0; j < at.size(); ++j) {
        Scored& b = batch[at[j]];
        b.valid = scores[j].penalty_sum <= bound;
        b.h.penalty = scores[j].penalty_sum / n_score;
        b.h.agreement = double(scores[j].agree) / n_score;
      }
    }
    for (std::size_t i = 0; i < count; ++i) {
      result.prerejected += batch[i].prerejected;
      if (batch[i].valid) insert_best(batch[i].h);
    }
    next += count;
    result.evaluated = int(next);
    // Early stop: inlier ratio w of the correspondences under the best pose; P(all-inlier triple) = w³.
    if (!best.empty() && int(next) >= s.min_hypotheses) {
      const Similarity& T = best.front().T;
      const Eigen::Matrix3f L = T.linear().cast<float>();
      const Eigen::Vector3f t = T.t.cast<float>();
      const float in2 = float(s.inlier_distance * s.inlier_distance) * kEarlyStopInlierDistance2;
      std::size_t good = 0;
      for (std::size_t q = 0; q < nq; ++q)
        for (std::size_t j = 0; j < k; ++j)
          good += (L * templ_points[matches.target[q * k + j]] + t - scan_keypoints[q]).squaredNorm() <= in2;
      const double w = double(good) / double(nq * k);
      result.correspondence_inliers = w;
      const double p_good = w * w * w;
      if (p_good > 0) {
        const double needed = std::log(1 - s.confidence) / std::log(std::max(1e-12, 1 - p_good));
        if (double(next) >= needed) {
          result.stopped_early = int(next) < s.max_hypotheses;
          break;
        }
      }
    }
  }
  result.best = std::move(best);
  return result;
}

}  // namespace jishou
