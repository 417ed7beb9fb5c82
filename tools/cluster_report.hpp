// Text and JSON forms of a cluster run's task states, shared by `status` and `submit`.
#pragma once
#include <string>

namespace jishou::cli {

// Prints the tasks of the cluster run in `dir` (pending, running, done, failed) on stdout.
void print_cluster_status(const std::string& dir, bool json);

}  // namespace jishou::cli
