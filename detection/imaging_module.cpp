#include "detection/imaging_module.hpp"

#include <dlfcn.h>
#include <fmt/format.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <opencv2/core/version.hpp>

#include "library/error.hpp"

namespace jishou {
namespace fs = std::filesystem;

namespace {

constexpr const char* kModuleFile = "libjishou_imaging.so";
constexpr const char* kModuleEnv = "JISHOU_IMAGING_MODULE";
constexpr const char* kEntry = "jishou_imaging_module";
constexpr const char* kHandshake = "jishou_imaging_handshake";

const std::string& handshake() {
  static const std::string h = imaging_handshake_of(CV_VERSION, JISHOU_IMAGING_BUILD_ID);
  return h;
}

struct Places {
  std::vector<fs::path> paths;
  bool from_env = false;
};

Places places() {
  Places out;
  std::error_code ec;
  if (const char* env = std::getenv(kModuleEnv); env && *env) {
    out.paths.push_back(fs::absolute(env, ec));  // dlopen would search the library path for a bare name
    out.from_env = true;
    return out;
  }
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) out.paths.push_back(self.parent_path() / kModuleFile);
  const fs::path built(JISHOU_IMAGING_BUILD_PATH);
  if (out.paths.empty() || out.paths.front() != built) out.paths.push_back(built);
  return out;
}

// Opens the module at `p`; nullptr with `why` set when it cannot be used. The handle stays open
// for the process's life (the libraries it loaded have run their start-up code).
const ImagingModule* open_module(const fs::path& p, std::string& why) {
  void* handle = ::dlopen(p.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) {
    const char* e = ::dlerror();
    why = e ? e : "dlopen failed";
    return nullptr;
  }
  using Handshake = const char* (*)();
  auto shake = reinterpret_cast<Handshake>(::dlsym(handle, kHandshake));
  if (!shake) {
    why = fmt::format("no {}(): not a jishou imaging module", kHandshake);
    return nullptr;
  }
  if (const std::string theirs = shake(); theirs != handshake()) {
    why = fmt::format("a module of another build ({}; this one is {})", theirs, handshake());
    return nullptr;
  }
  using Entry = const ImagingModule* (*)();
  auto entry = reinterpret_cast<Entry>(::dlsym(handle, kEntry));
  if (!entry) why = fmt::format("no {}() in it", kEntry);
  return entry ? entry() : nullptr;
}

const ImagingModule* load(std::string& why) {
  const Places ps = places();
  for (const fs::path& p : ps.paths) {
    std::error_code ec;
    if (!fs::exists(p, ec)) {
      why += fmt::format("\n  {}: not there", p.string());
      continue;
    }
    std::string problem;
    if (const ImagingModule* m = open_module(p, problem)) return m;
    why += fmt::format("\n  {}: {}", p.string(), problem);
    return nullptr;  // a module that is there but unusable is an error, not a reason to take another
  }
  if (ps.from_env) why += fmt::format("\n  (${} is set: its path is the only one tried)", kModuleEnv);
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
                fmt::format("cannot load {} (reading or writing images and the detector need it; it is built next "
                            "to jishou, ${} names another):{}",
                            kModuleFile, kModuleEnv, why));
  return *module;
}

}  // namespace jishou
