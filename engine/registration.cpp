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
// ICP's smallest cut-off and its grid cell, in keypoint voxels.
constexpr double kIcpCellVoxels = 0.35;
// Grid edge of the ICP nearest-point indexes: reaches up to 1.5 cells (≈ 1 voxel, the final
// stage's cut-off) take the grid, longer ones the bounded k-d tree (same answers, measured fastest).
constexpr double kIndexCellVoxels = 0.7;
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
  const Eigen::Vector3f ext = (thi - tlo);
  const Eigen::Vector3f m = (ext.array() * 0.0f + float(margin)).matrix();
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
}  // namespace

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
    ss.points = std::clamp<std::size_t>(points_for_spacing(mesh.area(), s.dense_spacing), 4000, 60000);
  } else {
    ss.points = 20000;
  }
  Mesh local = mesh;
  local.origin.setZero();
  const SampleResult sample = sample_surface(local, ss, "template");
  model->dense = sample.cloud.points;
  model->dense_normals = sample.cloud.normals;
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
  model->score_points = pick(model->dense, s.score_points, s.seed ^ 0x5C0E);
  return model;
}

RegistrationResult register_template(const Mesh& mesh, const Cloud& scan, const RegistrationSettings& settings) {
  const auto t0 = Clock::now();
  TemplateSettings ts;
  ts.seed = settings.seed;
  if (scan.size() >= 2) {
    // Density matched to the scan: twice as dense as the scan's median spacing (template units).
    const double spacing = median_spacing(scan, 5000, settings.seed) / std::max(1e-9, settings.scale_prior);
    ts.dense_spacing = spacing / 2.0;
  }
  auto model = prepare_template(mesh, ts, settings.backend);
  const double prep = since(t0);
  RegistrationResult r = register_template(*model, scan, settings);
  r.seconds.sampling = prep;  // template sampling and its features (cached per template in a run)
  r.seconds.total = since(t0);
  return r;
}

