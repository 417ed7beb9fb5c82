#include "kernels/cl_sources.hpp"

#include <fmt/format.h>

#include "library/error.hpp"

namespace jishou::cl {

const std::string& embedded_source(std::string_view name) {
  for (const ClSource& s : embedded_sources())
    if (s.name == name) return s.text;
  throw UsageError(fmt::format("no embedded OpenCL source named {}", name));
}

}  // namespace jishou::cl
