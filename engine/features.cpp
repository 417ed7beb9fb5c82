#include "engine/features.hpp"

#include <oneapi/tbb/parallel_for.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "engine/kdtree.hpp"

namespace jishou {

namespace {
// FPFH: three angle histograms of kBinsPerAngle bins, each block normalised to kBlockTotal.
constexpr int kBinsPerAngle = 11, kAngles = 3, kFpfhBins = kBinsPerAngle * kAngles;
constexpr float kBlockTotal = 100.0f;
// Relative slack of the bounded neighbour searches at the radius (the exact test follows).
constexpr double kSearchSlack = 1e-6;
// Floor of a neighbour's distance (m) in FPFH's 1/d weighting (a duplicate point stays finite).
constexpr float kSmallestWeightDistance = 1e-6f;
static_assert(kFpfhBins == std::tuple_size_v<Fpfh>);
}  // namespace

void orient_away_from(std::span<const Eigen::Vector3f> points, std::span<Eigen::Vector3f> normals,
                      const Eigen::Vector3f& centre) {
  for (std::size_t i = 0; i < points.size(); ++i)
    if (normals[i].dot(points[i] - centre) < 0) normals[i] = -normals[i];
}

std::vector<Eigen::Vector3f> estimate_normals(std::span<const Eigen::Vector3f> points, const KdTree& tree,
                                              const Eigen::Vector3f& centre, const NormalSettings& settings,
                                              std::vector<float>* curvature) {
  const std::size_t n = points.size();
  std::vector<Eigen::Vector3f> normals(n, Eigen::Vector3f::UnitZ());
  if (curvature) curvature->assign(n, 0.0f);
  const std::size_t k = std::size_t(std::max(3, settings.k));
  const float r2 = settings.max_radius > 0 ? float(settings.max_radius * settings.max_radius) : INFINITY;
  const float reach = std::isfinite(r2) ? float(settings.max_radius * (1 + kSearchSlack)) : 0.0f;  // bounded search, exact test below
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 256), [&](const auto& range) {
    std::vector<std::uint32_t> idx(k);
    std::vector<float> d2(k);
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      const std::size_t m = std::isfinite(r2) ? tree.knn_within(points[i], k, reach, idx.data(), d2.data())
                                              : tree.knn(points[i], k, idx.data(), d2.data());
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      std::size_t used = 0;
      for (std::size_t j = 0; j < m; ++j)
        if (d2[j] <= r2) {
          mean += points[idx[j]].cast<double>();
          ++used;
        }
      if (used < 3) continue;
      mean /= double(used);
      Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
      for (std::size_t j = 0; j < m; ++j)
        if (d2[j] <= r2) {
          const Eigen::Vector3d d = points[idx[j]].cast<double>() - mean;
          C += d * d.transpose();
        }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
      es.computeDirect(C);
      Eigen::Vector3f nrm = es.eigenvectors().col(0).cast<float>().normalized();
      if (nrm.dot(points[i] - centre) < 0) nrm = -nrm;
      normals[i] = nrm;
      if (curvature) {
        const double sum = es.eigenvalues().sum();
        (*curvature)[i] = sum > 0 ? float(es.eigenvalues()(0) / sum) : 0.0f;
      }
    }
  });
  return normals;
}

Eigen::Vector3f pair_features(const Eigen::Vector3f& p1, const Eigen::Vector3f& n1, const Eigen::Vector3f& p2,
                              const Eigen::Vector3f& n2) {
  Eigen::Vector3f dp = p2 - p1;
  const float d = dp.norm();
  if (d <= 0) return Eigen::Vector3f::Zero();
  dp /= d;
  Eigen::Vector3f u = n1, nt = n2;
  float phi = n1.dot(dp);
  // Source = the point whose normal is closer to the connecting line (PCL's convention).
  if (std::abs(n2.dot(dp)) > std::abs(phi)) {
    u = n2;
    nt = n1;
    dp = -dp;
    phi = u.dot(dp);
  }
  Eigen::Vector3f v = dp.cross(u);
  const float vn = v.norm();
  if (vn <= 0) return Eigen::Vector3f::Zero();
  v /= vn;
  const Eigen::Vector3f w = u.cross(v);
  const float alpha = v.dot(nt);
  const float theta = std::atan2(w.dot(nt), u.dot(nt));
  return {theta, alpha, phi};
}

