// SHA-256 digests (OpenSSL EVP) as 64 lower-case hex digits: the catalogue's mesh hashes.
#pragma once
#include <filesystem>
#include <string>
#include <string_view>

namespace jishou {

std::string sha256_hex(std::string_view bytes);
// Digest of a file's bytes; throws MissingInput when it cannot be read.
std::string sha256_file_hex(const std::filesystem::path& path);

}  // namespace jishou
