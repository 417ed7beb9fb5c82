// libFuzzer target: PCD reader (ascii, binary, binary_compressed) through read_cloud_bytes (checks in fuzz_checks.hpp).
#include "tests/fuzz/fuzz_checks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  jishou::fuzz::check_cloud_reader(data, size, "pcd");
  return 0;
}
