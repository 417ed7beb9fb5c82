// main() of the jishou benchmarks: prints the machine's core count (hardware threads and the CPUs
// granted to the process) first and adds both to the report's context, then runs the benchmarks.
#pragma once
#include <benchmark/benchmark.h>

#include <cstdio>
#include <string>
#include <thread>

#include "library/cpus.hpp"

namespace jishou::perf {

inline int run_benchmarks(int argc, char** argv) {
  const unsigned hw = std::thread::hardware_concurrency();
  const int granted = granted_cpus();
  std::printf("cores: %u hardware threads, %d granted to this process\n", hw, granted);
  benchmark::AddCustomContext("hardware_threads", std::to_string(hw));
  benchmark::AddCustomContext("granted_cpus", std::to_string(granted));
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

}  // namespace jishou::perf
