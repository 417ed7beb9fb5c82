// Image files written atomically: an 8-bit RGB image encoded by OpenImageIO (format from the
// extension: .png, .jpg) into a temp file beside the target, then fsynced and renamed onto it
// (library/atomic_file.hpp). A crash leaves the old file or none, never a cut one.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

namespace jishou {

struct ImageWriteSettings {
  std::string software = "jishou";  // the file's Software attribute
  std::string compression;          // OpenImageIO "Compression" attribute (e.g. "jpeg:92"); empty: the default
};

// `rgb` holds width × height × 3 bytes, rows top down. TemporaryFailure on I/O errors.
void write_image_atomic(const std::filesystem::path& path, const std::vector<unsigned char>& rgb, int width, int height,
                        const ImageWriteSettings& settings = {});

}  // namespace jishou
