#include "detection/image_file.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <atomic>

#include "detection/imaging_module.hpp"
#include "library/atomic_file.hpp"
#include "library/error.hpp"

namespace jishou {
namespace fs = std::filesystem;

void write_image_atomic(const fs::path& path, const std::vector<unsigned char>& rgb, int width, int height,
                        const ImageWriteSettings& settings) {
  static std::atomic<unsigned> counter{0};
  // The encoder writes a file: a temp one with the target's extension, read back, then written
  // atomically (fsync + rename) where it belongs.
  const fs::path tmp = path.parent_path() / fmt::format(".{}.{}.{}{}", path.filename().string(), ::getpid(),
                                                        counter++, path.extension().string());
  const ImagingModule& im = imaging();
  fs::create_directories(path.parent_path());
  std::string err;
  if (!im.write_rgb(tmp.string(), rgb.data(), width, height, settings.compression, settings.software, err)) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw TemporaryFailure(fmt::format("{}: writing the image failed: {}", path.string(), err));
  }
  const std::string bytes = read_file(tmp);
  std::error_code ec;
  fs::remove(tmp, ec);
  write_text_atomic(path, bytes);
}

}  // namespace jishou
