#include "engine/embree_scene.hpp"

#include <embree3/rtcore.h>
#include <fmt/format.h>
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>

#include <Eigen/Geometry>
#include <cmath>
#include <functional>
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

constexpr std::size_t kStreamRays = 1024;  // rays per rtcIntersect1M call (Embree splits them into packets)

// A device with its sticky first error (Embree calls the callback from any thread).
struct Device {
  std::string name;
  RTCDevice device = nullptr;
  std::mutex mutex;
  RTCError code = RTC_ERROR_NONE;
  std::string message;

  Device(const std::string& n, const std::string& config) : name(n) {
    device = rtcNewDevice(config.empty() ? nullptr : config.c_str());
    if (!device) throw_embree(name, rtcGetDeviceError(nullptr), "cannot create device (config \"" + config + "\")");
    rtcSetDeviceErrorFunction(device, &Device::on_error, this);
    check("device creation");
  }
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;
  ~Device() {
    if (device) rtcReleaseDevice(device);
  }
  static void on_error(void* user, RTCError c, const char* str) {
    auto* self = static_cast<Device*>(user);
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
  // A new robust (watertight: no ray slips through shared edges) scene.
  RTCScene new_scene() {
    RTCScene scene = rtcNewScene(device);
    check("rtcNewScene");
    rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
    return scene;
  }
};

// Attaches `mesh` (validated, named `what`) to `scene` as triangles; returns its unit face normals.
std::vector<Eigen::Vector3f> attach_triangles(Device& d, RTCScene scene, const Mesh& mesh, const std::string& what) {
  validate_mesh_for_sampling(mesh, what);
  RTCGeometry geom = rtcNewGeometry(d.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  d.check("rtcNewGeometry");
  auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                         3 * sizeof(float), mesh.vertices.size()));
  auto* ib = static_cast<std::uint32_t*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                 3 * sizeof(std::uint32_t), mesh.faces.size()));
  if (!vb || !ib) {
    rtcReleaseGeometry(geom);
    d.check("buffer allocation");
    throw_embree(what, RTC_ERROR_OUT_OF_MEMORY, "buffer allocation returned null");
  }
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i)
    for (int k = 0; k < 3; ++k) vb[3 * i + std::size_t(k)] = mesh.vertices[i][k];
  std::vector<Eigen::Vector3f> normals(mesh.faces.size());
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& t = mesh.faces[f];
    for (int k = 0; k < 3; ++k) ib[3 * f + std::size_t(k)] = t[std::size_t(k)];
    const Eigen::Vector3d p0 = mesh.vertices[t[0]].cast<double>();
    const Eigen::Vector3d n = (mesh.vertices[t[1]].cast<double>() - p0).cross(mesh.vertices[t[2]].cast<double>() - p0);
    const double len = n.norm();
    normals[f] = len > 0.0 ? Eigen::Vector3f((n / len).cast<float>()) : Eigen::Vector3f::Zero();
  }
  rtcCommitGeometry(geom);
  rtcAttachGeometry(scene, geom);
  rtcReleaseGeometry(geom);
  d.check("geometry commit");
  return normals;
}

// Embree's ray for `ray` (UsageError for a non-finite or zero ray, naming the scene).
RTCRayHit to_embree(const Ray& ray, const std::string& name) {
  if (!ray.origin.allFinite() || !ray.direction.allFinite() || ray.direction.squaredNorm() == 0.0f ||
      std::isnan(ray.tnear) || std::isnan(ray.tfar))
    throw UsageError(fmt::format("{}: ray with a non-finite origin/direction, a zero direction or NaN limits", name));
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
  return rh;
}

// `ray` traced alone through `scene`.
RTCRayHit intersect1(RTCScene scene, const Ray& ray, const std::string& name) {
  RTCRayHit rh = to_embree(ray, name);
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  rtcIntersect1(scene, &ctx, &rh);
  return rh;
}

