// libFuzzer target: LAS reader through read_cloud_bytes (checks in fuzz_checks.hpp).
#include "tests/fuzz/fuzz_checks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  jishou::fuzz::check_cloud_reader(data, size, "las");
  return 0;
}
