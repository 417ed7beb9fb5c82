#include "library/fault_injection.hpp"

#include <cstdlib>
#include <string>

namespace jishou {

void maybe_test_crash(const char* point, std::size_t count) {
  const char* env = std::getenv("JISHOU_TEST_CRASH");
  if (!env) return;
  const std::string s(env);
  const auto colon = s.find(':');
  if (colon == std::string::npos || s.substr(0, colon) != point) return;
  if (std::strtoull(s.c_str() + colon + 1, nullptr, 10) == count) std::_Exit(137);
}

}  // namespace jishou
