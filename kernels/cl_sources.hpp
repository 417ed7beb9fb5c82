// The OpenCL C sources of kernels/cl/*.cl, embedded into the binary at build time
// (kernels/embed_cl.cmake); built at run time for the chosen device.
#pragma once
#include <string>
#include <string_view>
#include <vector>

namespace jishou::cl {

struct ClSource {
  std::string name;  // file name, e.g. "fpfh.cl"
  std::string text;  // the file's full text
};

// Every embedded source, in file-name order.
const std::vector<ClSource>& embedded_sources();
// The text of one embedded source; throws UsageError for an unknown name.
const std::string& embedded_source(std::string_view name);

}  // namespace jishou::cl