RegistrationResult register_template(const TemplateModel& templ, const Cloud& scan_in,
                                     const RegistrationSettings& settings) {
  const auto t_start = Clock::now();
  RegistrationResult r;
  const auto finish = [&](FitStatus st, std::string why) {
    r.status = st;
    r.reason = std::move(why);
    r.seconds.total = since(t_start);
    return r;
  };
  // 1. Local frame: subtract the scan centroid in double before any float work.
  std::vector<Eigen::Vector3f> scan;
  scan.reserve(scan_in.size());
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < scan_in.size(); ++i) origin += scan_in.points[i].cast<double>();
  if (scan_in.size() > 0) origin /= double(scan_in.size());
  for (const auto& p : scan_in.points) scan.push_back((p.cast<double>() - origin).cast<float>());
  origin += scan_in.origin;
  if (scan.size() < settings.min_points)
    return finish(FitStatus::degenerate, fmt::format("only {} scan points (need {})", scan.size(), settings.min_points));
  {
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (const auto& p : scan) C += p.cast<double>() * p.cast<double>().transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C / double(scan.size()));
    const Eigen::Vector3d ev = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
    if (ev(2) <= 1e-9) return finish(FitStatus::degenerate, "all scan points coincide");
    if (ev(1) < 0.01 * ev(2)) return finish(FitStatus::degenerate, "scan points are collinear");
    if (ev(0) < 0.01 * ev(2)) return finish(FitStatus::degenerate, "scan points are planar (no 3D shape to fit)");
  }
  if (templ.dense.empty() || templ.keypoints.size() < 3)
    return finish(FitStatus::failed, "template has too few samples");

  // 2–3. Scale: prior with bounds, robust Eq. 1 for the starting value.
  auto t_stage = Clock::now();
  ScaleSettings scs = settings.scale;
  scs.prior = settings.scale_prior;
  r.scale_estimate = estimate_scale(scan, templ.dense, scs);
  const ScaleEstimate& se = r.scale_estimate;
  const double s0 = se.initial;

  // 4. Features on the scan at the template's voxel, scaled into scan units.
  const double voxel = templ.voxel * s0;
  const auto keypoints = voxel_downsample(scan, voxel);
  if (keypoints.size() < 3) return finish(FitStatus::degenerate, "scan has fewer than 3 voxels at the feature scale");
  KdTree key_tree(keypoints);
  NormalSettings ns;
  ns.max_radius = templ.settings.normal_radius_voxels * voxel;
  std::vector<float> curvature;
  const auto normals = estimate_normals(keypoints, key_tree, se.centre.cast<float>(), ns, &curvature);
  std::vector<std::uint32_t> all(keypoints.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = std::uint32_t(i);
  FpfhSettings fs;
  fs.radius = templ.settings.fpfh_radius_voxels * voxel;
  const auto scan_features = settings.backend ? settings.backend->compute_fpfh(keypoints, normals, key_tree, all, fs)
                                              : compute_fpfh(keypoints, normals, key_tree, all, fs);
  SacIaSettings cs = settings.coarse;
  const auto matches = settings.backend ? settings.backend->match_features(scan_features, templ.features, 4)
                                        : match_features(scan_features, templ.features, 4);
  // Scoring cloud: the scan at a third of the feature voxel (bounded cost, density-independent).
  const auto score_scan = scan.size() > 20000 ? voxel_downsample(scan, voxel / 3) : scan;
  KdTree score_tree(score_scan);
  r.seconds.features = since(t_stage);

  // 5. Coarse: SAC-IA.
  t_stage = Clock::now();
  if (!settings.coarse_absolute) {
    cs.seed = settings.seed;
    cs.min_sample_distance = 0.2 * templ.size * s0;
    cs.huber_delta = voxel;
    cs.penalty_cap = 3 * voxel;
    cs.inlier_distance = voxel;
    cs.scale_lo = se.lo;
    cs.scale_hi = se.hi;
    cs.keep = std::max(1, settings.fine_candidates);
    cs.up_axis = settings.up_axis;
    cs.up_any_axis = !settings.up_axis && settings.up_any_axis;
  }
  const auto [tlo, thi] = bounds_of(templ.dense);
  const Eigen::Vector3d anchor = 0.5 * (tlo + thi).cast<double>();
  if (settings.region) {
    const Eigen::Vector3d grow =
        Eigen::Vector3d::Constant(settings.region_slack * (settings.region->second - settings.region->first).maxCoeff());
    cs.anchor = anchor;
    cs.anchor_within = std::pair{settings.region->first - grow - origin, settings.region->second + grow - origin};
  }
  // A pose whose template centre leaves the location prior is not this component.
  const auto outside_prior = [&](const Similarity& T) {
    if (!cs.anchor_within) return false;
    const Eigen::Vector3d a = T.apply(anchor);
    return (a.array() < cs.anchor_within->first.array()).any() || (a.array() > cs.anchor_within->second.array()).any();
  };
  // With an up prior, a pose that tilts the up axis past the final limit is not this component
  // standing on its ridge (ICP from an upright start can lie down on a roof slope).
  const auto tilt_deg = [&](const Similarity& T) {
    return std::acos(std::clamp((T.R * settings.up_axis->normalized()).z(), -1.0, 1.0)) * 180.0 / M_PI;
  };
  const auto too_tilted = [&](const Similarity& T) { return settings.up_axis && tilt_deg(T) > settings.max_final_tilt_deg; };
  const ScoreSet score_set{templ.score_points, &score_tree};
  // Sampling pool: keypoints that look like something on the template (best feature distance in
  // the better part) and are not flat (roof planes and ridge faces are the usual clutter).
  std::vector<std::uint32_t> pool;
  {
    const double keep = settings.sample_keep_fraction;
    const float cmin = float(settings.sample_min_curvature);
    std::vector<float> d1;
    for (std::size_t q = 0; q < keypoints.size(); ++q) d1.push_back(matches.sq_dist[q * matches.k]);
    std::vector<float> sorted = d1;
    std::sort(sorted.begin(), sorted.end());
    const float dmax = sorted[std::min(sorted.size() - 1, std::size_t(keep * double(sorted.size())))];
    for (std::size_t q = 0; q < keypoints.size(); ++q)
      if (d1[q] <= dmax && curvature[q] >= cmin) pool.push_back(std::uint32_t(q));
    if (pool.size() < 3) pool.clear();
  }
  const std::unique_ptr<PoseScorer> scorer =
      settings.backend ? settings.backend->make_scorer(score_tree, templ.score_points, cs) : nullptr;
  const SacIaResult coarse = sac_ia(templ.keypoints, keypoints, matches, score_set, cs, pool, scorer.get());
  r.hypotheses = coarse.evaluated;
  log_debug("coarse: {} keypoints (scan) / {} (template), {} hypotheses, {} prerejected, inlier ratio {:.3f}{}",
            keypoints.size(), templ.keypoints.size(), coarse.evaluated, coarse.prerejected,
            coarse.correspondence_inliers, coarse.stopped_early ? ", stopped early" : "");
  r.seconds.coarse = since(t_stage);
  // Starts of the fine stage: the coarse hypotheses and, with a location prior and a known up
  // axis, the template stood upright at the region's centre in `yaw_seeds` headings (features
  // on a cluttered crop often miss; the region and the up axis leave only yaw to search).
  std::vector<Hypothesis> starts = coarse.best;
  if (settings.region && settings.up_axis && settings.yaw_seeds > 0) {
    const Eigen::Vector3d up = settings.up_axis->normalized();
    const Eigen::Matrix3d R0 = Eigen::Quaterniond::FromTwoVectors(up, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Vector3d c = 0.5 * (cs.anchor_within->first + cs.anchor_within->second);
    // Scale from the region's height over the template's height (yaw changes neither).
    const double th = std::abs(up.dot((thi - tlo).cast<double>()));
    const double rh = settings.region->second.z() - settings.region->first.z();
    const double s_seed = th > 0 ? std::clamp(rh / th, se.lo, se.hi) : s0;
    for (int k = 0; k < settings.yaw_seeds; ++k) {
      Hypothesis h;
      h.T.R = Eigen::AngleAxisd(2 * M_PI * k / settings.yaw_seeds, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R0;
      h.T.s = Eigen::Vector3d::Constant(s_seed);
      h.T.t = c - s_seed * (h.T.R * anchor);
      h.index = 0xCE00 + std::uint64_t(k);
      starts.push_back(h);
    }
  }
  if (starts.empty()) return finish(FitStatus::failed, "coarse registration found no admissible hypothesis");
  const auto full = [&](const Similarity& T) {
    Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
    const Eigen::Matrix3d L = T.linear();
    M.topLeftCorner<3, 3>() = L;
    M.topRightCorner<3, 1>() = origin + T.t - L * templ.mesh_origin;
    return M;
  };
  if (settings.observer)
    for (const Hypothesis& h : coarse.best) settings.observer("coarse", full(h.T), h.penalty);

  // 6. Fine: scaling ICP from the best few hypotheses, re-ranked by the Huber score.
  t_stage = Clock::now();
  ScalingIcpSettings fine = settings.fine;
  const auto fine_settings_for = [&](const Similarity& T) {
    ScalingIcpSettings f = fine;
    if (!settings.fine_absolute) {
      const double c = T.s.mean();
      f.scale_lo = Eigen::Vector3d::Constant(std::max(se.lo, c * (1 - settings.aniso_bound)));
      f.scale_hi = Eigen::Vector3d::Constant(std::min(se.hi, c * (1 + settings.aniso_bound)));
      f.max_distance = 2 * voxel;
      f.min_distance = kIcpCellVoxels * voxel;
    }
    return f;
  };
  SacIaSettings rescoring = cs;
  const std::vector<Eigen::Vector3f> rescoring_points = pick(templ.dense, 1000, settings.seed ^ 0xF1E);
  const ScoreSet rescore_set{rescoring_points, &score_tree};
  // Scan → template term of the re-ranking, on the same scan points for every candidate: a pose
  // that shrinks into part of the component or slides onto clutter pays for the scan it leaves
  // unexplained (template → scan distances alone favour such poses).
  const std::vector<Eigen::Vector3f> rescoring_scan = pick(scan, 1000, settings.seed ^ 0x5CA);
  const auto scan_term = [&](const Similarity& T) {
    const double s = T.s.mean();
    const float reach = float(rescoring.penalty_cap / s);
    double sum = 0;
    for (const auto& q : rescoring_scan) {
      const Eigen::Vector3f p = T.apply_inverse(q.cast<double>()).cast<float>();
      const float d2 = templ.dense_index->nearest_within(p, reach).second;
      const double d = std::isfinite(d2) ? std::sqrt(double(d2)) * s : rescoring.penalty_cap;
      sum += huber(std::min(d, rescoring.penalty_cap), rescoring.huber_delta);
    }
    return sum / double(std::max<std::size_t>(1, rescoring_scan.size()));
  };
  Similarity best_T;
  double best_penalty = INFINITY;
  for (const Hypothesis& h : starts) {
    const auto crop = crop_to_template(scan, h.T, tlo, thi, 0.1 * templ.size * s0);
    if (crop.size() < settings.min_points) continue;
    const auto sub = pick(crop, settings.candidate_points, settings.seed ^ h.index);
    ScalingIcpSettings f = fine_settings_for(h.T);
    f.max_iterations = settings.candidate_iterations;
    f.reverse_points = std::min(f.reverse_points, settings.candidate_points);
    f.isotropic = true;  // candidates are compared at one scale: clutter cannot squash an axis
    f.point_to_plane = true;
    const NearestIndex sub_index(sub, float(kIndexCellVoxels * voxel));
    const ScalingIcpResult icp = scaling_icp(*templ.dense_index, sub, h.T, f, &sub_index, templ.dense_normals);
    if (outside_prior(icp.T) || too_tilted(icp.T)) continue;
    Hypothesis scored = score_pose(icp.T, rescore_set, rescoring);
    scored.penalty += scan_term(icp.T);
    if (settings.observer) settings.observer("refined", full(icp.T), scored.penalty);
    if (scored.penalty < best_penalty) {
      best_penalty = scored.penalty;
      best_T = icp.T;
    }
  }
  if (!std::isfinite(best_penalty))
    return finish(FitStatus::failed, fmt::format("no coarse hypothesis overlaps enough scan points{}{}",
                                                 cs.anchor_within ? " inside the detection's region" : "",
                                                 settings.up_axis ? " while standing upright" : ""));
  const double t_candidates = since(t_stage);
  const auto crop = crop_to_template(scan, best_T, tlo, thi, 0.05 * templ.size * s0);
  const auto sub = pick(crop, settings.fine_points, settings.seed ^ 0xF17E);
  ScalingIcpSettings f = fine_settings_for(best_T);
  const NearestIndex sub_index(sub, float(kIndexCellVoxels * voxel));
  {
    // Isotropic first, then the per-axis scale from a tight cut-off.
    ScalingIcpSettings fi = f;
    fi.isotropic = true;
    fi.point_to_plane = true;
    const auto iso = scaling_icp(*templ.dense_index, sub, best_T, fi, &sub_index, templ.dense_normals);
    best_T = iso.T;
    log_debug("fine: candidates {:.4f} s, iso {} iterations", t_candidates, iso.iterations);
    f.max_distance = 3 * f.min_distance;
  }
  const ScalingIcpResult icp = scaling_icp(*templ.dense_index, sub, best_T, f, &sub_index);
  r.icp_iterations = icp.iterations;
  log_debug("fine: aniso {} iterations, total fine {:.4f} s", icp.iterations, since(t_stage));
  r.seconds.fine = since(t_stage);

  // 7. Acceptance.
  const Similarity& T = icp.T;
  r.quality.rms_m = icp.rms;
  r.quality.inliers = icp.inliers;
  r.quality.inlier_ratio = icp.inlier_ratio;
  {
    const float tol2 = float(settings.acceptance.tolerance_m * settings.acceptance.tolerance_m);
    std::size_t covered = 0;
    const float reach = float(settings.acceptance.tolerance_m * (1 + 1e-6));  // bounded search, then the exact test
    for (const auto& p : rescoring_points) covered += score_tree.nearest_within(T.applyf(p), reach).second <= tol2;
    r.quality.coverage = double(covered) / double(std::max<std::size_t>(1, rescoring_points.size()));
  }
  for (int j = 0; j < 3; ++j)
    r.quality.scale_at_bound = r.quality.scale_at_bound || T.s(j) <= se.lo * (1 + 1e-6) || T.s(j) >= se.hi * (1 - 1e-6);
  r.R = T.R;
  r.scale = T.s;
  r.T = full(T);
  r.has_pose = true;
  if (settings.observer) settings.observer("final", r.T, icp.rms);
  if (outside_prior(T)) return finish(FitStatus::rejected, "the fit drifted out of the detection's region");
  if (too_tilted(T))
    return finish(FitStatus::rejected, fmt::format("the fit tilts the template's up axis by {:.1f}° (at most {:.0f}°)", tilt_deg(T),
                                                   settings.max_final_tilt_deg));
  const Verdict v = accept_fit(r.quality, settings.acceptance);
  return finish(v.status, v.reason);
}

}  // namespace jishou
