#include "engine/opencl_backend.hpp"

#include <fmt/format.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <mutex>

#include "engine/kdtree.hpp"
#include "kernels/opencl_runtime.hpp"
#include "library/error.hpp"

namespace jishou {

namespace {
constexpr std::size_t kScoreWg = 64;  // SCORE_WG of score.cl
constexpr std::size_t kMatchWg = 64;
constexpr std::size_t kFpfhWg = 64;  // fixed local sizes: PoCL compiles a kernel once per local size
const std::string kScoreOptions = "-DSCORE_WG=" + std::to_string(kScoreWg);

// The match kernel's vector width: 16 lanes where the device prefers ≥ 16-wide floats (AVX-512
// under PoCL), else 8 (GPUs report 1 and run the lanes as scalars).
std::string match_options(const cl::Device& d) {
  cl_uint w = 0;
  clGetDeviceInfo(d.info().device_id, CL_DEVICE_PREFERRED_VECTOR_WIDTH_FLOAT, sizeof(w), &w, nullptr);
  return "-DMAX_K=" + std::to_string(OpenClBackend::max_k) + " -DVW=" + (w >= 16 ? "16" : "8");
}

void build_all(cl::Device& d) {
  d.program("fpfh.cl");
  d.program("match.cl", match_options(d));
  d.program("score.cl", kScoreOptions);
}

std::vector<float> pose_rows(std::span<const Similarity> poses) {
  std::vector<float> rows(poses.size() * 12);
  for (std::size_t h = 0; h < poses.size(); ++h) {
    const Eigen::Matrix3d L = poses[h].linear();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) rows[h * 12 + std::size_t(r * 4 + c)] = float(L(r, c));
      rows[h * 12 + std::size_t(r * 4 + 3)] = float(poses[h].t(r));
    }
  }
  return rows;
}

class OpenClScorer final : public PoseScorer {
 public:
  OpenClScorer(cl::Device& d, std::shared_ptr<const DistanceField> field, std::span<const Eigen::Vector3f> pts,
               const SacIaSettings& s)
      : d_(d), field_(std::move(field)), npts_(pts.size()) {
    if (!field_) throw UsageError("OpenCL scorer: no distance field");
    field_buf_ = d_.upload(field_->values().data(), field_->values().size() * sizeof(float));
    pts_buf_ = d_.upload(pts.data(), pts.size() * sizeof(Eigen::Vector3f));
    const auto& o = field_->origin();
    geom_ = {{o.x(), o.y(), o.z(), field_->inv_cell()}};
    dims_ = {{field_->dims().x(), field_->dims().y(), field_->dims().z(), 0}};
    const float in = float(s.inlier_distance);
    params_ = {{float(s.huber_delta), field_->cap(), in * in, 0.0f}};
  }
  std::vector<PoseScore> score(std::span<const Similarity> poses) const override {
    std::vector<PoseScore> out(poses.size());
    if (poses.empty()) return out;
    if (npts_ > 0xFFFFFFFFu || poses.size() > 0xFFFFFFFFu / kScoreWg)
      throw UsageError("OpenCL scorer: too many poses or score points for one launch");
    const std::vector<float> rows = pose_rows(poses);
    std::lock_guard lock(d_.mutex());
    const cl::Buffer pose_buf = d_.upload(rows.data(), rows.size() * sizeof(float));
    const cl::Buffer sum_buf = d_.alloc(poses.size() * sizeof(float), CL_MEM_WRITE_ONLY);
    const cl::Buffer agree_buf = d_.alloc(poses.size() * sizeof(cl_uint), CL_MEM_WRITE_ONLY);
    cl::Kernel k(d_.program("score.cl", kScoreOptions), "score_poses");
    k.arg(0, cl_uint(poses.size())).arg(1, cl_uint(npts_)).arg(2, pose_buf).arg(3, pts_buf_).arg(4, field_buf_);
    k.arg(5, geom_).arg(6, dims_).arg(7, params_).arg(8, sum_buf).arg(9, agree_buf);
    d_.run(k, poses.size() * kScoreWg, kScoreWg);
    std::vector<float> sums(poses.size());
    std::vector<cl_uint> agree(poses.size());
    d_.read(sum_buf, sums.data(), sums.size() * sizeof(float));
    d_.read(agree_buf, agree.data(), agree.size() * sizeof(cl_uint));
    for (std::size_t h = 0; h < poses.size(); ++h) out[h] = {double(sums[h]), agree[h]};
    return out;
  }
  double distance_error() const override { return field_->error_bound(); }

