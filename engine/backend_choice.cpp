#include "engine/backend_choice.hpp"

#include <fmt/format.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>

#include "engine/kdtree.hpp"
#include "engine/robust_loss.hpp"
#include "engine/opencl_backend.hpp"
#include "kernels/opencl_runtime.hpp"
#include "library/error.hpp"
#include "library/log.hpp"

namespace jishou {

namespace {


// sac_ia's penalty_sum without the early exit: exact nearest distances from the KdTree.
class CpuScorer final : public PoseScorer {
 public:
  CpuScorer(const KdTree& tree, std::span<const Eigen::Vector3f> pts, const SacIaSettings& s)
      : tree_(tree), pts_(pts.begin(), pts.end()), s_(s) {}
  std::vector<PoseScore> score(std::span<const Similarity> poses) const override {
    std::vector<PoseScore> out(poses.size());
    const float cap = float(s_.penalty_cap);
    const float in2 = float(s_.inlier_distance * s_.inlier_distance);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, poses.size(), 4), [&](const auto& r) {
      for (std::size_t h = r.begin(); h != r.end(); ++h) {
        const Eigen::Matrix3f L = poses[h].linear().cast<float>();
        const Eigen::Vector3f t = poses[h].t.cast<float>();
        double sum = 0;
        std::uint32_t a = 0;
        for (const auto& p : pts_) {
          const auto [j, d2] = tree_.nearest(L * p + t);
          (void)j;
          if (d2 <= in2) ++a;
          sum += huber(std::min(std::sqrt(d2), cap), s_.huber_delta);
        }
        out[h] = {sum, a};
      }
    });
    return out;
  }
  double distance_error() const override { return 0; }

 private:
  const KdTree& tree_;
  std::vector<Eigen::Vector3f> pts_;
  SacIaSettings s_;
};

class CpuBackend final : public ComputeBackend {
 public:
  std::string name() const override { return "cpu"; }
  std::vector<Fpfh> compute_fpfh(std::span<const Eigen::Vector3f> points, std::span<const Eigen::Vector3f> normals,
                                 const KdTree& tree, std::span<const std::uint32_t> query,
                                 const FpfhSettings& settings) const override {
    return jishou::compute_fpfh(points, normals, tree, query, settings);
  }
  FeatureMatches match_features(std::span<const Fpfh> queries, std::span<const Fpfh> targets,
                                std::size_t k) const override {
    return jishou::match_features(queries, targets, k);
  }
  std::unique_ptr<PoseScorer> make_scorer(const KdTree& tree, std::span<const Eigen::Vector3f> pts,
                                          const SacIaSettings& s) const override {
    return std::make_unique<CpuScorer>(tree, pts, s);
  }
};

class OpenClComputeBackend final : public ComputeBackend {
 public:
  std::string name() const override { return "opencl (" + cl_.device().name + ")"; }
  std::vector<Fpfh> compute_fpfh(std::span<const Eigen::Vector3f> points, std::span<const Eigen::Vector3f> normals,
                                 const KdTree& tree, std::span<const std::uint32_t> query,
                                 const FpfhSettings& settings) const override {
    return cl_.compute_fpfh(points, normals, tree, query, settings);
  }
  FeatureMatches match_features(std::span<const Fpfh> queries, std::span<const Fpfh> targets,
                                std::size_t k) const override {
    if (std::min(k, targets.size()) > OpenClBackend::max_k) return jishou::match_features(queries, targets, k);
    return cl_.match_features(queries, targets, k);
  }
  std::unique_ptr<PoseScorer> make_scorer(const KdTree& tree, std::span<const Eigen::Vector3f> pts,
                                          const SacIaSettings& s) const override {
    DistanceFieldSettings fs;
    fs.cap = s.penalty_cap;
    fs.max_error = kScoreFieldErrorOfDelta * s.huber_delta;
    return cl_.make_scorer(std::make_shared<const DistanceField>(tree, fs), pts, s);
  }

 private:
  OpenClBackend cl_;
};