void intersect_all(std::span<const Ray> rays, std::span<RayHit> hits, const std::string& name,
                   const std::function<RayHit(const Ray&)>& one) {
  if (rays.size() != hits.size())
    throw UsageError(fmt::format("{}: {} rays but room for {} hits", name, rays.size(), hits.size()));
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, rays.size(), 256), [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) hits[i] = one(rays[i]);
  });
}

}  // namespace

struct EmbreeScene::Impl {
  Device device;
  RTCScene scene = nullptr;
  std::vector<Eigen::Vector3f> normals;  // per face
  Impl(const std::string& name, const std::string& config) : device(name, config) {}
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
  }
};

EmbreeScene::EmbreeScene(const Mesh& mesh, const std::string& name, const std::string& device_config) {
  impl_ = std::make_unique<Impl>(name, device_config);
  Impl& s = *impl_;
  s.scene = s.device.new_scene();
  s.normals = attach_triangles(s.device, s.scene, mesh, name);
  rtcCommitScene(s.scene);
  s.device.check("scene build");
}

EmbreeScene::~EmbreeScene() = default;
EmbreeScene::EmbreeScene(EmbreeScene&&) noexcept = default;
EmbreeScene& EmbreeScene::operator=(EmbreeScene&&) noexcept = default;

std::size_t EmbreeScene::faces() const { return impl_->normals.size(); }

RayHit EmbreeScene::intersect(const Ray& ray) const {
  const RTCRayHit rh = intersect1(impl_->scene, ray, impl_->device.name);
  RayHit out;
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return out;
  out.hit = true;
  out.t = rh.ray.tfar;
  out.primitive = rh.hit.primID;
  out.normal = impl_->normals[rh.hit.primID];
  return out;
}

void EmbreeScene::intersect(std::span<const Ray> rays, std::span<RayHit> hits) const {
  intersect_all(rays, hits, impl_->device.name, [this](const Ray& r) { return intersect(r); });
}

struct EmbreeInstances::Impl {
  Device device;
  std::vector<RTCScene> prototypes;                        // one hierarchy each
  RTCScene scene = nullptr;                                // the instances of them
  std::vector<std::vector<Eigen::Vector3f>> normals;       // per prototype, per face (its frame)
  std::vector<std::uint32_t> prototype_of;                 // per instance
  std::vector<Eigen::Matrix3f> normal_map;                 // per instance: A^-T
  bool streams = false;                                    // rtcIntersect1M there (Embree built with packets)
  explicit Impl(const std::string& name) : device(name, "") {
    streams = rtcGetDeviceProperty(device.device, RTC_DEVICE_PROPERTY_RAY_STREAM_SUPPORTED) != 0;
  }
  // The hit of an intersected ray: instance, face of its prototype, normal in the scene's frame.
  RayHit hit_of(const RTCRayHit& rh) const {
    RayHit out;
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID || rh.hit.instID[0] == RTC_INVALID_GEOMETRY_ID) return out;
    const std::uint32_t i = rh.hit.instID[0];
    out.hit = true;
    out.t = rh.ray.tfar;
    out.instance = i;
    out.primitive = rh.hit.primID;
    out.normal = (normal_map[i] * normals[prototype_of[i]][rh.hit.primID]).normalized();
    return out;
  }
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    for (RTCScene p : prototypes) rtcReleaseScene(p);
  }
};