 private:
  cl::Device& d_;
  std::shared_ptr<const DistanceField> field_;
  std::size_t npts_;
  cl::Buffer field_buf_, pts_buf_;
  cl_float4 geom_;
  cl_int4 dims_;
  cl_float4 params_;
};

}  // namespace

NeighbourLists fpfh_neighbours(std::span<const Eigen::Vector3f> points, const KdTree& tree, const FpfhSettings& s) {
  const std::size_t n = points.size();
  const float radius = float(s.radius);
  const float reach = float(s.radius * (1 + 1e-6));
  const std::size_t kmax = std::size_t(std::max(1, s.max_neighbours)) + 1;
  constexpr std::size_t chunk = 2048;
  const std::size_t chunks = (n + chunk - 1) / chunk;
  struct Part {
    std::vector<std::uint32_t> count, index;
    std::vector<float> d2;
  };
  std::vector<Part> parts(chunks);
  tbb::parallel_for(std::size_t(0), chunks, [&](std::size_t c) {
    Part& part = parts[c];
    std::vector<std::uint32_t> idx(kmax);
    std::vector<float> d2(kmax);
    for (std::size_t i = c * chunk; i < std::min(n, (c + 1) * chunk); ++i) {
      const std::size_t m = tree.knn_within(points[i], kmax, reach, idx.data(), d2.data());  // then the exact radius test
      std::uint32_t kept = 0;
      for (std::size_t j = 0; j < m; ++j) {
        if (idx[j] == i || d2[j] > radius * radius) continue;
        part.index.push_back(idx[j]);
        part.d2.push_back(d2[j]);
        ++kept;
      }
      part.count.push_back(kept);
    }
  });
  NeighbourLists out;
  out.start.resize(n + 1);
  std::size_t total = 0;
  for (const Part& p : parts) total += p.index.size();
  if (total > 0xFFFFFFFFu) throw UsageError("FPFH: more than 2^32 neighbour entries");
  out.index.reserve(total);
  out.sq_dist.reserve(total);
  std::size_t i = 0;
  for (const Part& p : parts) {
    for (const std::uint32_t c : p.count) {
      out.start[i + 1] = out.start[i] + c;
      ++i;
    }
    out.index.insert(out.index.end(), p.index.begin(), p.index.end());
    out.sq_dist.insert(out.sq_dist.end(), p.d2.begin(), p.d2.end());
  }
  return out;
}

OpenClBackend::OpenClBackend() : OpenClBackend(cl::Device::shared()) {}

OpenClBackend::OpenClBackend(cl::Device& device) : device_(&device) { build_all(device); }

const cl::DeviceInfo& OpenClBackend::device() const { return device_->info(); }

