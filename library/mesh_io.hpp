// Template mesh files: read OBJ, PLY, STL (ascii/binary), OFF (+COFF/NOFF/4OFF...), glTF/GLB;
// write binary PLY or GLB. Readers clean the mesh: triangles with an out-of-range index, a
// non-finite corner or zero area are dropped and counted; non-finite vertices are removed.
#pragma once
#include <cstddef>
#include <filesystem>
#include <string>

#include "library/mesh.hpp"

namespace jishou {

// What a reader found. `triangles_read` counts triangles in the file (polygons fan-split),
// before cleaning; mesh.faces.size() == triangles_read - the three dropped counts.
struct MeshFileInfo {
  std::string format;                  // "obj", "ply", "stl-ascii", "stl-binary", "off", "gltf", "glb"
  std::size_t triangles_read = 0;
  std::size_t dropped_degenerate = 0;  // repeated index, or exactly zero cross product in float
  std::size_t dropped_nonfinite = 0;   // a corner is NaN/Inf (or overflows float after the origin)
  std::size_t dropped_bad_index = 0;   // a corner index is out of range (PLY: faces read_ply dropped)
};

// Reads a mesh, format from the extension (.obj .ply .stl .off .gltf .glb, any case).
// Origin: zero when every coordinate is within +-1000, else the bounding-box centre rounded to
// integers (glTF: the common node translation when every instance is a pure translation, which
// gives write_mesh → read_mesh round trips bit for bit). glTF: all TRIANGLES primitives of the
// default scene with node transforms applied (every mesh untransformed when there is no scene).
// STL: bit-identical corner positions are merged into one vertex.
// Throws MissingInput when the file cannot be opened; DataError("FILE: problem") when it is
// malformed, lies about its sizes, or has no triangle left after cleaning.
Mesh read_mesh(const std::filesystem::path& path, MeshFileInfo* info = nullptr);

// Same from bytes in memory (fuzzing, embedded data): format "stl", "off", "obj", "ply", "glb" or
// "gltf" (external glTF buffers are refused); `name` is used in error messages.
Mesh read_mesh_bytes(const std::string& bytes, const std::string& name, const std::string& format,
                     MeshFileInfo* info = nullptr);

// Writes .ply (binary little endian; origin folded into double positions when non-zero, float
// otherwise) or .glb (see write_glb_bytes), atomically. UsageError for another extension, an
// empty mesh, a face index out of range or a non-finite vertex.
struct MeshWriteSettings {
  std::string comment;  // PLY: one "comment" header line (provenance); GLB: not written
};
void write_mesh(const std::filesystem::path& path, const Mesh& mesh, const MeshWriteSettings& settings = {});

// A glTF 2.0 binary: one node (translation = mesh.origin, omitted when zero) holding one mesh,
// float POSITION with min/max, UNSIGNED_INT indices, mode TRIANGLES. Same checks as write_mesh.
std::string write_glb_bytes(const Mesh& mesh);

}  // namespace jishou
