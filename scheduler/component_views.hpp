// The report's pictures of one fitted component: its crop of the scan (points shaded by depth)
// with the fitted template drawn over it (placed green, rejected red, half transparent), from the
// front (looking back along the way the template faces, +x of its frame) and from the top;
// orthographic, Embree ray cast, a 10 cm scale bar. Deterministic.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "detection/outcome.hpp"
#include "engine/cloud.hpp"
#include "engine/embree_scene.hpp"

namespace jishou {

// The scan's points bucketed in vertical columns of `cell` m (built once per building), so each
// component's crop reads only the columns under it.
class CloudColumns {
 public:
  explicit CloudColumns(const Cloud& scan, double cell = 1.0);
  // Calls f(i) for every point index i whose column meets the box [lo, hi] (survey coordinates, x y).
  template <class F> void visit(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, F&& f) const {
    const int x0 = column(lo.x(), 0), x1 = column(hi.x(), 0), y0 = column(lo.y(), 1), y1 = column(hi.y(), 1);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x)
        for (std::size_t k = start_[std::size_t(y * nx_ + x)]; k < start_[std::size_t(y * nx_ + x) + 1]; ++k) f(order_[k]);
  }

 private:
  int column(double v, int axis) const;
  Eigen::Vector3d lo_;
  double cell_;
  int nx_ = 1, ny_ = 1;
  std::vector<std::size_t> start_;   // CSR: column c holds order_[start_[c] .. start_[c+1])
  std::vector<std::uint32_t> order_;
};

struct ComponentViewSettings {
  int size_px = 128;              // square image side (pixels): the report shows them at 110
  double margin_fraction = 0.35;  // the crop: the fitted box grown by this × its largest extent
  double overlay_alpha = 0.55;    // the template's opacity over the points
};

struct ComponentViews {
  std::vector<unsigned char> front, top;  // RGB, size_px × size_px; empty when the component has no pose
  std::size_t crop_points = 0;            // scan points drawn
};

// Every fitted component of a building (placed or rejected, with a pose) as one Embree scene of
// template instances (each template's hierarchy built once), built once for the preview and the
// report's views: each view casts its rays through its crop only, so neighbours inside show too.
class FittedScene {
 public:
  struct Fitted {
    std::size_t component = 0;  // index into the components given
    bool placed = false;
    Eigen::Vector3d lo, hi;     // the fitted template's box, survey − origin()
    // Corner k (0..7) of that box: bit 0 picks hi.x, bit 1 hi.y, bit 2 hi.z.
    Eigen::Vector3d corner(int k) const {
      return {k & 1 ? hi.x() : lo.x(), k & 2 ? hi.y() : lo.y(), k & 4 ? hi.z() : lo.z()};
    }
  };
  FittedScene(std::span<const ComponentOutcome> comps, const MeshLookup& mesh);
  const Eigen::Vector3d& origin() const { return origin_; }   // the scene's frame is survey − origin
  const std::vector<Fitted>& fitted() const { return fitted_; }  // one per instance, in component order
  bool placed(const RayHit& hit) const { return fitted_[hit.instance].placed; }
  const EmbreeInstances* scene() const { return scene_.get(); }  // null when nothing is fitted

 private:
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  std::vector<Fitted> fitted_;
  std::unique_ptr<EmbreeInstances> scene_;
};

// `c`'s views (`tmpl` its template, for the crop); `columns` (of `scan`) speeds the crop up.
ComponentViews render_component_views(const Cloud& scan, const ComponentOutcome& c, const Mesh& tmpl, const FittedScene& scene,
                                      const ComponentViewSettings& s = {}, const CloudColumns* columns = nullptr);

}  // namespace jishou
