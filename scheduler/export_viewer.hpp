// viewer.html: the web viewer (web/viewer.html, its script web/dist/viewer.js bundled with three.js
// by scripts/build_web.sh at setup) with the building's roof.glb embedded, so the page opens as a
// file in any browser and from any static server, offline.
#pragma once
#include <filesystem>
#include <string>
#include <string_view>

namespace jishou {

struct ViewerAssets {
  std::string page;    // the template: {{TITLE}}, {{BUNDLE}}, {{GLB_BASE64}}
  std::string bundle;  // the viewer script
};

// The folder of the web assets: $JISHOU_WEB_DIR, else the source tree's web/ (set at build time).
std::filesystem::path viewer_assets_dir();
// Reads the template and the bundle from `dir`; MissingInput naming the file (and the setup step
// that makes it) when one is absent or empty.
ViewerAssets load_viewer_assets(const std::filesystem::path& dir = viewer_assets_dir());

// RFC 4648 base64 (with padding).
std::string base64(std::string_view bytes);
// The page: the title HTML-escaped, the bundle with "</script" written "<\/script", the GLB in base64.
std::string viewer_html(const ViewerAssets& assets, std::string_view glb, std::string_view title);

}  // namespace jishou
