#include "tools/template_source.hpp"

#include <filesystem>

#include "library/catalogue.hpp"
#include "library/codes.hpp"
#include "library/error.hpp"
#include "library/mesh_io.hpp"
#include "tools/library_choice.hpp"
#include <fmt/format.h>

namespace jishou::cli {
namespace fs = std::filesystem;

TemplateSource resolve_template(const std::string& arg, const std::string& library_dir) {
  TemplateSource src;
  src.label = arg;
  if (fs::exists(arg) || arg.find('/') != std::string::npos || arg.find('.') != std::string::npos) {
    src.mesh = read_mesh(arg);
    return src;
  }
  const Library lib = open_library_or_starter(library_dir);
  const Entry* e = lib.find(arg);
  if (!e) {
    parse_code(arg);  // a malformed code gets the schema's message naming the bad block
    throw DataError(fmt::format("template '{}': no such code in the library {}", arg, lib.dir.string()));
  }
  src.mesh = load_mesh(lib, *e);
  src.scale_prior = nominal_scale(*e, src.mesh);
  src.tolerance_m = lod_tolerance_m(e->lod);
  src.up_axis = Eigen::Vector3d::UnitZ();  // load_mesh turns every template z up
  return src;
}

}  // namespace jishou::cli