std::vector<Fpfh> OpenClBackend::compute_fpfh(std::span<const Eigen::Vector3f> points,
                                              std::span<const Eigen::Vector3f> normals, const KdTree& tree,
                                              std::span<const std::uint32_t> query, const FpfhSettings& s) const {
  const std::size_t n = points.size();
  if (normals.size() != n)
    throw UsageError(fmt::format("FPFH: {} normals for {} points", normals.size(), n));
  if (tree.size() != n) throw UsageError(fmt::format("FPFH: the tree indexes {} points, not the {} given", tree.size(), n));
  if (n > 0xFFFFFFFFu || query.size() > 0xFFFFFFFFu) throw UsageError("FPFH: more than 2^32 points");
  for (const std::uint32_t q : query)
    if (q >= n) throw UsageError(fmt::format("FPFH: query index {} out of range ({} points)", q, n));
  std::vector<Fpfh> out(query.size());
  if (query.empty()) return out;
  const NeighbourLists nb = fpfh_neighbours(points, tree, s);
  cl::Device& d = *device_;
  std::lock_guard lock(d.mutex());
  const cl::Buffer p_buf = d.upload(points.data(), n * sizeof(Eigen::Vector3f));
  const cl::Buffer n_buf = d.upload(normals.data(), n * sizeof(Eigen::Vector3f));
  const cl::Buffer start_buf = d.upload(nb.start.data(), nb.start.size() * sizeof(std::uint32_t));
  const cl::Buffer idx_buf = d.upload(nb.index.data(), nb.index.size() * sizeof(std::uint32_t));
  const cl::Buffer d2_buf = d.upload(nb.sq_dist.data(), nb.sq_dist.size() * sizeof(float));
  const cl::Buffer q_buf = d.upload(query.data(), query.size() * sizeof(std::uint32_t));
  const cl::Buffer spfh_buf = d.alloc(n * 33 * sizeof(float));
  const cl::Buffer out_buf = d.alloc(query.size() * 33 * sizeof(float), CL_MEM_WRITE_ONLY);
  const cl_program prog = d.program("fpfh.cl");
  cl::Kernel spfh(prog, "spfh");
  spfh.arg(0, cl_uint(n)).arg(1, p_buf).arg(2, n_buf).arg(3, start_buf).arg(4, idx_buf).arg(5, spfh_buf);
  d.run(spfh, n, kFpfhWg);
  cl::Kernel sum(prog, "fpfh_sum");
  sum.arg(0, cl_uint(query.size())).arg(1, q_buf).arg(2, start_buf).arg(3, idx_buf).arg(4, d2_buf).arg(5, spfh_buf);
  sum.arg(6, out_buf);
  d.run(sum, query.size(), kFpfhWg);
  static_assert(sizeof(Fpfh) == 33 * sizeof(float));
  d.read(out_buf, out.data(), out.size() * sizeof(Fpfh));
  return out;
}

FeatureMatches OpenClBackend::match_features(std::span<const Fpfh> queries, std::span<const Fpfh> targets,
                                             std::size_t k) const {
  FeatureMatches m;
  m.k = std::min(k, targets.size());
  if (m.k > max_k) throw UsageError(fmt::format("OpenCL feature matching: k = {} exceeds {}", m.k, max_k));
  if (m.k == 0 || queries.empty()) return m;
  if (queries.size() > 0xFFFFFFFFu || targets.size() > 0xFFFFFFFFu) throw UsageError("feature matching: more than 2^32 descriptors");
  m.target.resize(queries.size() * m.k);
  m.sq_dist.resize(queries.size() * m.k);
  cl::Device& d = *device_;
  std::lock_guard lock(d.mutex());
  const cl::Buffer q_buf = d.upload(queries.data(), queries.size() * sizeof(Fpfh));
  const cl::Buffer t_buf = d.upload(targets.data(), targets.size() * sizeof(Fpfh));
  const cl::Buffer idx_buf = d.alloc(m.target.size() * sizeof(std::uint32_t), CL_MEM_WRITE_ONLY);
  const cl::Buffer d2_buf = d.alloc(m.sq_dist.size() * sizeof(float), CL_MEM_WRITE_ONLY);
  cl::Kernel kern(d.program("match.cl", match_options(d)), "knn_match");
  kern.arg(0, cl_uint(queries.size())).arg(1, cl_uint(targets.size())).arg(2, cl_uint(m.k)).arg(3, q_buf).arg(4, t_buf);
  kern.arg(5, idx_buf).arg(6, d2_buf).local(7, 64 * 33 * sizeof(float));
  d.run(kern, queries.size(), kMatchWg);
  d.read(idx_buf, m.target.data(), m.target.size() * sizeof(std::uint32_t));
  d.read(d2_buf, m.sq_dist.data(), m.sq_dist.size() * sizeof(float));
  return m;
}

std::vector<PoseScore> OpenClBackend::score_hypotheses(std::span<const Similarity> poses,
                                                       std::span<const Eigen::Vector3f> score_points,
                                                       const DistanceField& field, const SacIaSettings& s) const {
  // Non-owning view of the caller's field for one call.
  const std::shared_ptr<const DistanceField> view(&field, [](const DistanceField*) {});
  return OpenClScorer(*device_, view, score_points, s).score(poses);
}

std::unique_ptr<PoseScorer> OpenClBackend::make_scorer(std::shared_ptr<const DistanceField> field,
                                                       std::span<const Eigen::Vector3f> score_points,
                                                       const SacIaSettings& s) const {
  return std::make_unique<OpenClScorer>(*device_, std::move(field), score_points, s);
}

}  // namespace jishou
