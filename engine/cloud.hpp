// Survey point cloud: a double-precision origin plus float32 local coordinates, so survey
// coordinates such as (+500000, +4400000, +50) m keep sub-millimetre precision.
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

namespace jishou {

struct Cloud {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // full coordinates of local (0,0,0)
  std::vector<Eigen::Vector3f> points;                // local coordinates (metres)
  std::vector<Eigen::Vector3f> normals;               // empty, or one unit normal per point

  std::size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
  // Full-precision position of point i.
  Eigen::Vector3d point(std::size_t i) const { return origin + points[i].cast<double>(); }
  // Moves the origin to `new_origin` keeping every full coordinate (computed in double).
  void set_origin(const Eigen::Vector3d& new_origin);
  // Moves the origin to the centre of the local bounding box (a good local frame).
  void recentre();
  // Axis-aligned bounds in full coordinates (min, max); zero box when empty.
  std::pair<Eigen::Vector3d, Eigen::Vector3d> bounds() const;
};

}  // namespace jishou
