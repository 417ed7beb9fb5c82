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
// Creates missing parent folders. On failure the temp is removed and the error says the path and
// errno's kind (throw_output_error: "disk full" and passing faults 75, the rest 73).
void write_file_atomic(const std::filesystem::path& path,
                       const std::function<void(std::ostream&)>& write);

// Convenience: atomically writes `content` to `path`.
void write_text_atomic(const std::filesystem::path& path, std::string_view content);

// Many files at once, each atomically as above: all temps written, the file system flushed once
// (syncfs), then each renamed onto its path. Either a file is whole or it is its old self.
void write_files_atomic(const std::vector<std::pair<std::filesystem::path, std::string>>& files);

// Removes from folder `dir` the temp files atomic writes of other processes left there (a process
// killed between writing and renaming); returns how many. Only for a folder no other process is
// writing (a run holds its folder's lock).
std::size_t remove_stale_temps(const std::filesystem::path& dir);

// Throws UsageError when `dir` exists and holds anything (its first entry named), unless `force`:
// a command writes only into a new or empty folder, never over files it did not make.
// OutputError when `dir` is a file or cannot be read.
void refuse_non_empty_folder(const std::filesystem::path& dir, bool force, const std::string& force_flag = "--force");

// Reads a whole file into a string; throws MissingInput if it cannot be opened.
std::string read_file(const std::filesystem::path& path);

}  // namespace jishou
