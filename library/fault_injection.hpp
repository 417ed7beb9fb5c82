// Fault injection for the tests: a point in the code where a test may end the process as kill -9
// would, to prove that nothing is lost or half-written there. Off unless JISHOU_TEST_CRASH is set.
#pragma once
#include <cstddef>

namespace jishou {

// JISHOU_TEST_CRASH = "POINT:N" ends the process with _Exit(137) when `point` is POINT and `count`
// is N. Points: "component" (after the N-th component row is committed), "outputs" (after the
// N-th building's files, before the ledger marks it done), "write" (in the N-th many-file atomic
// write, after its temp files are written and flushed, before any is renamed).
void maybe_test_crash(const char* point, std::size_t count);

}  // namespace jishou
