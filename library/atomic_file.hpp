// Atomic file output: write to a temp file beside the target, fsync, rename over the target.
// A crash or an exception leaves the old file (or none) in place, never a half-written one.
#pragma once
#include <filesystem>
#include <functional>
#include <ostream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace jishou {

// Calls `write` with a binary stream on a temp file, then fsyncs and renames it onto `path`.
// Creates missing parent folders. Throws TemporaryFailure on I/O errors (the temp is removed).
void write_file_atomic(const std::filesystem::path& path,
                       const std::function<void(std::ostream&)>& write);

// Convenience: atomically writes `content` to `path`.
void write_text_atomic(const std::filesystem::path& path, std::string_view content);

// Many files at once, each atomically as above: all temps written, the file system flushed once
// (syncfs), then each renamed onto its path. Either a file is whole or it is its old self.
void write_files_atomic(const std::vector<std::pair<std::filesystem::path, std::string>>& files);

// Reads a whole file into a string; throws MissingInput if it cannot be opened.
std::string read_file(const std::filesystem::path& path);

}  // namespace jishou
