// Fitting the parametric roof (roof/roof_model.hpp) to a survey cloud: the top surface on a grid,
// the footprint (orientation and eave edges from robust line fits, the upper eave of a double
// roof from the height step), then a Huber-weighted Levenberg–Marquardt fit of every roof form
// and model selection penalising extra parameters. Deterministic: no randomness, input order.
#pragma once
#include <string>
#include <vector>

#include "engine/cloud.hpp"
#include "roof/roof_model.hpp"

namespace jishou {

struct RoofFitSettings {
  double cell_m = 0.25;              // top-surface grid cell (m)
  double min_roof_height_m = 2.0;    // tops lower than this over the ground are not roof (m)
  double min_roof_area_m2 = 12.0;    // a smaller top region is not a roof (m²)
  double top_layer_m = 0.3;          // points this far below their cell's top still belong to the top (m)
  double huber_m = 0.03;             // Huber threshold of the surface fit (m)
  double min_step_m = 1.0;           // height step that marks an upper eave over a lower skirt (m)
  double so_overhang_m = 0.15;       // a gable roof overhanging its gable walls by more is SO, else SF (a flush gable never does) (m)
  double inlier_m = 0.1;             // roof points within this of the model enter the RMS (m)
  double ridge_clear_m = 0.5;        // points this near a ridge (plan) are ridge, not slope (m)
  std::size_t max_fit_points = 12000;  // surface-fit sample (every k-th top point)
  std::string roof_type;             // given: that type is used (the others fitted only to compare)
};

enum class RoofFitStatus { found, no_roof };
std::string_view to_string(RoofFitStatus s);  // "found", "no_roof"

struct RoofTypeFit {
  std::string roof_type;
  double criterion = 0;   // robust cost + ½ parameters · ln(points): lower is better
  double rms_m = 0;       // inlier RMS of the sample
  int parameters = 0;
};

struct RoofFit {
  RoofFitStatus status = RoofFitStatus::no_roof;
  std::string reason;                   // why no roof / how the type was chosen
  RoofModel model;
  double ground_z = 0;                  // survey z of the ground (1st percentile of the cloud)
  double rms_m = 0;                     // slope points (ridges cleared) to the model, inliers
  double inlier_fraction = 0;           // of the slope points
  std::vector<double> face_rms_m;       // per face (0..3 upper, 4..7 lower skirt); NaN without points
  std::vector<std::size_t> face_points;
  std::vector<RoofTypeFit> types;       // every type fitted, best criterion first
  std::string warning;                  // the given type contradicted: the better one and both RMS
  std::size_t top_points = 0;           // top-layer points inside the footprint
};

// Fits the roof. status no_roof with the reason (and what was found instead) when the cloud has
// no top surface that a roof of these types explains.
RoofFit fit_roof(const Cloud& cloud, const RoofFitSettings& settings = {});

}  // namespace jishou
