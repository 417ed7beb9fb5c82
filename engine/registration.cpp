#include "engine/registration.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fmt/format.h>

#include "engine/backend.hpp"
#include "engine/downsample.hpp"
#include "engine/feature_match.hpp"
#include "engine/robust_loss.hpp"
#include "engine/sampling.hpp"
#include "library/log.hpp"

namespace jishou {

namespace {
// Grid edge of the ICP nearest-point indexes: reaches up to 1.5 cells (≈ 1 voxel, the final
// stage's cut-off) take the grid, longer ones the bounded k-d tree (same answers, measured fastest).
constexpr double kIndexCellVoxels = 0.7;
// Salts of the random streams drawn from the seed (each stage its own stream).
constexpr std::uint64_t kSaltScorePoints = 0x5C0E, kSaltRescoring = 0xF1E, kSaltRescoringScan = 0x5CA,
                        kSaltFinal = 0xF17E, kYawSeedIndex = 0xCE00, kSaltProbe = 0x7A2E;
constexpr std::uint64_t kBelowSeedSalt = 0x10000, kAboveSeedSalt = 0x20000;  // an upright seed's shifted starts
// Scan noise: points sampled from the final crop, each with this many neighbours for its local
// plane (the residual of the smallest PCA axis; a point with fewer found is skipped).
constexpr std::size_t kNoiseSamples = 300, kNoiseNeighbours = 12, kMinPlaneNeighbours = 4;
constexpr std::uint64_t kSaltNoise = 0x4015E;
// The median residual: scan points sampled from the placed template's box.
constexpr std::size_t kResidualSamples = 1000;
constexpr std::uint64_t kSaltResidual = 0x2E51D;
// Relative slack of the bound tests (a scale at its bound, the coverage reach).
constexpr double kBoundSlack = 1e-6;
// Scan extents at or below this (m) are one point; scale priors are floored here.
constexpr double kCoincidentExtent = 1e-9, kMinScalePrior = 1e-9;
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::pair<Eigen::Vector3f, Eigen::Vector3f> bounds_of(std::span<const Eigen::Vector3f> pts) {
  Eigen::Vector3f lo = pts[0], hi = pts[0];
  for (const auto& p : pts) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return {lo, hi};
}

Eigen::Vector3f centroid_f(std::span<const Eigen::Vector3f> pts) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : pts) c += p.cast<double>();
  return (c / double(std::max<std::size_t>(1, pts.size()))).cast<float>();
}

// Scan points inside the box of the transformed template, grown by `margin` (scan units).
std::vector<Eigen::Vector3f> crop_to_template(std::span<const Eigen::Vector3f> scan, const Similarity& T,
                                              const Eigen::Vector3f& tlo, const Eigen::Vector3f& thi, double margin) {
  std::vector<Eigen::Vector3f> out;
  const Eigen::Vector3f m = Eigen::Vector3f::Constant(float(margin));
  const Eigen::Vector3f lo = tlo - m.cwiseQuotient(T.s.cast<float>()), hi = thi + m.cwiseQuotient(T.s.cast<float>());
  for (const auto& q : scan) {
    const Eigen::Vector3f p = T.apply_inverse(q.cast<double>()).cast<float>();
    if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all()) out.push_back(q);
  }
  return out;
}

std::vector<Eigen::Vector3f> pick(std::span<const Eigen::Vector3f> pts, std::size_t count, std::uint64_t seed) {
  std::vector<Eigen::Vector3f> out;
  for (auto i : random_subset(pts.size(), count, seed)) out.push_back(pts[i]);
  return out;
}

// Drops the dense samples no ray from outside reaches (faces inside closed parts), unless that
// would leave fewer than min_exterior_fraction of them.
void keep_exterior(const Mesh& local, TemplateModel& model, const TemplateSettings& s) {
  const std::vector<bool> ext = exterior_samples(local, model.dense, model.dense_normals, s.exterior_rays, "template");
  const auto n = std::size_t(std::count(ext.begin(), ext.end(), true));
  log_debug("template: {} of {} samples seen from outside", n, ext.size());
  if (double(n) < s.min_exterior_fraction * double(ext.size())) return;
  std::size_t k = 0;
  for (std::size_t i = 0; i < ext.size(); ++i)
    if (ext[i]) {
      model.dense[k] = model.dense[i];
      model.dense_normals[k] = model.dense_normals[i];
      ++k;
    }
  model.dense.resize(k);
  model.dense_normals.resize(k);
}
}  // namespace

std::size_t TemplateModel::memory_bytes() const {
  const std::size_t v = sizeof(Eigen::Vector3f);
  return sizeof(TemplateModel) + (dense.capacity() + dense_normals.capacity() + keypoints.capacity() + score_points.capacity()) * v +
         features.capacity() * sizeof(Fpfh) + (dense_index ? sizeof(NearestIndex) + dense_index->memory_bytes() : 0);
}

