// The parametric roof of a Ming/Qing official-style building: a height field over the building's
// own frame (u along the long axis, v across, z up) made of concave 举架 slopes, upturned eave
// corners and, on double-eave roofs, a lower skirt; its ridges as polylines. One family for the
// nine roof types: gable (SO SG SF), hip (DH SH), gable-and-hip (DG SA), pyramid (DP SP).
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace jishou {

enum class RoofForm { gable, hip, gable_hip, pyramid };
std::string_view to_string(RoofForm f);  // "gable", "hip", "gable_hip", "pyramid"
// The roof type code of a form (gables: SO, the overhanging gable) and the form of a code.
std::string roof_type_of(RoofForm f, bool double_eave);
RoofForm form_of_roof_type(const std::string& roof_type);  // UsageError for an unknown code
bool is_double_eave(const std::string& roof_type);

// The 举架 lift profile of a slope: height fraction at run fraction t ∈ [0, 1] (0 eave, 1 ridge),
// g(t) = t + c (t² − t): slope (1 − c) at the eave, (1 + c) at the ridge; c = 0 is a plane.
double lift_profile(double t, double concavity);

struct RoofModel {
  RoofForm form = RoofForm::hip;
  bool double_eave = false;
  std::string roof_type = "SH";     // the code these parameters were fitted as
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // survey coordinates of the frame's (0, 0, 0)
  double axis = 0;                  // angle of +u from survey +x (rad)
  double half_length = 10, half_depth = 5;  // upper eave rectangle (m): |u| ≤ half_length, |v| ≤ half_depth
  double eave_z = 5, rise = 3;      // upper eave height and the rise to the main ridge (m)
  double concavity = 0;             // 举架 concavity c of every upper slope
  double end_run = 5;               // hip, gable-and-hip: horizontal run of the end faces to full rise (m)
  double gable_run = 2;             // gable-and-hip: run of the end skirt to the gable foot (m)
  double upturn = 0;                // corner lift 起翘 at the eave corner (m), fading over kUpturnReach
  double lower_half_length = 0, lower_half_depth = 0;  // double eave: lower eave rectangle (m)
  double lower_eave_z = 0, lower_slope = 0, lower_curve = 0;  // lower skirt z = eave + slope d + curve d²

  // Height of the roof top at (u, v) and the face it lies on (0 front −v, 1 back +v, 2 end +u,
  // 3 end −u; +4 on the lower skirt); NaN outside the eave rectangles.
  double height(double u, double v, int* face = nullptr) const;
  // Frame conversions: survey (full) coordinates ↔ (u, v, z − origin.z).
  Eigen::Vector3d to_frame(const Eigen::Vector3d& survey) const;
  Eigen::Vector3d to_survey(const Eigen::Vector3d& frame) const;
  double main_ridge_half() const;   // |u| of the main ridge ends (0 for a pyramid)
  bool has_main_ridge() const;      // none over a pyramid's apex or a round ridge's roll (SG, 卷棚)
};

// The fraction of the upper eave's smaller half size over which a corner's upturn fades out.
inline constexpr double kUpturnReach = 0.6;

enum class RidgeKind { main, hip, corner, gable, lower_corner };
std::string_view to_string(RidgeKind k);  // "main", "hip", "corner" (戗脊), "gable" (垂脊), "lower_corner"

// A ridge as the crest line of the slope junction, in the frame, `start` at the outer (lower) end
// for beast-carrying ridges; main ridge from −u to +u.
struct RidgeLine {
  RidgeKind kind = RidgeKind::main;
  std::vector<Eigen::Vector3d> points;  // frame coordinates, ≥ 2, start first
  bool carries_row = false;             // immortal + zou shou + chui shou from the start
  double length() const;
  // The point at arc length s from the start (clamped) and the unit direction there.
  Eigen::Vector3d at(double s, Eigen::Vector3d* direction = nullptr) const;
};

// The ridges the roof type has (sampled every `step` m along the crest).
std::vector<RidgeLine> ridge_lines(const RoofModel& m, double step = 0.25);

// Eave corners (frame, at eave height; upper then lower) with their outward plan diagonal, and
// the eave sides (frame segments at eave height with outward normal).
struct EaveCorner {
  Eigen::Vector3d p, outward;
  bool lower = false;
};
std::vector<EaveCorner> eave_corners(const RoofModel& m);
struct EaveSide {
  Eigen::Vector3d a, b, outward;
  bool lower = false;
};
std::vector<EaveSide> eave_sides(const RoofModel& m);

// JSON of the model: type, parameters, frame, and every ridge in full survey coordinates.
nlohmann::ordered_json roof_model_json(const RoofModel& m);

}  // namespace jishou
