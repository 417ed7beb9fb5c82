// CPUs granted to this process: SLURM_CPUS_PER_TASK when set, else the affinity mask
// (std::thread::hardware_concurrency ignores affinity). Always ≥ 1.
#pragma once

namespace jishou {

int granted_cpus();

}  // namespace jishou
