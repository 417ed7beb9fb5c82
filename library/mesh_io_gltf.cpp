// glTF 2.0 reader (.gltf and .glb) on tinygltf, linked from Debian's libtinygltf (no
// TINYGLTF_IMPLEMENTATION here). tinygltf parses the JSON and resolves buffers; this file checks
// the GLB container, every index into the model and every accessor/bufferView range itself.
#include <cstring>
#include <limits>

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <tiny_gltf.h>

#include "library/error.hpp"
#include "library/mesh_io_detail.hpp"

namespace jishou::mesh_io_detail {
namespace {

using Matrix = Eigen::Matrix4d;

// Images are irrelevant for geometry: accept them without decoding.
bool skip_image(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int, void*) {
  return true;
}

// File-system callbacks that refuse every external file (meshes read from memory).
bool no_file_exists(const std::string&, void*) { return false; }
std::string same_path(const std::string& path, void*) { return path; }
bool no_read(std::vector<unsigned char>*, std::string* err, const std::string& path, void*) {
  if (err) *err += "external file '" + path + "' refused for a glTF read from memory\n";
  return false;
}
bool no_write(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err += "writing refused\n";
  return false;
}

std::uint32_t u32_at(const std::string& b, std::size_t at) {
  const auto* p = reinterpret_cast<const unsigned char*>(b.data()) + at;
  return std::uint32_t{p[0]} | (std::uint32_t{p[1]} << 8) | (std::uint32_t{p[2]} << 16) | (std::uint32_t{p[3]} << 24);
}

// Checks the GLB container before tinygltf sees it (its own checks can overflow).
void check_glb_container(const std::string& b, const std::string& name) {
  if (b.size() < 20) throw DataError(name, fmt::format("GLB of {} bytes is shorter than its 20-byte header", b.size()));
  if (b.compare(0, 4, "glTF") != 0) throw DataError(name, "not a GLB file (magic is not 'glTF')");
  if (u32_at(b, 4) != 2) throw DataError(name, fmt::format("GLB version {} is not supported (only 2)", u32_at(b, 4)));
  if (u32_at(b, 8) != b.size())
    throw DataError(name, fmt::format("GLB header says {} bytes but the file has {}", u32_at(b, 8), b.size()));
  const std::uint64_t json_len = u32_at(b, 12);
  if (u32_at(b, 16) != 0x4E4F534Au) throw DataError(name, "first GLB chunk is not JSON");
  if (20 + json_len > b.size())
    throw DataError(name, fmt::format("GLB JSON chunk of {} bytes runs past the end of the file", json_len));
  const std::uint64_t rest = b.size() - 20 - json_len;
  if (rest == 0) return;
  if (rest < 8) throw DataError(name, "GLB ends inside a chunk header (truncated?)");
  const std::uint64_t bin_len = u32_at(b, static_cast<std::size_t>(20 + json_len));
  if (bin_len > rest - 8)
    throw DataError(name, fmt::format("GLB BIN chunk of {} bytes runs past the end of the file", bin_len));
}

std::size_t component_size(int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_INT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0;
  }
}

// Bytes of one accessor after all range checks: element i starts at base + i * stride.
struct View {
  const unsigned char* base = nullptr;
  std::size_t stride = 0;
  std::size_t count = 0;
};

View accessor_view(const tinygltf::Model& model, int index, int type, const std::string& name, const std::string& what) {
  auto fail = [&](const std::string& problem) { throw DataError(name, what + ": " + problem); };
  if (index < 0 || static_cast<std::size_t>(index) >= model.accessors.size())
    fail(fmt::format("accessor {} does not exist ({} accessors)", index, model.accessors.size()));
  const tinygltf::Accessor& acc = model.accessors[static_cast<std::size_t>(index)];
  if (acc.sparse.isSparse) fail(fmt::format("accessor {} is sparse (not supported)", index));
  if (acc.type != type) fail(fmt::format("accessor {} has the wrong type ({})", index, acc.type));
  const std::size_t comp = component_size(acc.componentType);
  if (comp == 0) fail(fmt::format("accessor {} has unknown component type {}", index, acc.componentType));
  const std::size_t elem = comp * static_cast<std::size_t>(tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(type)));
  if (acc.bufferView < 0 || static_cast<std::size_t>(acc.bufferView) >= model.bufferViews.size())
    fail(fmt::format("accessor {} has bufferView {} ({} exist; accessors without data are not supported)", index,
                     acc.bufferView, model.bufferViews.size()));
  const tinygltf::BufferView& bv = model.bufferViews[static_cast<std::size_t>(acc.bufferView)];
  if (bv.buffer < 0 || static_cast<std::size_t>(bv.buffer) >= model.buffers.size())
    fail(fmt::format("bufferView {} refers to buffer {} ({} exist)", acc.bufferView, bv.buffer, model.buffers.size()));
  const std::size_t buffer_size = model.buffers[static_cast<std::size_t>(bv.buffer)].data.size();
  if (bv.byteOffset > buffer_size || bv.byteLength > buffer_size - bv.byteOffset)
    fail(fmt::format("bufferView {} (offset {}, length {}) exceeds buffer {} of {} bytes", acc.bufferView,
                     bv.byteOffset, bv.byteLength, bv.buffer, buffer_size));
  const std::size_t stride = bv.byteStride == 0 ? elem : bv.byteStride;
  if (stride < elem) fail(fmt::format("bufferView {} stride {} is smaller than an element ({} bytes)", acc.bufferView, stride, elem));
  if (acc.byteOffset > bv.byteLength)
    fail(fmt::format("accessor {} offset {} is beyond its bufferView of {} bytes", index, acc.byteOffset, bv.byteLength));
  const std::size_t avail = bv.byteLength - acc.byteOffset;
  if (acc.count > 0 && (avail < elem || (acc.count - 1) > (avail - elem) / stride))
    fail(fmt::format("accessor {} ({} elements of {} bytes, stride {}) exceeds its bufferView of {} bytes from offset {}",
                     index, acc.count, elem, stride, bv.byteLength, acc.byteOffset));
  View v;
  v.base = model.buffers[static_cast<std::size_t>(bv.buffer)].data.data() + bv.byteOffset + acc.byteOffset;
  v.stride = stride;
  v.count = acc.count;
  return v;
}