namespace {
inline int bin11(float x, float lo, float hi) {
  const int b = int((x - lo) / (hi - lo) * float(kBinsPerAngle));
  return std::clamp(b, 0, kBinsPerAngle - 1);
}
inline void normalise_blocks(float* h) {
  for (int b = 0; b < kAngles; ++b) {
    float s = 0;
    for (int i = 0; i < kBinsPerAngle; ++i) s += h[b * kBinsPerAngle + i];
    if (s > 0)
      for (int i = 0; i < kBinsPerAngle; ++i) h[b * kBinsPerAngle + i] *= kBlockTotal / s;
  }
}
}  // namespace

std::vector<Fpfh> compute_fpfh(std::span<const Eigen::Vector3f> points, std::span<const Eigen::Vector3f> normals,
                               const KdTree& tree, std::span<const std::uint32_t> query,
                               const FpfhSettings& settings) {
  const std::size_t n = points.size();
  const float radius = float(settings.radius);
  const float reach = float(settings.radius * (1 + kSearchSlack));
  const std::size_t kmax = std::size_t(std::max(1, settings.max_neighbours)) + 1;
  // Neighbour lists (within the radius, nearest kmax, self excluded) for every point.
  std::vector<std::uint32_t> nb_idx(n * kmax);
  std::vector<float> nb_d2(n * kmax);
  std::vector<std::uint16_t> nb_count(n);
  std::vector<Fpfh> spfh(n);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 128), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      std::uint32_t* idx = &nb_idx[i * kmax];
      float* d2 = &nb_d2[i * kmax];
      const std::size_t m = tree.knn_within(points[i], kmax, reach, idx, d2);  // then the exact radius test
      std::size_t c = 0;
      for (std::size_t j = 0; j < m; ++j) {
        if (idx[j] == i || d2[j] > radius * radius) continue;
        idx[c] = idx[j];
        d2[c] = d2[j];
        ++c;
      }
      nb_count[i] = std::uint16_t(c);
      Fpfh h{};
      for (std::size_t j = 0; j < c; ++j) {
        const Eigen::Vector3f f = pair_features(points[i], normals[i], points[idx[j]], normals[idx[j]]);
        h[bin11(f.x(), -float(M_PI), float(M_PI))] += 1;
        h[kBinsPerAngle + bin11(f.y(), -1.0f, 1.0f)] += 1;
        h[2 * kBinsPerAngle + bin11(f.z(), -1.0f, 1.0f)] += 1;
      }
      normalise_blocks(h.data());
      spfh[i] = h;
    }
  });
  std::vector<Fpfh> out(query.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, query.size(), 128), [&](const auto& range) {
    for (std::size_t q = range.begin(); q != range.end(); ++q) {
      const std::uint32_t i = query[q];
      Fpfh acc{};
      for (std::size_t j = 0; j < nb_count[i]; ++j) {
        const float w = 1.0f / std::max(std::sqrt(nb_d2[i * kmax + j]), kSmallestWeightDistance);
        const Fpfh& s = spfh[nb_idx[i * kmax + j]];
        for (int b = 0; b < kFpfhBins; ++b) acc[b] += w * s[b];
      }
      normalise_blocks(acc.data());
      Fpfh f;
      for (int b = 0; b < kFpfhBins; ++b) f[b] = spfh[i][b] + acc[b];
      normalise_blocks(f.data());
      out[q] = f;
    }
  });
  return out;
}

}  // namespace jishou
