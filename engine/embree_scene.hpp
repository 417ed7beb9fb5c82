// Embree 3 ray casting against a Mesh, or against many placed copies of a few meshes (instances):
// RAII device + scene, Embree errors turned into exceptions. Rays of an EmbreeScene live in the
// mesh's LOCAL frame (mesh.vertices, i.e. full coordinates minus mesh.origin). After
// construction every query is const and safe to call from many threads at once.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <string>

#include "library/error.hpp"
#include "library/mesh.hpp"

namespace jishou {

// An error Embree itself reported (device creation, build); exit 70, or 75 for out of memory.
class EmbreeError : public Error {
 public:
  using Error::Error;
};

struct Ray {
  Eigen::Vector3f origin = Eigen::Vector3f::Zero();     // local mesh frame (m)
  Eigen::Vector3f direction = Eigen::Vector3f::UnitZ();  // need not be unit; t is in its units
  float tnear = 0.0f;                                     // hits with t < tnear are ignored
  float tfar = std::numeric_limits<float>::infinity();    // hits with t > tfar are ignored
};

struct RayHit {
  bool hit = false;
  float t = std::numeric_limits<float>::infinity();  // hit = origin + t * direction
  std::uint32_t primitive = 0;                       // face index into mesh.faces (of the instance's prototype)
  std::uint32_t instance = 0;                        // the instance hit (EmbreeInstances); 0 for an EmbreeScene
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();  // unit (v1-v0)x(v2-v0) of that face, not flipped (scene frame)
};

// Throws DataError("NAME: problem") for a mesh with no faces, an out-of-range index, a non-finite
// vertex or zero total area; EmbreeError when Embree fails. Keeps a copy of the face normals.
class EmbreeScene {
 public:
  // `device_config` is passed to rtcNewDevice (e.g. "threads=1"); empty for the defaults.
  explicit EmbreeScene(const Mesh& mesh, const std::string& name = "mesh", const std::string& device_config = "");
  ~EmbreeScene();
  EmbreeScene(EmbreeScene&&) noexcept;
  EmbreeScene& operator=(EmbreeScene&&) noexcept;

  std::size_t faces() const;
  // Closest hit of one ray (ray.mask is set to all ones inside).
  RayHit intersect(const Ray& ray) const;
  // Closest hits of many rays, in parallel (oneTBB); hits.size() must equal rays.size().
  void intersect(std::span<const Ray> rays, std::span<RayHit> hits) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Placed copies of a few prototype meshes as one two-level scene: each prototype's hierarchy is
// built once however many times it is placed (a building's components share a dozen templates).
// Rays live in the scene's frame; an instance maps its prototype's FULL coordinates into it.
class EmbreeInstances {
 public:
  struct Instance {
    std::uint32_t prototype = 0;
    Eigen::Matrix<double, 3, 4> transform = Eigen::Matrix<double, 3, 4>::Identity();  // [A | t]: p -> A p + t
  };
  // Throws as EmbreeScene does for a bad prototype (named NAME:PROTOTYPE-INDEX), UsageError for an
  // instance of a missing prototype or a singular or non-finite transform.
  EmbreeInstances(std::span<const Mesh* const> prototypes, std::span<const Instance> instances,
                  const std::string& name = "instances");
  ~EmbreeInstances();
  EmbreeInstances(EmbreeInstances&&) noexcept;
  EmbreeInstances& operator=(EmbreeInstances&&) noexcept;

  std::size_t instances() const;
  // Closest hit: `instance` and `primitive` (a face of its prototype), the normal in the scene's frame.
  RayHit intersect(const Ray& ray) const;
  // Closest hits of many rays, in parallel (oneTBB) streams of neighbours in the order given;
  // hits.size() must equal rays.size().
  void intersect(std::span<const Ray> rays, std::span<RayHit> hits) const;
  // The same hits on the calling thread as one coherent stream (rays of a picture, side by side:
  // Embree traces them in packets where its build has them).
  void intersect_coherent(std::span<const Ray> rays, std::span<RayHit> hits) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Throws DataError("NAME: problem") unless the mesh has faces, every index is in range, every
// vertex is finite and the total area is > 0 (what EmbreeScene and the samplers require).
void validate_mesh_for_sampling(const Mesh& mesh, const std::string& name);

}  // namespace jishou