EmbreeInstances::EmbreeInstances(std::span<const Mesh* const> protos, std::span<const Instance> instances,
                                 const std::string& name) {
  for (std::size_t i = 0; i < instances.size(); ++i) {
    const Instance& in = instances[i];
    if (in.prototype >= protos.size())
      throw UsageError(fmt::format("{}: instance {} of prototype {} but there are {}", name, i, in.prototype, protos.size()));
    const Eigen::Matrix3d a = in.transform.leftCols<3>();
    if (!in.transform.allFinite() || !(std::abs(a.determinant()) > 0))
      throw UsageError(fmt::format("{}: instance {} has a singular or non-finite transform", name, i));
  }
  impl_ = std::make_unique<Impl>(name);
  Impl& s = *impl_;
  for (std::size_t p = 0; p < protos.size(); ++p) {
    s.prototypes.push_back(s.device.new_scene());
    s.normals.push_back(attach_triangles(s.device, s.prototypes.back(), *protos[p], fmt::format("{}:{}", name, p)));
    rtcCommitScene(s.prototypes.back());
    s.device.check("prototype build");
  }
  s.scene = s.device.new_scene();
  for (std::size_t i = 0; i < instances.size(); ++i) {
    const Instance& in = instances[i];
    const Mesh& m = *protos[in.prototype];
    // The prototype's vertices are local (minus its origin): the instance adds A·origin.
    Eigen::Matrix<float, 3, 4> xfm;
    xfm.leftCols<3>() = in.transform.leftCols<3>().cast<float>();
    xfm.col(3) = (in.transform.leftCols<3>() * m.origin + in.transform.col(3)).cast<float>();
    RTCGeometry g = rtcNewGeometry(s.device.device, RTC_GEOMETRY_TYPE_INSTANCE);
    s.device.check("rtcNewGeometry(instance)");
    rtcSetGeometryInstancedScene(g, s.prototypes[in.prototype]);
    rtcSetGeometryTransform(g, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, xfm.data());
    rtcCommitGeometry(g);
    rtcAttachGeometryByID(s.scene, g, unsigned(i));
    rtcReleaseGeometry(g);
    s.device.check("instance commit");
    s.prototype_of.push_back(in.prototype);
    s.normal_map.push_back(in.transform.leftCols<3>().inverse().transpose().cast<float>());
  }
  rtcCommitScene(s.scene);
  s.device.check("scene build");
}

EmbreeInstances::~EmbreeInstances() = default;
EmbreeInstances::EmbreeInstances(EmbreeInstances&&) noexcept = default;
EmbreeInstances& EmbreeInstances::operator=(EmbreeInstances&&) noexcept = default;

std::size_t EmbreeInstances::instances() const { return impl_->prototype_of.size(); }

RayHit EmbreeInstances::intersect(const Ray& ray) const {
  return impl_->hit_of(intersect1(impl_->scene, ray, impl_->device.name));
}


void EmbreeInstances::intersect(std::span<const Ray> rays, std::span<RayHit> hits) const {
  if (rays.size() != hits.size())
    throw UsageError(fmt::format("{}: {} rays but room for {} hits", impl_->device.name, rays.size(), hits.size()));
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, rays.size(), kStreamRays), [&](const auto& r) {
    intersect_coherent(rays.subspan(r.begin(), r.size()), hits.subspan(r.begin(), r.size()));
  });
}

void EmbreeInstances::intersect_coherent(std::span<const Ray> rays, std::span<RayHit> hits) const {
  if (rays.size() != hits.size())
    throw UsageError(fmt::format("{}: {} rays but room for {} hits", impl_->device.name, rays.size(), hits.size()));
  if (!impl_->streams) {
    for (std::size_t i = 0; i < rays.size(); ++i) hits[i] = intersect(rays[i]);
    return;
  }
  std::vector<RTCRayHit> rh(rays.size());
  for (std::size_t i = 0; i < rays.size(); ++i) rh[i] = to_embree(rays[i], impl_->device.name);
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  for (std::size_t at = 0; at < rh.size(); at += kStreamRays)
    rtcIntersect1M(impl_->scene, &ctx, rh.data() + at, unsigned(std::min(kStreamRays, rh.size() - at)), sizeof(RTCRayHit));
  for (std::size_t i = 0; i < rays.size(); ++i) hits[i] = impl_->hit_of(rh[i]);
}

}  // namespace jishou