template <class T>
T load(const unsigned char* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

Matrix local_matrix(const tinygltf::Node& node, int index, const std::string& name) {
  Matrix m = Matrix::Identity();
  auto fail = [&](const std::string& problem) { throw DataError(name, fmt::format("node {}: {}", index, problem)); };
  if (!node.matrix.empty()) {
    if (node.matrix.size() != 16) fail(fmt::format("matrix has {} numbers, needs 16", node.matrix.size()));
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) m(r, c) = node.matrix[static_cast<std::size_t>(4 * c + r)];  // column-major
  } else {
    Eigen::Affine3d a = Eigen::Affine3d::Identity();
    if (!node.translation.empty()) {
      if (node.translation.size() != 3) fail("translation needs 3 numbers");
      a.translate(Eigen::Vector3d(node.translation[0], node.translation[1], node.translation[2]));
    }
    if (!node.rotation.empty()) {
      if (node.rotation.size() != 4) fail("rotation needs 4 numbers");
      Eigen::Quaterniond q(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);  // x y z w
      const double norm = q.norm();
      if (!(norm > 0.0) || !std::isfinite(norm)) fail("rotation quaternion is zero or not finite");
      a.rotate(q.normalized());
    }
    if (!node.scale.empty()) {
      if (node.scale.size() != 3) fail("scale needs 3 numbers");
      a.scale(Eigen::Vector3d(node.scale[0], node.scale[1], node.scale[2]));
    }
    m = a.matrix();
  }
  if (!m.allFinite()) fail("transform is not finite");
  return m;
}

struct Instance {
  int mesh;
  Matrix world;
};

void collect(const tinygltf::Model& model, int node_index, const Matrix& parent, std::vector<char>& seen,
             std::vector<Instance>& out, const std::string& name, std::size_t depth) {
  if (node_index < 0 || static_cast<std::size_t>(node_index) >= model.nodes.size())
    throw DataError(name, fmt::format("node {} does not exist ({} nodes)", node_index, model.nodes.size()));
  if (seen[static_cast<std::size_t>(node_index)])
    throw DataError(name, fmt::format("node {} is reached twice (glTF nodes must form trees)", node_index));
  if (depth > 1000) throw DataError(name, "node hierarchy deeper than 1000");
  seen[static_cast<std::size_t>(node_index)] = 1;
  const tinygltf::Node& node = model.nodes[static_cast<std::size_t>(node_index)];
  const Matrix world = parent * local_matrix(node, node_index, name);
  if (node.mesh >= 0) out.push_back({node.mesh, world});
  for (const int child : node.children) collect(model, child, world, seen, out, name, depth + 1);
}

void add_primitive(const tinygltf::Model& model, const tinygltf::Primitive& prim, const Instance& inst, bool local,
                   RawMesh& raw, const std::string& name, const std::string& what) {
  const auto pos_it = prim.attributes.find("POSITION");
  if (pos_it == prim.attributes.end()) throw DataError(name, what + ": primitive has no POSITION");
  const View pos = accessor_view(model, pos_it->second, TINYGLTF_TYPE_VEC3, name, what + " POSITION");
  const tinygltf::Accessor& pos_acc = model.accessors[static_cast<std::size_t>(pos_it->second)];
  if (pos_acc.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT)
    throw DataError(name, what + ": POSITION is not float (quantized positions are not supported)");

  const auto base = static_cast<std::int64_t>(raw.positions.size());
  for (std::size_t i = 0; i < pos.count; ++i) {
    const unsigned char* p = pos.base + i * pos.stride;
    const Eigen::Vector4d v(load<float>(p), load<float>(p + 4), load<float>(p + 8), 1.0);
    raw.positions.push_back(local ? v.head<3>() : Eigen::Vector3d((inst.world * v).head<3>()));
  }

  std::vector<std::int64_t> idx;
  if (prim.indices >= 0) {
    const View iv = accessor_view(model, prim.indices, TINYGLTF_TYPE_SCALAR, name, what + " indices");
    const int type = model.accessors[static_cast<std::size_t>(prim.indices)].componentType;
    idx.reserve(iv.count);
    for (std::size_t i = 0; i < iv.count; ++i) {
      const unsigned char* p = iv.base + i * iv.stride;
      switch (type) {
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: idx.push_back(*p); break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: idx.push_back(load<std::uint16_t>(p)); break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: idx.push_back(load<std::uint32_t>(p)); break;
        default: throw DataError(name, what + fmt::format(": index component type {} is not unsigned", type));
      }
    }
  } else {
    idx.resize(pos.count);
    for (std::size_t i = 0; i < pos.count; ++i) idx[i] = static_cast<std::int64_t>(i);
  }
  if (idx.size() % 3 != 0)
    throw DataError(name, what + fmt::format(": {} indices is not a multiple of 3", idx.size()));
  const auto n = static_cast<std::int64_t>(pos.count);
  for (std::size_t t = 0; t < idx.size(); t += 3) {
    std::array<std::int64_t, 3> tri{};
    for (std::size_t c = 0; c < 3; ++c) tri[c] = idx[t + c] < n ? base + idx[t + c] : -1;  // -1: out of range
    raw.triangles.push_back(tri);
  }
}

}  // namespace

