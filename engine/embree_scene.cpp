#include "engine/embree_scene.hpp"

#include <embree3/rtcore.h>
#include <fmt/format.h>
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>

#include <Eigen/Geometry>
#include <cmath>
#include <mutex>
#include <vector>

namespace jishou {

void validate_mesh_for_sampling(const Mesh& mesh, const std::string& name) {
  if (mesh.faces.empty()) throw DataError(name, "mesh has no triangles");
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    if (!mesh.vertices[i].allFinite()) throw DataError(name, fmt::format("vertex {} is not finite", i));
  }
  if (!mesh.origin.allFinite()) throw DataError(name, "mesh origin is not finite");
  const std::size_t nv = mesh.vertices.size();
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    for (const std::uint32_t v : mesh.faces[f]) {
      if (v >= nv)
        throw DataError(name, fmt::format("face {} refers to vertex {} but the mesh has {} vertices", f, v, nv));
    }
  }
  const double area = mesh.area();
  if (!(area > 0.0) || !std::isfinite(area))
    throw DataError(name, fmt::format("mesh surface area is {} (every triangle degenerate?)", area));
}

namespace {

const char* error_name(RTCError code) {
  switch (code) {
    case RTC_ERROR_NONE: return "no error";
    case RTC_ERROR_UNKNOWN: return "unknown error";
    case RTC_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION: return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY: return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU: return "unsupported CPU";
    case RTC_ERROR_CANCELLED: return "cancelled";
  }
  return "unrecognised error";
}

[[noreturn]] void throw_embree(const std::string& name, RTCError code, const std::string& detail) {
  const std::string msg = fmt::format("{}: Embree {}: {}", name, error_name(code), detail);
  if (code == RTC_ERROR_OUT_OF_MEMORY) throw TemporaryFailure(msg);
  throw EmbreeError(ExitCode::internal, msg);
}

}  // namespace

struct EmbreeScene::Impl {
  std::string name;
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<Eigen::Vector3f> normals;  // per face
  // Sticky first error recorded by the callback (Embree calls it from any thread).
  std::mutex mutex;
  RTCError code = RTC_ERROR_NONE;
  std::string message;

  static void on_error(void* user, RTCError c, const char* str) {
    auto* self = static_cast<Impl*>(user);
    std::lock_guard lock(self->mutex);
    if (self->code == RTC_ERROR_NONE) {
      self->code = c;
      self->message = str ? str : "";
    }
  }
  // Throws the recorded error, or the device's own error code, if any.
  void check(const char* step) {
    RTCError c;
    std::string m;
    {
      std::lock_guard lock(mutex);
      c = code;
      m = message;
    }
    const RTCError dev = rtcGetDeviceError(device);
    if (c == RTC_ERROR_NONE) c = dev;
    if (c != RTC_ERROR_NONE) throw_embree(name, c, fmt::format("{} failed{}{}", step, m.empty() ? "" : ": ", m));
  }
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

EmbreeScene::EmbreeScene(const Mesh& mesh, const std::string& name, const std::string& device_config, bool quick_build)
    : impl_(std::make_unique<Impl>()) {
  validate_mesh_for_sampling(mesh, name);
  Impl& s = *impl_;
  s.name = name;
  s.device = rtcNewDevice(device_config.empty() ? nullptr : device_config.c_str());
  if (!s.device) throw_embree(name, rtcGetDeviceError(nullptr), "cannot create device (config \"" + device_config + "\")");
  rtcSetDeviceErrorFunction(s.device, &Impl::on_error, &s);
  s.check("device creation");

  s.scene = rtcNewScene(s.device);
  s.check("rtcNewScene");
  rtcSetSceneFlags(s.scene, RTC_SCENE_FLAG_ROBUST);  // watertight: no ray slips through shared edges
  if (quick_build) rtcSetSceneBuildQuality(s.scene, RTC_BUILD_QUALITY_LOW);
  RTCGeometry geom = rtcNewGeometry(s.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  s.check("rtcNewGeometry");
  if (quick_build) rtcSetGeometryBuildQuality(geom, RTC_BUILD_QUALITY_LOW);
  auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                         3 * sizeof(float), mesh.vertices.size()));
  auto* ib = static_cast<std::uint32_t*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                 3 * sizeof(std::uint32_t), mesh.faces.size()));
  if (!vb || !ib) {
    rtcReleaseGeometry(geom);
    s.check("buffer allocation");
    throw_embree(name, RTC_ERROR_OUT_OF_MEMORY, "buffer allocation returned null");
  }
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i)
    for (int k = 0; k < 3; ++k) vb[3 * i + std::size_t(k)] = mesh.vertices[i][k];
  s.normals.resize(mesh.faces.size());
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& t = mesh.faces[f];
    for (int k = 0; k < 3; ++k) ib[3 * f + std::size_t(k)] = t[std::size_t(k)];
    const Eigen::Vector3d p0 = mesh.vertices[t[0]].cast<double>();
    const Eigen::Vector3d n = (mesh.vertices[t[1]].cast<double>() - p0).cross(mesh.vertices[t[2]].cast<double>() - p0);
    const double len = n.norm();
    s.normals[f] = len > 0.0 ? Eigen::Vector3f((n / len).cast<float>()) : Eigen::Vector3f::Zero();
  }
  rtcCommitGeometry(geom);
  rtcAttachGeometry(s.scene, geom);
  rtcReleaseGeometry(geom);
  s.check("geometry commit");
  rtcCommitScene(s.scene);
  s.check("scene build");
}

EmbreeScene::~EmbreeScene() = default;
EmbreeScene::EmbreeScene(EmbreeScene&&) noexcept = default;
EmbreeScene& EmbreeScene::operator=(EmbreeScene&&) noexcept = default;

std::size_t EmbreeScene::faces() const { return impl_->normals.size(); }

RayHit EmbreeScene::intersect(const Ray& ray) const {
  if (!ray.origin.allFinite() || !ray.direction.allFinite() || ray.direction.squaredNorm() == 0.0f ||
      std::isnan(ray.tnear) || std::isnan(ray.tfar))
    throw UsageError(fmt::format("{}: ray with a non-finite origin/direction, a zero direction or NaN limits",
                                 impl_->name));
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh{};
  rh.ray.org_x = ray.origin.x();
  rh.ray.org_y = ray.origin.y();
  rh.ray.org_z = ray.origin.z();
  rh.ray.dir_x = ray.direction.x();
  rh.ray.dir_y = ray.direction.y();
  rh.ray.dir_z = ray.direction.z();
  rh.ray.tnear = ray.tnear;
  rh.ray.tfar = ray.tfar;
  rh.ray.time = 0.0f;
  rh.ray.mask = 0xFFFFFFFFu;  // Debian's Embree is built with ray masks: without this every ray misses
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &ctx, &rh);
  RayHit out;
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return out;
  out.hit = true;
  out.t = rh.ray.tfar;
  out.primitive = rh.hit.primID;
  out.normal = impl_->normals[rh.hit.primID];
  return out;
}

void EmbreeScene::intersect(std::span<const Ray> rays, std::span<RayHit> hits) const {
  if (rays.size() != hits.size())
    throw UsageError(fmt::format("{}: {} rays but room for {} hits", impl_->name, rays.size(), hits.size()));
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, rays.size(), 256), [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) hits[i] = intersect(rays[i]);
  });
}

}  // namespace jishou
