#include "detection/imaging_module.hpp"

#include <dlfcn.h>
#include <fmt/format.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>

#include "library/error.hpp"

namespace jishou {
namespace fs = std::filesystem;

namespace {

constexpr const char* kModuleFile = "libjishou_imaging.so";
constexpr const char* kModuleEnv = "JISHOU_IMAGING_MODULE";
constexpr const char* kEntry = "jishou_imaging_module";

std::vector<fs::path> places() {
  std::vector<fs::path> out;
  if (const char* env = std::getenv(kModuleEnv); env && *env) {
    out.emplace_back(env);
    return out;  // an explicit choice is the only one: never fall back to another module silently
  }
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) out.push_back(self.parent_path() / kModuleFile);
#ifdef JISHOU_IMAGING_BUILD_PATH
  if (out.empty() || out.front() != fs::path(JISHOU_IMAGING_BUILD_PATH)) out.emplace_back(JISHOU_IMAGING_BUILD_PATH);
#endif
  return out;
}

const ImagingModule* load(std::string& why) {
  for (const fs::path& p : places()) {
    std::error_code ec;
    if (!fs::exists(p, ec)) {
      why += fmt::format("\n  {}: not there", p.string());
      continue;
    }
    void* handle = ::dlopen(p.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      const char* e = ::dlerror();
      why += fmt::format("\n  {}: {}", p.string(), e ? e : "dlopen failed");
      continue;
    }
    using Entry = const ImagingModule* (*)();
    auto entry = reinterpret_cast<Entry>(::dlsym(handle, kEntry));
    const ImagingModule* m = entry ? entry() : nullptr;
    if (m && m->api() == kImagingApi) return m;  // the handle stays open for the process's life
    why += fmt::format("\n  {}: {}", p.string(),
                       m ? fmt::format("API {} (this build wants {}): a module of another build", m->api(), kImagingApi)
                         : fmt::format("no {}() in it", kEntry));
    ::dlclose(handle);
  }
  return nullptr;
}

}  // namespace

const ImagingModule& imaging() {
  static std::once_flag once;
  static const ImagingModule* module = nullptr;
  static std::string why;
  std::call_once(once, [] { module = load(why); });
  if (!module)
    throw Error(ExitCode::internal,
                fmt::format("cannot load {} (images and the detector need it; it is built next to jishou, or set {}):{}",
                            kModuleFile, kModuleEnv, why));
  return *module;
}

}  // namespace jishou
