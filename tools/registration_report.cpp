#include "tools/registration_report.hpp"

#include "library/error.hpp"
#include "library/json_io.hpp"

namespace jishou::cli {

nlohmann::json registration_json(const RegistrationResult& r) {
  nlohmann::json j;
  j["status"] = to_string(r.status);
  j["reason"] = r.reason;
  j["T"] = r.has_pose ? matrix_json(r.T) : nlohmann::json(nullptr);
  j["scale"] = r.has_pose ? nlohmann::json{r.scale.x(), r.scale.y(), r.scale.z()} : nlohmann::json(nullptr);
  j["rms_m"] = r.quality.rms_m;
  j["coverage"] = r.quality.coverage;
  j["inlier_ratio"] = r.quality.inlier_ratio;
  j["inliers"] = r.quality.inliers;
  j["scan_noise_m"] = r.quality.scan_noise_m;
  j["residual_m"] = r.quality.residual_m;
  j["explained"] = r.quality.explained;
  j["runner_up"] = r.quality.runner_up;
  j["runner_up_turn_deg"] = r.quality.runner_up_turn_deg;
  j["runner_up_apart_m"] = r.quality.runner_up_apart_m;
  j["icp_iterations"] = r.icp_iterations;
  j["hypotheses"] = r.hypotheses;
  j["scale_estimate"] = {{"eq1", r.scale_estimate.eq1},
                         {"robust", r.scale_estimate.robust},
                         {"lo", r.scale_estimate.lo},
                         {"hi", r.scale_estimate.hi}};
  const DerivedSettings& d = r.derived;
  j["derived"] = {{"s0", d.s0},
                  {"voxel_m", d.voxel},
                  {"scan_keypoints", d.scan_keypoints},
                  {"template_keypoints", d.template_keypoints},
                  {"template_dense_points", d.template_dense_points},
                  {"min_sample_distance_m", d.min_sample_distance},
                  {"huber_delta_m", d.huber_delta},
                  {"penalty_cap_m", d.penalty_cap},
                  {"inlier_distance_m", d.inlier_distance},
                  {"icp_max_distance_m", d.icp_max_distance},
                  {"icp_min_distance_m", d.icp_min_distance}};
  j["stage_seconds"] = {{"sampling", r.seconds.sampling},
                        {"features", r.seconds.features},
                        {"coarse", r.seconds.coarse},
                        {"fine", r.seconds.fine}};
  j["seconds"] = r.seconds.total;
  return j;
}

Eigen::Vector3d parse_axis(const std::string& text, const std::string& option) {
  std::string t = text;
  double sign = 1;
  if (!t.empty() && (t[0] == '+' || t[0] == '-')) {
    sign = t[0] == '-' ? -1 : 1;
    t = t.substr(1);
  }
  if (t == "x") return {sign, 0, 0};
  if (t == "y") return {0, sign, 0};
  if (t == "z") return {0, 0, sign};
  throw UsageError(option + ": '" + text + "' is not an axis (x, y, z, -x, -y, -z)");
}

}  // namespace jishou::cli
