// The virtual survey of a synthetic building, ray cast with Embree in the site frame (the survey's
// axes; the building may stand rotated on them). Two kinds:
//  - uav (the default, like a real survey: shared/notes/real-surveys-and-roofs.md): UAV LiDAR flight
//    lines on the site grid in two directions, their density set by the flight, never by where the
//    components are; terrestrial scanner stations on the ground at the corners, which see the eaves,
//    corners and soffits densely and the upper slopes barely; range noise growing with range and
//    incidence, stray returns, and the ground stations registered to the flight to a few mm.
//  - close: the older dense survey — an oblique overview, ground views and three close views of
//    every component. No real survey does that; kept to separate registration from density.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <string>

#include "engine/cloud.hpp"
#include "library/mesh.hpp"

namespace jishou::synth_detail {

enum class SurveyKind { uav, close };

struct SurveySettings {
  SurveyKind kind = SurveyKind::uav;
  std::uint64_t seed = 1;
  // uav
  double spacing = 0.03;           // mean point spacing on a level roof, all flight lines together (m)
  double flight_height = 40;       // above the ground (m)
  double scan_half_angle = 0.52;   // the scanner's half field across the track (rad, 30°)
  double line_overlap = 0.5;       // overlap of neighbouring flight lines' swaths
  int ground_stations = 4;         // terrestrial stations, one off each corner of the building
  double station_step = 0.0025;    // their angular step (rad): 2.5 cm at 10 m
  double stray_fraction = 0.015;   // returns displaced along the ray (edges, mixed pixels)
  double noise_floor = 0.002;      // range noise σ at 0 m (m) …
  double noise_per_m = 0.00008;    // … growing with range (m per m) …
  double noise_cap = 0.006;        // … and with incidence, up to this (m)
  double station_misregistration = 0.003;  // ground stations against the flight (m, per station)
  // close
  double close_spacing = 1.0 / 22;  // close views: spacing as a fraction of the component size
};

// What the close survey aims at (components and the detector's false-positive sites).
struct CloseTarget {
  Eigen::Vector3d centre;
  double size = 0.3;
  bool eave = false;
  Eigen::Vector3d outward = Eigen::Vector3d::UnitX();
};

// The scene's bounds in the site frame and the heights the stations aim between.
struct SiteBox {
  Eigen::Vector3d lo, hi;   // the building (roof, walls, components), ground at z = 0
  double eave_low = 0;      // the lowest eave (m)
  double yaw = 0;           // the building's heading on the site (rad) …
  Eigen::Vector2d half = Eigen::Vector2d::Constant(1e9);  // … and its footprint's half sizes: the
                            // cloud is cut to the footprint and a margin, as a surveyor crops it
};

// Surveys `scene` (site frame, metres about the building centre) into a cloud with origin
// `origin`. UsageError when the survey saw nothing.
Cloud survey_scene(const Mesh& scene, const std::string& name, const SiteBox& site,
                   std::span<const CloseTarget> targets, const SurveySettings& settings, const Eigen::Vector3d& origin);

}  // namespace jishou::synth_detail
