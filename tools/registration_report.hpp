// JSON and text forms of a registration result, shared by `register` and `bench`.
#pragma once
#include <nlohmann/json.hpp>

#include "engine/registration.hpp"
#include "library/json_io.hpp"

namespace jishou::cli {

// {"status","reason","T" (4x4 row-major or null),"scale","rms_m","coverage","inlier_ratio",
//  "icp_iterations","hypotheses","scale_estimate":{...},"stage_seconds":{...},"seconds"}
nlohmann::json registration_json(const RegistrationResult& r);


// Parses "x", "-y", "+z"… into a unit axis; throws UsageError naming the option otherwise.
Eigen::Vector3d parse_axis(const std::string& text, const std::string& option);

}  // namespace jishou::cli
