// The geo-registration chain: local frame → template cloud → scale → features → SAC-IA → scaling
// ICP → acceptance. Fits one template onto the part of a survey cloud where a component sits.
// Deterministic for a given seed at any thread count; never reports an identity as a success.
#pragma once
#include <Eigen/Core>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "engine/acceptance.hpp"
#include "engine/cloud.hpp"
#include "engine/features.hpp"
#include "engine/kdtree.hpp"
#include "engine/nearest_index.hpp"
#include "engine/sac_ia.hpp"
#include "engine/scale_estimation.hpp"
#include "engine/scaling_icp.hpp"
#include "library/mesh.hpp"

namespace jishou {

class ComputeBackend;

// A template prepared for registration: dense samples (the ICP target), keypoints with FPFH,
// score points. Depends only on the mesh and these settings, so it is cached per template and density.
struct TemplateSettings {
  std::uint64_t seed = 1;
  std::size_t dense_points = 0;      // ICP target samples; 0 = from `dense_spacing`, else fallback_dense_points
  double dense_spacing = 0;          // m (template units): sample spacing of the ICP target
  std::size_t min_dense_points = 4000, max_dense_points = 60000;  // clamp of the spacing-derived count
  std::size_t fallback_dense_points = 20000;  // neither a count nor a spacing given
  double feature_voxel_fraction = 1.0 / 25;  // keypoint voxel = this × template size
  double normal_radius_voxels = 2.5; // PCA neighbourhood cap, in voxels
  double fpfh_radius_voxels = 5.0;   // FPFH radius, in voxels
  std::size_t score_points = 300;    // template points scoring each SAC-IA hypothesis
  int exterior_rays = 32;            // samples kept only where one of this many rays leaves the mesh (no scanner sees
                                     // a face inside a closed part); 0: every sample
  double min_exterior_fraction = 0.2;  // fewer exterior samples than this share: the mesh is not closed, all kept
};

struct TemplateModel {
  Eigen::Vector3d mesh_origin = Eigen::Vector3d::Zero();  // full coordinates of the local frame
  double size = 0;                        // largest bounding-box extent (template units)
  double voxel = 0;                       // keypoint voxel (template units)
  std::vector<Eigen::Vector3f> dense;     // ICP target (local)
  std::vector<Eigen::Vector3f> dense_normals;  // their unit face normals
  std::unique_ptr<NearestIndex> dense_index;  // over `dense`, grid cell = 0.35 voxel
  std::vector<Eigen::Vector3f> keypoints; // voxel centroids with features
  std::vector<Fpfh> features;             // FPFH of each keypoint
  std::vector<Eigen::Vector3f> score_points;
  TemplateSettings settings;
  // Heap bytes held (clouds, features, the search index): what a cache of models budgets.
  std::size_t memory_bytes() const;
};

// `backend` (optional) computes the template's FPFH (default: the oneTBB CPU path).
std::shared_ptr<const TemplateModel> prepare_template(const Mesh& mesh, const TemplateSettings& settings,
                                                      const ComputeBackend* backend = nullptr);

// Distances the chain derives per fit from the template: its size and keypoint voxel, in scan units
// at the starting scale s0 (voxel = template voxel × s0). Dimensionless multipliers.
struct RegistrationScales {
  double min_sample_distance_of_size = 0.2;  // SAC-IA: samples of a hypothesis this × size apart
  double huber_delta_voxels = 1;             // Huber δ of every score
  double penalty_cap_voxels = 3;             // scores cap distances here (parts the scan never saw)
  double inlier_distance_voxels = 1;         // a correspondence agrees with a pose within this
  double icp_max_distance_voxels = 2;        // ICP's starting cut-off
  double icp_min_distance_voxels = 0.35;     // ICP's smallest cut-off
  double aniso_cutoff_of_min = 3;            // the per-axis ICP starts at this × the smallest cut-off
  double candidate_crop_of_size = 0.1;       // a candidate's scan: the template box grown by this × size
  double final_crop_of_size = 0.05;          // the final fit's scan: the same, grown by this × size
  double score_voxel_divisor = 3;            // a dense scan is scored at voxel / this
};

// The uniqueness test after the final fit (not with a heading prior, which rules the turns out):
// the best pose turned away from it (a refined candidate, or the fit half turned about a template
// axis the priors admit) fitted too, and both rescored.
struct UniquenessSettings {
  bool enabled = true;            // off: no rival fitted, FitQuality::runner_up stays 0 (never ambiguous)
  bool probe = true;              // off: no half turns tried (the rivals are the refined candidates only)
  double distinct_turn_deg = 10;  // a rival is turned from the fit beyond this (nearer: the same pose, slid)
  double adopt_margin = 0.02;     // a rival's final fit rescored below (1 − this) × the fit's replaces it
  double rival_gate = 0.8;        // the rival gets a final fit only when the fit's penalty is at least this × its
};

struct RegistrationSettings {
  std::uint64_t seed = 1;              // drives every random choice (printed in reports)
  double scale_prior = 1.0;            // expected template → scan scale (nominal size / mesh size)
  ScaleSettings scale;                 // bounds relative to the prior (prior itself taken from above)
  // The stages' own knobs (iterations, batches, edge tolerance, tilt). Their distances, scale
  // bounds, seed, priors and `keep` are derived per fit from `scales` and the fields below, into
  // fresh copies: what is set here for those is not read. RegistrationResult::derived shows them.
  SacIaSettings coarse;
  ScalingIcpSettings fine;
  RegistrationScales scales;
  int feature_matches = 4;             // template features each scan keypoint is paired with
  std::size_t score_scan_max_points = 20000;  // scans above this are scored on a voxel grid (scales)
  std::size_t rescoring_points = 1000;        // template points of the refined candidates' re-ranking and the coverage
  std::size_t rescoring_scan_points = 1000;   // scan points of the re-ranking's scan → template term
  double min_extent_ratio = 0.01;      // scan PCA extents: a middle or smallest below this × the largest is degenerate
  // The Mesh overload: the template sampled `template_density` times as dense as the scan's median
  // spacing, measured on at most `spacing_queries` points.
  double template_density = 2;
  std::size_t spacing_queries = 5000;
  double aniso_bound = 0.15;           // per-axis scale within ±this of the coarse isotropic scale
  int fine_candidates = 3;             // coarse hypotheses refined before the best is chosen
  double sample_keep_fraction = 0.5;   // SAC-IA samples only the scan keypoints whose best feature match is in this best fraction
  double sample_min_curvature = 0.01;  // … and whose PCA curvature λ0/Σλ is at least this (flat clutter is skipped)
  std::size_t candidate_points = 800;  // scan points in each candidate's short ICP
  int candidate_iterations = 8;       // iterations of each candidate's short ICP
  std::size_t fine_points = 3000;      // scan points used by the final ICP (subset)
  AcceptanceSettings acceptance;
  UniquenessSettings uniqueness;
  std::optional<Eigen::Vector3d> up_axis;  // template axis that stands upright in the world (+z)
  bool up_any_axis = false;            // without up_axis: some template axis stands upright (axis-aligned model)
  bool upright = false;                // with up_axis: the fit stands exactly upright, turning only about z (a
                                       // component known to stand level: fewer freedoms for a sparse scan)
  int upright_yaw_seeds = 6;           // upright with a heading prior: this many yaw seeds (ICP turns freely between them) …
  double upright_z_step_of_size = 0.15;  // … each also started this × the template's size above and below
  double max_final_tilt_deg = 20;      // with up_axis: refined and final poses may tilt it at most this far (the
                                       // coarse stage allows coarse.max_tilt_deg); a fit lying on a roof slope is rejected
  // Location prior: the detection's region (full world coordinates, axis-aligned lo/hi). The centre
  // of the template's box must land in it grown by region_slack × its largest extent. Unset: anywhere.
  std::optional<std::pair<Eigen::Vector3d, Eigen::Vector3d>> region;
  double region_slack = 0.25;
  int yaw_seeds = 12;                  // with a region and up_axis: also start the fine stage upright at the region's
                                       // centre, scaled to its height, in this many headings (0: coarse hypotheses only)
  // Heading prior (with up_axis): the world plan direction the template's +x must point within
  // max_facing_deg of (a ridge beast faces down its ridge); the yaw seeds then start about it.
  std::optional<Eigen::Vector3d> facing;
  double max_facing_deg = 40;
  std::size_t min_points = 10;         // fewer scan points → degenerate
  bool diagnostics = false;            // also measure FitQuality::explained (a few ms;
                                       // register and bench report them, the run does not need them)
  const ComputeBackend* backend = nullptr;  // FPFH, matching and SAC-IA scoring (null: the oneTBB CPU path)
  // Diagnostics only: called with (stage, T template → world in full coordinates, score) for each
  // coarse hypothesis kept ("coarse"), each refined candidate ("refined") and the result ("final").
  std::function<void(const char* stage, const Eigen::Matrix4d& T, double score)> observer;
};

struct StageSeconds {
  double sampling = 0, features = 0, coarse = 0, fine = 0, total = 0;
};

// What one fit derived from its settings and data (register --json prints it).
struct DerivedSettings {
  double s0 = 0;                     // starting isotropic scale (scale estimate)
  double voxel = 0;                  // scan feature voxel (m)
  std::size_t scan_keypoints = 0, template_keypoints = 0, template_dense_points = 0;
  double min_sample_distance = 0, huber_delta = 0, penalty_cap = 0, inlier_distance = 0;  // SAC-IA (m)
  double icp_max_distance = 0, icp_min_distance = 0;                                     // ICP (m)
};

struct RegistrationResult {
  FitStatus status = FitStatus::failed;
  std::string reason;
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();  // template (full coordinates) → world (full), row-major use
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();  // per-axis scale s1, s2, s3
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  FitQuality quality;
  ScaleEstimate scale_estimate;
  int icp_iterations = 0;
  int hypotheses = 0;
  bool has_pose = false;                           // T is meaningful (false for degenerate/failed)
  DerivedSettings derived;
  StageSeconds seconds;
};

// Registers a prepared template into `scan` (any origin; survey coordinates are safe).
RegistrationResult register_template(const TemplateModel& templ, const Cloud& scan, const RegistrationSettings& settings);
// Convenience: prepares the template with density matched to the scan, then registers.
RegistrationResult register_template(const Mesh& mesh, const Cloud& scan, const RegistrationSettings& settings);

}  // namespace jishou