class AutoBackend final : public ComputeBackend {
 public:
  AutoBackend(std::unique_ptr<ComputeBackend> cl, AutoThresholds t) : cl_(std::move(cl)), t_(t) {}
  std::string name() const override { return "auto (cpu + " + cl_->name() + ")"; }
  std::vector<Fpfh> compute_fpfh(std::span<const Eigen::Vector3f> points, std::span<const Eigen::Vector3f> normals,
                                 const KdTree& tree, std::span<const std::uint32_t> query,
                                 const FpfhSettings& settings) const override {
    return pick(points.size() >= t_.fpfh_points).compute_fpfh(points, normals, tree, query, settings);
  }
  FeatureMatches match_features(std::span<const Fpfh> queries, std::span<const Fpfh> targets,
                                std::size_t k) const override {
    const double pairs = double(queries.size()) * double(targets.size());
    return pick(pairs >= double(t_.match_pairs)).match_features(queries, targets, k);
  }
  std::unique_ptr<PoseScorer> make_scorer(const KdTree& tree, std::span<const Eigen::Vector3f> pts,
                                          const SacIaSettings& s) const override {
    const double lookups = double(pts.size()) * double(expected_poses(s));
    return pick(lookups >= double(t_.score_lookups)).make_scorer(tree, pts, s);
  }

 private:
  const ComputeBackend& pick(bool use_cl) const {
    if (use_cl) return *cl_;
    return cpu_;
  }
  CpuBackend cpu_;
  std::unique_ptr<ComputeBackend> cl_;
  AutoThresholds t_;
};

}  // namespace

BackendKind parse_backend(std::string_view text) {
  if (text == "cpu") return BackendKind::cpu;
  if (text == "opencl") return BackendKind::opencl;
  if (text == "auto") return BackendKind::automatic;
  throw UsageError(fmt::format("--backend {}: expected cpu, opencl or auto", text));
}

const char* backend_name(BackendKind kind) {
  switch (kind) {
    case BackendKind::cpu: return "cpu";
    case BackendKind::opencl: return "opencl";
    case BackendKind::automatic: return "auto";
  }
  return "cpu";
}

AutoThresholds default_auto_thresholds() {
  // Measured with perf/kernels_bench on PoCL 3.1, 2 cores of a Xeon (Skylake-AVX512) shared with
  // other jobs (load 5-7, so ±30 %): CPU/OpenCL time ratios over three runs,
  //   fpfh   1k 0.83-1.29  10k 0.77-1.33  100k 0.69-0.99  1M 0.78-1.19  (host neighbour lists dominate both)
  //   match  1k 0.96-1.43  10k 0.65-0.88  100k 0.51-0.91  1M 1.74-2.98  (queries x 1000 targets)
  //   score  CPU 0.54-1.8 us per lookup (exact KdTree), OpenCL 0.01-0.04 us plus a 89-345 ms field
  //          build (20k-point scan): break-even at 1.7e5-2e5 lookups of exact CPU scoring. In SAC-IA
  //          the CPU path exits a pose's sum early and ~99 % of draws are prerejected before any
  //          lookup (see expected_poses). On the 24 public bench cases (jishou bench, 2 threads) the
  //          median coarse stage took 0.020 s on the CPU and 0.199 s with the OpenCL field, so the
  //          early exit makes the CPU ~10x cheaper than this break-even: crossover at 2e6 lookups.
  // OpenCL from the size where it won in every run (fpfh: only at 1M, 2 runs of 3: the largest size).
  AutoThresholds t{};
  t.fpfh_points = 1000000;
  t.match_pairs = 300000000;
  t.score_lookups = 2000000;
  return t;
}

// Poses that reach scoring: ~1 % of the draws pass the prerejection (measured on the public cases:
// e.g. 300 of 30,000, 250 of 1,024 on the clean ones, 57 of 100,000 on the sparse cluttered ones).
std::size_t expected_poses(const SacIaSettings& s) {
  return std::size_t(std::max(s.min_hypotheses, s.max_hypotheses / 100));
}

std::unique_ptr<ComputeBackend> make_cpu_backend() { return std::make_unique<CpuBackend>(); }

std::unique_ptr<ComputeBackend> make_backend(BackendKind kind) { return make_backend(kind, default_auto_thresholds()); }

std::unique_ptr<ComputeBackend> make_backend(BackendKind kind, const AutoThresholds& thresholds) {
  if (kind == BackendKind::cpu) return make_cpu_backend();
  std::unique_ptr<ComputeBackend> cl;
  try {
    cl = std::make_unique<OpenClComputeBackend>();
  } catch (const cl::KernelBuildError&) {
    throw;
  } catch (const cl::NoDeviceError& e) {
    static std::atomic<bool> warned{false};
    if (!warned.exchange(true)) log_warn("--backend {}: {}; using the CPU path", backend_name(kind), e.what());
    return make_cpu_backend();
  }
  if (kind == BackendKind::opencl) return cl;
  return std::make_unique<AutoBackend>(std::move(cl), thresholds);
}

}  // namespace jishou
