// libFuzzer target: OFF reader through read_mesh_bytes (checks in fuzz_checks.hpp).
#include "tests/fuzz/fuzz_checks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  jishou::fuzz::check_mesh_reader(data, size, "off");
  return 0;
}
