#include "detection/image_file.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <OpenImageIO/imageio.h>
#include <atomic>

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
  fs::create_directories(path.parent_path());
  {
    auto out = OIIO::ImageOutput::create(tmp.string());
    if (!out) throw TemporaryFailure(fmt::format("{}: OpenImageIO cannot write this format: {}", path.string(), OIIO::geterror()));
    OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::UINT8);
    if (!settings.compression.empty()) spec.attribute("Compression", settings.compression);
    spec.attribute("Software", settings.software);
    if (!out->open(tmp.string(), spec) || !out->write_image(OIIO::TypeDesc::UINT8, rgb.data()) || !out->close()) {
      const std::string err = out->geterror();
      std::error_code ec;
      fs::remove(tmp, ec);
      throw TemporaryFailure(fmt::format("{}: writing the image failed: {}", path.string(), err));
    }
  }
  const std::string bytes = read_file(tmp);
  std::error_code ec;
  fs::remove(tmp, ec);
  write_text_atomic(path, bytes);
}

}  // namespace jishou
