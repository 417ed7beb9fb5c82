// `jishou about`: versions of jishou and of the libraries it was built with.
#include <embree3/rtcore.h>
#include <fmt/format.h>
#include <oneapi/tbb/version.h>

#include <Eigen/Core>
#include <iostream>

#include "tools/command_registry.hpp"

namespace {
void setup(CLI::App& app, int&) {
  auto* sub = app.add_subcommand("about", "Print the versions jishou was built with");
  sub->footer(jishou::cli::example("jishou about"));
  sub->callback([] {
    std::cout << fmt::format("jishou 0.1.0\nEigen {}.{}.{}\noneTBB {}\nEmbree {}\n", EIGEN_WORLD_VERSION,
                             EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION, TBB_VERSION_STRING,
                             RTC_VERSION_STRING);
  });
}
}  // namespace
JISHOU_REGISTER_COMMAND(900, setup);
