// roof.ifc: IFC4 (ISO 16739-1:2018) as a STEP physical file (ISO 10303-21) of one building:
// project → site → building → storey "roof level" → IfcRoof (the fitted body, its ridges) with one
// IfcBuildingElementProxy per placed component, each drawing its code's template through a
// representation map (or, baked, its own transformed mesh). Metres in the local frame
// (survey − offset); the offset in IfcMapConversion (when a crs is given) and in a site property set.
#pragma once
#include <string>
#include <string_view>

#include "scheduler/export_model.hpp"

namespace jishou {

struct IfcSettings {
  bool baked = false;                          // --ifc-baked: each instance's transformed mesh, no mapped items
  std::string timestamp = "1970-01-01T00:00:00";  // FILE_NAME time stamp: fixed, so one run writes the same bytes
};

// The whole file (deterministic: the same building and settings give the same bytes). DataError on
// text that is not UTF-8, non-finite coordinates, a scale ≤ 0, a template face index out of range,
// a template without triangles, a ridge of fewer than 2 points, or two components with one id.
std::string ifc_text(const ExportBuilding& b, const IfcSettings& s = {});

// A STEP string literal with its quotes: ' and \ doubled, anything outside printable ASCII as
// \X2\hhhh\X0\ (UTF-16 code units, surrogate pairs above U+FFFF). DataError on invalid UTF-8.
std::string ifc_string(std::string_view utf8);
// The 22-character IFC GlobalId (alphabet 0-9A-Za-z_$, first character 2 bits) of 128 bits given as
// 32 hex digits (either case); DataError on anything else.
std::string ifc_guid(std::string_view hex32);
// A STEP real: shortest text that reads back to the same double, always with a '.' ("1.", "1.E-05").
std::string ifc_real(double v);
// ifc_real(v) appended to `out` (no temporaries: the templates' point lists are most of a file).
void append_ifc_real(std::string& out, double v);

}  // namespace jishou