RawMesh parse_gltf(const std::string& bytes, const std::string& name, bool binary,
                   const std::filesystem::path* base_dir) {
  if (bytes.empty()) throw DataError(name, "empty file");
  if (bytes.size() > std::numeric_limits<unsigned int>::max()) throw DataError(name, "glTF over 4 GiB");
  if (binary) check_glb_container(bytes, name);

  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&skip_image, nullptr);
  if (!base_dir) loader.SetFsCallbacks({&no_file_exists, &same_path, &no_read, &no_write, nullptr});
  tinygltf::Model model;
  std::string err, warn;
  const std::string dir = base_dir ? base_dir->string() : std::string();
  bool ok = false;
  try {  // tinygltf can throw, e.g. std::out_of_range for a GLB buffer with byteLength 0
    ok = binary ? loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(bytes.data()),
                                              static_cast<unsigned int>(bytes.size()), dir)
                : loader.LoadASCIIFromString(&model, &err, &warn, bytes.data(), static_cast<unsigned int>(bytes.size()),
                                             dir);
  } catch (const std::exception& e) {
    throw DataError(name, std::string("glTF parse error (tinygltf threw): ") + e.what());
  }
  if (!ok) {
    while (!err.empty() && (err.back() == '\n' || err.back() == ' ')) err.pop_back();
    if (err.size() > 400) err = err.substr(0, 400) + "...";
    throw DataError(name, "glTF parse error: " + (err.empty() ? std::string("(no message)") : err));
  }
  if (!model.extensionsRequired.empty()) {
    std::string list;
    for (const auto& e : model.extensionsRequired) list += (list.empty() ? "" : ", ") + e;
    throw DataError(name, "glTF requires unsupported extensions: " + list);
  }

  std::vector<Instance> instances;
  if (!model.scenes.empty()) {
    int scene = model.defaultScene < 0 ? 0 : model.defaultScene;
    if (static_cast<std::size_t>(scene) >= model.scenes.size())
      throw DataError(name, fmt::format("default scene {} does not exist ({} scenes)", scene, model.scenes.size()));
    std::vector<char> seen(model.nodes.size(), 0);
    for (const int root : model.scenes[static_cast<std::size_t>(scene)].nodes)
      collect(model, root, Matrix::Identity(), seen, instances, name, 0);
  } else {
    for (std::size_t m = 0; m < model.meshes.size(); ++m) instances.push_back({static_cast<int>(m), Matrix::Identity()});
  }

  // One common pure translation: keep float positions relative to it (exact round trips).
  bool common_translation = !instances.empty();
  for (const Instance& inst : instances) {
    common_translation = common_translation && inst.world.topLeftCorner<3, 3>() == Eigen::Matrix3d::Identity() &&
                         inst.world.row(3) == Eigen::RowVector4d(0, 0, 0, 1) &&
                         inst.world.col(3) == instances.front().world.col(3);
  }
  RawMesh raw;
  if (common_translation) {
    raw.origin = instances.front().world.col(3).head<3>();
    raw.origin_given = true;
  }
  for (const Instance& inst : instances) {
    if (inst.mesh < 0 || static_cast<std::size_t>(inst.mesh) >= model.meshes.size())
      throw DataError(name, fmt::format("mesh {} does not exist ({} meshes)", inst.mesh, model.meshes.size()));
    const tinygltf::Mesh& mesh = model.meshes[static_cast<std::size_t>(inst.mesh)];
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
      if (mesh.primitives[p].mode != TINYGLTF_MODE_TRIANGLES) continue;  // points, lines, strips, fans skipped
      add_primitive(model, mesh.primitives[p], inst, common_translation, raw, name,
                    fmt::format("mesh {} primitive {}", inst.mesh, p));
    }
  }
  if (raw.triangles.empty()) throw DataError(name, "glTF has no triangle primitive in its scene");
  return raw;
}

}  // namespace jishou::mesh_io_detail
