// The synthetic scene's slopes: a fan covers a convex polygon exactly and a non-convex one is
// refused (a gable-and-hip's front slope turns back at its gable feet: fanned whole, it laid a
// phantom wedge of slope over the end skirt).
#include <gtest/gtest.h>

#include <stdexcept>

#include "synth/scene_mesh.hpp"

namespace {
using Eigen::Vector3d;
using jishou::synth_detail::add_slope;
using jishou::synth_detail::SceneMesh;

// Plan area of the mesh's triangles (all facing up).
double plan_area(const SceneMesh& s) {
  double a = 0;
  for (const auto& f : s.mesh.faces) {
    const Vector3d p = s.mesh.vertices[f[0]].cast<double>(), q = s.mesh.vertices[f[1]].cast<double>(),
                   r = s.mesh.vertices[f[2]].cast<double>();
    a += 0.5 * std::abs((q - p).head<2>().x() * (r - p).head<2>().y() - (q - p).head<2>().y() * (r - p).head<2>().x());
  }
  return a;
}

TEST(SceneMesh, ConvexSlopeIsCoveredANonConvexOneRefused) {
  SceneMesh s;
  // A trapezoid 14 m by 2 m at the eave, 10 m at the top: 24 m² in plan.
  add_slope(s, {{-7, -4, 0}, {7, -4, 0}, {5, -2, 1}, {-5, -2, 1}}, 0.0);
  EXPECT_NEAR(plan_area(s), 24.0, 1e-3);  // float vertices: a few µm² per triangle
  // The old front slope of a gable-and-hip: reflex at both gable feet.
  SceneMesh t;
  EXPECT_THROW(add_slope(t, {{-7, -4, 0}, {7, -4, 0}, {5, -2, 1}, {5, 0, 2}, {-5, 0, 2}, {-5, -2, 1}}), std::logic_error);
  EXPECT_TRUE(t.mesh.faces.empty());
}

}  // namespace