std::shared_ptr<const TemplateModel> prepare_template(const Mesh& mesh, const TemplateSettings& s,
                                                      const ComputeBackend* backend) {
  auto model = std::make_shared<TemplateModel>();
  model->settings = s;
  model->mesh_origin = mesh.origin;
  const auto [lo, hi] = mesh.local_bounds();
  model->size = double((hi - lo).maxCoeff());
  SurfaceSampleSettings ss;
  ss.seed = s.seed;
  if (s.dense_points > 0) {
    ss.points = s.dense_points;
  } else if (s.dense_spacing > 0) {
    ss.points = std::clamp<std::size_t>(points_for_spacing(mesh.area(), s.dense_spacing), s.min_dense_points,
                                        s.max_dense_points);
  } else {
    ss.points = s.fallback_dense_points;
  }
  Mesh local = mesh;
  local.origin.setZero();
  const SampleResult sample = sample_surface(local, ss, "template");
  model->dense = sample.cloud.points;
  model->dense_normals = sample.cloud.normals;
  if (s.exterior_rays > 0) keep_exterior(local, *model, s);
  model->voxel = model->size * s.feature_voxel_fraction;
  model->dense_index = std::make_unique<NearestIndex>(model->dense, float(kIndexCellVoxels * model->voxel));
  model->keypoints = voxel_downsample(model->dense, model->voxel);
  KdTree key_tree(model->keypoints);
  NormalSettings ns;
  ns.max_radius = s.normal_radius_voxels * model->voxel;
  const Eigen::Vector3f centre = centroid_f(model->dense);
  const auto normals = estimate_normals(model->keypoints, key_tree, centre, ns);
  std::vector<std::uint32_t> all(model->keypoints.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = std::uint32_t(i);
  FpfhSettings fs;
  fs.radius = s.fpfh_radius_voxels * model->voxel;
  model->features = backend ? backend->compute_fpfh(model->keypoints, normals, key_tree, all, fs)
                            : compute_fpfh(model->keypoints, normals, key_tree, all, fs);
  model->score_points = pick(model->dense, s.score_points, s.seed ^ kSaltScorePoints);
  return model;
}

RegistrationResult register_template(const Mesh& mesh, const Cloud& scan, const RegistrationSettings& settings) {
  const auto t0 = Clock::now();
  TemplateSettings ts;
  ts.seed = settings.seed;
  if (scan.size() >= 2) {
    // Density matched to the scan: template_density times as dense as its median spacing (template units).
    const double spacing = median_spacing(scan, settings.spacing_queries, settings.seed) /
                           std::max(kMinScalePrior, settings.scale_prior);
    ts.dense_spacing = spacing / settings.template_density;
  }
  auto model = prepare_template(mesh, ts, settings.backend);
  const double prep = since(t0);
  RegistrationResult r = register_template(*model, scan, settings);
  r.seconds.sampling = prep;  // template sampling and its features (cached per template in a run)
  r.seconds.total = since(t0);
  return r;
}

namespace {

// One fit, stage by stage: local frame → shape check → scale → scan features → coarse (SAC-IA)
// → fine starts → refined candidates → final fit → assessment. Each stage reads the state the
// earlier ones left; derived settings are built fresh from `settings`, never written back.
class RegistrationChain {
 public:
  RegistrationChain(const TemplateModel& templ, const Cloud& scan, const RegistrationSettings& settings)
      : templ_(templ), scan_in_(scan), st_(settings), t_start_(Clock::now()) {}

  RegistrationResult run() {
    to_local_frame();
    if (auto why = shape_problem()) return finish(FitStatus::degenerate, *why);
    if (templ_.dense.empty() || templ_.keypoints.size() < 3)
      return finish(FitStatus::failed, "template has too few samples");
    auto t_stage = Clock::now();
    estimate_start_scale();
    if (!scan_features()) return finish(FitStatus::degenerate, "scan has fewer than 3 voxels at the feature scale");
    r_.seconds.features = since(t_stage);
    t_stage = Clock::now();
    const SacIaResult coarse = coarse_stage();
    r_.seconds.coarse = since(t_stage);
    const std::vector<Hypothesis> starts = fine_starts(coarse);
    if (starts.empty()) return finish(FitStatus::failed, "coarse registration found no admissible hypothesis");
    if (st_.observer)
      for (const Hypothesis& h : coarse.best) st_.observer("coarse", full(h.T), h.penalty);
    t_stage = Clock::now();
    prepare_rescoring();
    const std::optional<Similarity> best = best_candidate(starts);
    if (!best)
      return finish(FitStatus::failed, fmt::format("no coarse hypothesis overlaps enough scan points{}{}",
                                                   cs_.anchor_within ? " inside the detection's region" : "",
                                                   st_.up_axis ? " while standing upright" : ""));
    const double t_candidates = since(t_stage);
    const ScalingIcpResult icp = settle_rival(final_fit(*best, t_candidates), t_candidates);
    r_.seconds.fine = since(t_stage);
    const RegistrationResult before = r_;
    RegistrationResult first = assess(icp);
    if (first.status == FitStatus::accepted || !upright()) return first;
    return retry_shifted(starts, before, icp.T, std::move(first));
  }

 private:
  // The upright fit again from the shifted yaw seeds (6e): kept when accepted and explaining the
  // scan better than the first fit (the re-ranking penalty: more tries must not mean more luck).
  RegistrationResult retry_shifted(const std::vector<Hypothesis>& starts, const RegistrationResult& before,
                                   const Similarity& first_T, RegistrationResult first) {
    const auto t_stage = Clock::now();
    const std::vector<Hypothesis> shifted = shifted_starts(starts);
    r_ = before;
    refined_.clear();
    const std::optional<Similarity> best = shifted.empty() ? std::nullopt : best_candidate(shifted);
    if (!best) return first;
    const ScalingIcpResult icp = settle_rival(final_fit(*best, 0), 0);
    RegistrationResult again = assess(icp);
    again.seconds.fine += since(t_stage);
    again.seconds.total = since(t_start_);
    if (again.status != FitStatus::accepted || rescored_penalty(icp.T) >= rescored_penalty(first_T)) {
      first.seconds.total = again.seconds.total;
      return first;
    }
    return again;
  }

  RegistrationResult finish(FitStatus status, std::string why) {
    r_.status = status;
    r_.reason = std::move(why);
    record_derived();
    r_.seconds.total = since(t_start_);
    return r_;
  }

  // 1. Local frame: subtract the scan centroid in double before any float work.
  void to_local_frame() {
    scan_.reserve(scan_in_.size());
    origin_ = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < scan_in_.size(); ++i) origin_ += scan_in_.points[i].cast<double>();
    if (scan_in_.size() > 0) origin_ /= double(scan_in_.size());
    for (const auto& p : scan_in_.points) scan_.push_back((p.cast<double>() - origin_).cast<float>());
    origin_ += scan_in_.origin;
  }

  // 2. Shape check: enough points, and a 3D spread (PCA extents) to fit a shape to.
  std::optional<std::string> shape_problem() const {
    if (scan_.size() < st_.min_points) return fmt::format("only {} scan points (need {})", scan_.size(), st_.min_points);
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (const auto& p : scan_) C += p.cast<double>() * p.cast<double>().transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C / double(scan_.size()));
    const Eigen::Vector3d ev = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
    if (ev(2) <= kCoincidentExtent) return std::string("all scan points coincide");
    if (ev(1) < st_.min_extent_ratio * ev(2)) return std::string("scan points are collinear");
    if (ev(0) < st_.min_extent_ratio * ev(2)) return std::string("scan points are planar (no 3D shape to fit)");
    return std::nullopt;
  }

  // 3. Scale: the prior with bounds, a robust Eq. 1 for the starting value s0.
  void estimate_start_scale() {
    ScaleSettings scs = st_.scale;
    scs.prior = st_.scale_prior;
    r_.scale_estimate = estimate_scale(scan_, templ_.dense, scs);
    s0_ = r_.scale_estimate.initial;
    voxel_ = templ_.voxel * s0_;
    const auto [lo, hi] = bounds_of(templ_.dense);
    tlo_ = lo, thi_ = hi;
    anchor_ = 0.5 * (tlo_ + thi_).cast<double>();
  }

  // 4. Features on the scan at the template's voxel (scaled into scan units), their matches, and
  // the scoring cloud (a dense scan at a fraction of the voxel: bounded cost).
  bool scan_features() {
    keypoints_ = voxel_downsample(scan_, voxel_);
    if (keypoints_.size() < 3) return false;
    KdTree key_tree(keypoints_);
    NormalSettings ns;
    ns.max_radius = templ_.settings.normal_radius_voxels * voxel_;
    const auto normals = estimate_normals(keypoints_, key_tree, r_.scale_estimate.centre.cast<float>(), ns, &curvature_);
    std::vector<std::uint32_t> all(keypoints_.size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = std::uint32_t(i);
    FpfhSettings fs;
    fs.radius = templ_.settings.fpfh_radius_voxels * voxel_;
    const ComputeBackend* be = st_.backend;
    const auto features = be ? be->compute_fpfh(keypoints_, normals, key_tree, all, fs)
                             : compute_fpfh(keypoints_, normals, key_tree, all, fs);
    matches_ = be ? be->match_features(features, templ_.features, st_.feature_matches)
                  : match_features(features, templ_.features, st_.feature_matches);
    score_scan_ = scan_.size() > st_.score_scan_max_points ? voxel_downsample(scan_, voxel_ / st_.scales.score_voxel_divisor)
                                                           : scan_;
    score_tree_.emplace(score_scan_);
    return true;
  }

  // The coarse stage's settings: the user's knobs with the derived distances, bounds and priors.
  SacIaSettings coarse_settings() const {
    const RegistrationScales& k = st_.scales;
    SacIaSettings cs = st_.coarse;
    cs.seed = st_.seed;
    cs.min_sample_distance = k.min_sample_distance_of_size * templ_.size * s0_;
    cs.huber_delta = k.huber_delta_voxels * voxel_;
    cs.penalty_cap = k.penalty_cap_voxels * voxel_;
    cs.inlier_distance = k.inlier_distance_voxels * voxel_;
    cs.scale_lo = r_.scale_estimate.lo;
    cs.scale_hi = r_.scale_estimate.hi;
    cs.keep = std::max(1, st_.fine_candidates);
    cs.up_axis = st_.up_axis;
    cs.up_any_axis = !st_.up_axis && st_.up_any_axis;
    if (st_.region) {
      const Eigen::Vector3d grow =
          Eigen::Vector3d::Constant(st_.region_slack * (st_.region->second - st_.region->first).maxCoeff());
      cs.anchor = anchor_;
      cs.anchor_within = std::pair{st_.region->first - grow - origin_, st_.region->second + grow - origin_};
    }
    return cs;
  }

  // Sampling pool: keypoints that look like something on the template (best feature distance in
  // the better part) and are not flat (roof planes and ridge faces are the usual clutter).
  std::vector<std::uint32_t> sampling_pool() const {
    std::vector<std::uint32_t> pool;
    const float cmin = float(st_.sample_min_curvature);
    std::vector<float> d1;
    for (std::size_t q = 0; q < keypoints_.size(); ++q) d1.push_back(matches_.sq_dist[q * matches_.k]);
    std::vector<float> sorted = d1;
    std::sort(sorted.begin(), sorted.end());
    const float dmax = sorted[std::min(sorted.size() - 1, std::size_t(st_.sample_keep_fraction * double(sorted.size())))];
    for (std::size_t q = 0; q < keypoints_.size(); ++q)
      if (d1[q] <= dmax && curvature_[q] >= cmin) pool.push_back(std::uint32_t(q));
    if (pool.size() < 3) pool.clear();
    return pool;
  }

  // 5. Coarse: SAC-IA.
  SacIaResult coarse_stage() {
    cs_ = coarse_settings();
    coarse_derived_ = true;
    const ScoreSet score_set{templ_.score_points, &*score_tree_};
    const std::unique_ptr<PoseScorer> scorer =
        st_.backend ? st_.backend->make_scorer(*score_tree_, templ_.score_points, cs_) : nullptr;
    SacIaResult coarse = sac_ia(templ_.keypoints, keypoints_, matches_, score_set, cs_, sampling_pool(), scorer.get());
    r_.hypotheses = coarse.evaluated;
    log_debug("coarse: {} keypoints (scan) / {} (template), {} hypotheses, {} prerejected, inlier ratio {:.3f}{}",
              keypoints_.size(), templ_.keypoints.size(), coarse.evaluated, coarse.prerejected,
              coarse.correspondence_inliers, coarse.stopped_early ? ", stopped early" : "");
    return coarse;
  }

  // 6a. Starts of the fine stage: the coarse hypotheses and, with a location prior and a known up
  // axis, the template stood upright at the region's centre in `yaw_seeds` headings (features on
  // a cluttered crop often miss; the region and the up axis leave only yaw to search).
  std::vector<Hypothesis> fine_starts(const SacIaResult& coarse) const {
    std::vector<Hypothesis> starts = coarse.best;
    if (upright())  // each hypothesis stood upright about the template's centre
      for (Hypothesis& h : starts) {
        const Eigen::Vector3d at = h.T.apply(anchor_);
        h.T.R = upright_rotation(h.T.R, *st_.up_axis);
        h.T.t = at - h.T.R * h.T.s.cwiseProduct(anchor_);
      }
    if (!(st_.region && st_.up_axis && st_.yaw_seeds > 0)) return starts;
    const Eigen::Vector3d up = st_.up_axis->normalized();
    const Eigen::Matrix3d R0 = Eigen::Quaterniond::FromTwoVectors(up, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Vector3d c = 0.5 * (cs_.anchor_within->first + cs_.anchor_within->second);
    // Scale from the region's height over the template's height (yaw changes neither).
    const double th = std::abs(up.dot((thi_ - tlo_).cast<double>()));
    const double rh = st_.region->second.z() - st_.region->first.z();
    const double s_seed = th > 0 ? std::clamp(rh / th, r_.scale_estimate.lo, r_.scale_estimate.hi) : s0_;
    // With a heading prior the seeds fan out about it (within the prior), else all round.
    const double yaw0 = st_.facing ? std::atan2(st_.facing->y(), st_.facing->x()) - plan_yaw(R0) : 0.0;
    const double span = st_.facing ? 2 * st_.max_facing_deg * M_PI / 180 : 2 * M_PI;
    const int nys = upright() && st_.facing ? st_.upright_yaw_seeds : st_.yaw_seeds;
    for (int k = 0; k < nys; ++k) {
      Hypothesis h;
      const double yaw = st_.facing ? yaw0 + span * ((k + 0.5) / nys - 0.5) : span * k / nys;
      h.T.R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R0;
      h.T.s = Eigen::Vector3d::Constant(s_seed);
      h.T.t = c - s_seed * (h.T.R * anchor_);
      h.index = kYawSeedIndex + std::uint64_t(k);
      starts.push_back(h);
    }
    return starts;
  }

  // 6e. Upright, ICP from a yaw seed settles on the nearest level, and the region's centre may lie
  // off the component's (a box padded above or below it): when the fit is not accepted, the
  // yaw seeds start again a step above and below (dense scans rarely need it, and there the
  // shifted starts can win the re-ranking by sinking into a seat beside the component).
  std::vector<Hypothesis> shifted_starts(const std::vector<Hypothesis>& starts) const {
    std::vector<Hypothesis> out;
    for (const Hypothesis& h : starts) {
      const int seeds = std::max(st_.yaw_seeds, st_.upright_yaw_seeds);
      if (h.index < kYawSeedIndex || h.index >= kYawSeedIndex + std::uint64_t(seeds)) continue;
      for (const int dz : {-1, 1}) {
        Hypothesis o = h;
        o.T.t.z() += dz * st_.upright_z_step_of_size * templ_.size * h.T.s.mean();
        o.index = h.index + (dz < 0 ? kBelowSeedSalt : kAboveSeedSalt);
        out.push_back(o);
      }
    }
    return out;
  }

  // The fine stage's settings for a start: per-axis bounds around its scale, derived cut-offs.
  ScalingIcpSettings fine_settings_for(const Similarity& T) const {
    ScalingIcpSettings f = st_.fine;
    const double c = T.s.mean();
    f.scale_lo = Eigen::Vector3d::Constant(std::max(r_.scale_estimate.lo, c * (1 - st_.aniso_bound)));
    f.scale_hi = Eigen::Vector3d::Constant(std::min(r_.scale_estimate.hi, c * (1 + st_.aniso_bound)));
    f.max_distance = st_.scales.icp_max_distance_voxels * voxel_;
    f.min_distance = st_.scales.icp_min_distance_voxels * voxel_;
    if (upright()) f.upright_axis = st_.up_axis;
    return f;
  }
  bool upright() const { return st_.upright && st_.up_axis; }

  // A pose whose template centre leaves the location prior is not this component.
  bool outside_prior(const Similarity& T) const {
    if (!cs_.anchor_within) return false;
    const Eigen::Vector3d a = T.apply(anchor_);
    return (a.array() < cs_.anchor_within->first.array()).any() || (a.array() > cs_.anchor_within->second.array()).any();
  }
  // With an up prior, a pose that tilts the up axis past the final limit is not this component
  // standing on its ridge (ICP from an upright start can lie down on a roof slope).
  double tilt_deg(const Similarity& T) const {
    return std::acos(std::clamp((T.R * st_.up_axis->normalized()).z(), -1.0, 1.0)) * 180.0 / M_PI;
  }
  bool too_tilted(const Similarity& T) const { return st_.up_axis && tilt_deg(T) > st_.max_final_tilt_deg; }
  // The plan heading of the template's +x under R (rad).
  static double plan_yaw(const Eigen::Matrix3d& R) { return std::atan2(R(1, 0), R(0, 0)); }
  // With a heading prior, how far the pose's +x turns from it in plan (degrees).
  double facing_off_deg(const Similarity& T) const {
    const double d = std::remainder(plan_yaw(T.R) - std::atan2(st_.facing->y(), st_.facing->x()), 2 * M_PI);
    return std::abs(d) * 180 / M_PI;
  }
  bool off_facing(const Similarity& T) const { return st_.facing && facing_off_deg(T) > st_.max_facing_deg; }

  Eigen::Matrix4d full(const Similarity& T) const {
    Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
    const Eigen::Matrix3d L = T.linear();
    M.topLeftCorner<3, 3>() = L;
    M.topRightCorner<3, 1>() = origin_ + T.t - L * templ_.mesh_origin;
    return M;
  }

  void prepare_rescoring() {
    rescoring_points_ = pick(templ_.dense, st_.rescoring_points, st_.seed ^ kSaltRescoring);
    rescoring_scan_ = pick(scan_, st_.rescoring_scan_points, st_.seed ^ kSaltRescoringScan);
  }

  // Scan → template term of the re-ranking, on the same scan points for every candidate: a pose
  // that shrinks into part of the component or slides onto clutter pays for the scan it leaves
  // unexplained (template → scan distances alone favour such poses).
  double scan_term(const Similarity& T) const {
    const double s = T.s.mean();
    const float reach = float(cs_.penalty_cap / s);
    double sum = 0;
    for (const auto& q : rescoring_scan_) {
      const Eigen::Vector3f p = T.apply_inverse(q.cast<double>()).cast<float>();
      const float d2 = templ_.dense_index->nearest_within(p, reach).second;
      const double d = std::isfinite(d2) ? std::sqrt(double(d2)) * s : cs_.penalty_cap;
      sum += huber(std::min(d, cs_.penalty_cap), cs_.huber_delta);
    }
    return sum / double(std::max<std::size_t>(1, rescoring_scan_.size()));
  }

  // A short isotropic point-to-plane ICP from `start` on a crop around it (each candidate's
  // refinement); nothing when the crop is too small or the result leaves the priors.
  std::optional<Similarity> refine_start(const Similarity& start, std::uint64_t salt) const {
    const auto crop = crop_to_template(scan_, start, tlo_, thi_, st_.scales.candidate_crop_of_size * templ_.size * s0_);
    if (crop.size() < st_.min_points) return std::nullopt;
    const auto sub = pick(crop, st_.candidate_points, st_.seed ^ salt);
    ScalingIcpSettings f = fine_settings_for(start);
    f.max_iterations = st_.candidate_iterations;
    f.reverse_points = std::min(f.reverse_points, st_.candidate_points);
    f.isotropic = true;  // candidates are compared at one scale: clutter cannot squash an axis
    f.point_to_plane = true;
    const NearestIndex sub_index(sub, float(kIndexCellVoxels * voxel_));
    const ScalingIcpResult icp = scaling_icp(*templ_.dense_index, sub, start, f, &sub_index, templ_.dense_normals);
    if (outside_prior(icp.T) || too_tilted(icp.T) || off_facing(icp.T)) return std::nullopt;
    return icp.T;
  }

  // The re-ranking penalty of a pose: template → scan plus scan → template Huber terms.
  double rescored_penalty(const Similarity& T) const {
    return score_pose(T, ScoreSet{rescoring_points_, &*score_tree_}, cs_).penalty + scan_term(T);
  }

  // 6b. Refined candidates: each start refined (above) and re-ranked by the rescored penalty; the
  // best one, if any stays admissible. Keeps the refined poses for the uniqueness test.
  std::optional<Similarity> best_candidate(const std::vector<Hypothesis>& starts) {
    std::optional<Similarity> best_T;
    double best_penalty = INFINITY;
    for (const Hypothesis& h : starts) {
      const std::optional<Similarity> T = refine_start(h.T, h.index);
      if (!T) continue;
      const double penalty = rescored_penalty(*T);
      if (st_.observer) st_.observer("refined", full(*T), penalty);
      refined_.push_back({*T, penalty});
      if (penalty < best_penalty) {
        best_penalty = penalty;
        best_T = *T;
      }
    }
    return best_T;
  }

  // The template's half turns the priors admit: about the up axis when one stands upright, else
  // about each template axis (a turn keeps every axis on an axis, as up_any_axis wants).
  std::vector<Eigen::Vector3d> turn_axes() const {
    if (st_.up_axis) return {st_.up_axis->normalized()};
    return {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ()};
  }

  // T composed with a half turn of the template about `axis` through its box centre.
  Similarity half_turned(const Similarity& T, const Eigen::Vector3d& axis) const {
    const Eigen::Matrix3d A = Eigen::AngleAxisd(M_PI, axis).toRotationMatrix();
    const Eigen::Vector3d c = 0.5 * (tlo_ + thi_).cast<double>();
    Similarity out = T;
    out.R = T.R * A;
    out.s = Eigen::Vector3d::Constant(T.s.mean());
    out.t = T.apply(c) - out.R * (out.s.cwiseProduct(c));
    return out;
  }

  // RMS distance between where two poses put the rescoring template points (scan units).
  double placement_distance(const Similarity& A, const Similarity& B) const {
    double sum = 0;
    for (const auto& p : rescoring_points_) sum += (A.apply(p.cast<double>()) - B.apply(p.cast<double>())).squaredNorm();
    return std::sqrt(sum / double(std::max<std::size_t>(1, rescoring_points_.size())));
  }

  // 6d. Uniqueness: rivals are the refined candidates and the final pose's half turns (refined
  // alike) turned from it beyond the distinct-turn limit; the best of them gets a final fit of its
  // own and both finals are rescored. A rival clearly better becomes the fit; the other's ratio is
  // FitQuality::runner_up (the assessment calls a near tie ambiguous).
  ScalingIcpResult settle_rival(ScalingIcpResult fit, double t_candidates) {
    if (!st_.uniqueness.enabled || st_.facing) return fit;  // a heading prior already rules the turned poses out
    std::optional<Similarity> rival;
    double rival_penalty = INFINITY;
    auto consider = [&](const Similarity& P, double penalty) {
      if (penalty < rival_penalty && rotation_angle_deg(P.R, fit.T.R) > st_.uniqueness.distinct_turn_deg) {
        rival_penalty = penalty;
        rival = P;
      }
    };
    for (const auto& [P, penalty] : refined_) consider(P, penalty);
    if (st_.uniqueness.probe)
      for (const Eigen::Vector3d& axis : turn_axes())
        if (const auto alt = refine_start(half_turned(fit.T, axis), kSaltProbe)) consider(*alt, rescored_penalty(*alt));
    double own = rescored_penalty(fit.T);
    if (!rival || own < st_.uniqueness.rival_gate * rival_penalty) return fit;
    ScalingIcpResult other = final_fit(*rival, t_candidates);
    if (outside_prior(other.T) || too_tilted(other.T) || off_facing(other.T)) return fit;
    double theirs = rescored_penalty(other.T);
    const double turn = rotation_angle_deg(other.T.R, fit.T.R);
    if (theirs < own * (1 - st_.uniqueness.adopt_margin)) {
      log_debug("uniqueness: a rival turned {:.0f}° fits better ({:.4g} < {:.4g}); it is the fit", turn, theirs, own);
      std::swap(fit, other);
      std::swap(own, theirs);
    }
    const double apart = placement_distance(other.T, fit.T);
    if (theirs > 0 && apart > st_.acceptance.tolerance_m) {
      r_.quality.runner_up = own / theirs;
      r_.quality.runner_up_turn_deg = turn;
      r_.quality.runner_up_apart_m = apart;
    }
    return fit;
  }

  // 6c. Final fit on a tighter crop: isotropic point-to-plane, then the bounded per-axis scale
  // from a tight cut-off.
  ScalingIcpResult final_fit(Similarity best_T, double t_candidates) {
    const auto crop = crop_to_template(scan_, best_T, tlo_, thi_, st_.scales.final_crop_of_size * templ_.size * s0_);
    const auto sub = pick(crop, st_.fine_points, st_.seed ^ kSaltFinal);
    ScalingIcpSettings f = fine_settings_for(best_T);
    const NearestIndex sub_index(sub, float(kIndexCellVoxels * voxel_));
    ScalingIcpSettings fi = f;
    fi.isotropic = true;
    fi.point_to_plane = true;
    const auto iso = scaling_icp(*templ_.dense_index, sub, best_T, fi, &sub_index, templ_.dense_normals);
    best_T = iso.T;
    log_debug("fine: candidates {:.4f} s, iso {} iterations", t_candidates, iso.iterations);
    f.max_distance = st_.scales.aniso_cutoff_of_min * f.min_distance;
    const ScalingIcpResult icp = scaling_icp(*templ_.dense_index, sub, best_T, f, &sub_index);
    log_debug("fine: aniso {} iterations", icp.iterations);
    return icp;
  }

  // The median local-plane residual of sampled crop points (their kNoiseNeighbours nearest scan
  // points' smallest PCA axis): the scan's noise where the template sits.
  double local_plane_noise(const std::vector<Eigen::Vector3f>& crop) const {
    if (crop.size() < kNoiseNeighbours) return 0;
    const KdTree tree(crop);
    std::vector<double> res;
    std::uint32_t idx[kNoiseNeighbours];
    float d2[kNoiseNeighbours];
    for (const auto& q : pick(crop, kNoiseSamples, st_.seed ^ kSaltNoise)) {
      const std::size_t n = tree.knn(q, kNoiseNeighbours, idx, d2);
      if (n < kMinPlaneNeighbours) continue;
      Eigen::Vector3d m = Eigen::Vector3d::Zero();
      for (std::size_t i = 0; i < n; ++i) m += crop[idx[i]].cast<double>();
      m /= double(n);
      Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
      for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Vector3d d = crop[idx[i]].cast<double>() - m;
        C += d * d.transpose();
      }
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C / double(n), Eigen::EigenvaluesOnly);
      res.push_back(std::sqrt(std::max(0.0, es.eigenvalues()(0))));
    }
    if (res.empty()) return 0;
    std::nth_element(res.begin(), res.begin() + std::ptrdiff_t(res.size() / 2), res.end());
    return res[res.size() / 2];
  }

  // The median point-to-plane distance from the scan points in the placed template's box to its
  // surface (each point's nearest template sample within `reach`; farther ones count as `reach`):
  // about the scan's noise for a right fit, more where the template slid, stretched or turned.
  double median_residual(const Similarity& T, double reach) const {
    const auto inside = pick(crop_to_template(scan_, T, tlo_, thi_, 0.0), kResidualSamples, st_.seed ^ kSaltResidual);
    if (inside.empty()) return reach;
    const double s = T.s.mean();
    std::vector<double> d;
    d.reserve(inside.size());
    for (const auto& q : inside) {
      const Eigen::Vector3f p = T.apply_inverse(q.cast<double>()).cast<float>();
      const auto [i, d2] = templ_.dense_index->nearest_within(p, float(reach / s));
      if (!std::isfinite(d2)) {
        d.push_back(reach);
        continue;
      }
      const Eigen::Vector3d n = (T.R * templ_.dense_normals[i].cast<double>().cwiseQuotient(T.s)).normalized();
      d.push_back(std::min(reach, std::abs(n.dot(q.cast<double>() - T.apply(templ_.dense[i].cast<double>())))));
    }
    std::nth_element(d.begin(), d.begin() + std::ptrdiff_t(d.size() / 2), d.end());
    return d[d.size() / 2];
  }

  // Fraction of the scan points inside the placed template's box that lie within `reach` of its
  // surface: a fit on clutter leaves the clutter inside its box unexplained.
  double explained_fraction(const Similarity& T, double reach) const {
    const auto inside = crop_to_template(scan_, T, tlo_, thi_, 0.0);
    if (inside.empty()) return 0;
    const double s = T.s.mean();
    const float r = float(reach / s);
    std::size_t on = 0;
    for (const auto& q : inside)
      on += std::isfinite(templ_.dense_index->nearest_within(T.apply_inverse(q.cast<double>()).cast<float>(), r).second);
    return double(on) / double(inside.size());
  }

  // What the fit derived, as far as it got (zeros for stages not reached).
  void record_derived() {
    DerivedSettings& d = r_.derived;
    d.template_keypoints = templ_.keypoints.size();
    d.template_dense_points = templ_.dense.size();
    d.scan_keypoints = keypoints_.size();
    d.s0 = voxel_ > 0 ? s0_ : 0;
    d.voxel = voxel_;
    if (!coarse_derived_) return;
    d.min_sample_distance = cs_.min_sample_distance;
    d.huber_delta = cs_.huber_delta;
    d.penalty_cap = cs_.penalty_cap;
    d.inlier_distance = cs_.inlier_distance;
    d.icp_max_distance = st_.scales.icp_max_distance_voxels * voxel_;
    d.icp_min_distance = st_.scales.icp_min_distance_voxels * voxel_;
  }

  // 7. Assessment: quality (RMS, inliers, coverage of the template by the scan), the priors, and
  // the acceptance against the LoD tolerance.
  RegistrationResult assess(const ScalingIcpResult& icp) {
    const Similarity& T = icp.T;
    r_.quality.rms_m = icp.rms;
    r_.quality.inliers = icp.inliers;
    r_.quality.inlier_ratio = icp.inlier_ratio;
    r_.icp_iterations = icp.iterations;
    r_.quality.scan_noise_m =
        local_plane_noise(crop_to_template(scan_, T, tlo_, thi_, st_.scales.final_crop_of_size * templ_.size * s0_));
    r_.quality.residual_m = median_residual(T, st_.acceptance.tolerance_m);
    const float tol2 = float(st_.acceptance.tolerance_m * st_.acceptance.tolerance_m);
    std::size_t covered = 0;
    const float reach = float(st_.acceptance.tolerance_m * (1 + kBoundSlack));  // bounded search, then the exact test
    for (const auto& p : rescoring_points_) covered += score_tree_->nearest_within(T.applyf(p), reach).second <= tol2;
    r_.quality.coverage = double(covered) / double(std::max<std::size_t>(1, rescoring_points_.size()));
    if (st_.diagnostics) {
      r_.quality.explained = explained_fraction(T, st_.acceptance.tolerance_m);
    }
    const ScaleEstimate& se = r_.scale_estimate;
    for (int j = 0; j < 3; ++j)
      r_.quality.scale_at_bound =
          r_.quality.scale_at_bound || T.s(j) <= se.lo * (1 + kBoundSlack) || T.s(j) >= se.hi * (1 - kBoundSlack);
    r_.R = T.R;
    r_.scale = T.s;
    r_.T = full(T);
    r_.has_pose = true;
    if (st_.observer) st_.observer("final", r_.T, icp.rms);
    if (outside_prior(T)) return finish(FitStatus::rejected, "the fit drifted out of the detection's region");
    if (too_tilted(T))
      return finish(FitStatus::rejected, fmt::format("the fit tilts the template's up axis by {:.1f}° (at most {:.0f}°)",
                                                     tilt_deg(T), st_.max_final_tilt_deg));
    if (off_facing(T))
      return finish(FitStatus::rejected, fmt::format("the fit faces {:.0f}° from the roof's heading for it (at most {:.0f}°)",
                                                     facing_off_deg(T), st_.max_facing_deg));
    const Verdict v = accept_fit(r_.quality, st_.acceptance);
    return finish(v.status, v.reason);
  }

  const TemplateModel& templ_;
  const Cloud& scan_in_;
  const RegistrationSettings& st_;
  const Clock::time_point t_start_;
  RegistrationResult r_;
  std::vector<Eigen::Vector3f> scan_;  // local frame (scan centroid at 0)
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();  // full coordinates of the local frame
  double s0_ = 1, voxel_ = 0;
  Eigen::Vector3f tlo_ = Eigen::Vector3f::Zero(), thi_ = Eigen::Vector3f::Zero();  // template box
  Eigen::Vector3d anchor_ = Eigen::Vector3d::Zero();  // its centre (the location prior's point)
  std::vector<Eigen::Vector3f> keypoints_;
  std::vector<float> curvature_;
  FeatureMatches matches_;
  std::vector<Eigen::Vector3f> score_scan_;
  std::optional<KdTree> score_tree_;
  SacIaSettings cs_;
  bool coarse_derived_ = false;
  std::vector<Eigen::Vector3f> rescoring_points_, rescoring_scan_;
  std::vector<std::pair<Similarity, double>> refined_;  // refined candidates and their penalties
};

}  // namespace

RegistrationResult register_template(const TemplateModel& templ, const Cloud& scan, const RegistrationSettings& settings) {
  return RegistrationChain(templ, scan, settings).run();
}

}  // namespace jishou
