// `jishou devices`: the OpenCL platforms and devices the kernels can run on.
#include <fmt/format.h>

#include <iostream>
#include <map>
#include <nlohmann/json.hpp>

#include "kernels/opencl_runtime.hpp"
#include "tools/command_registry.hpp"

namespace {

void run(bool json) {
  const auto devices = jishou::cl::list_devices();
  if (json) {
    nlohmann::json j;
    j["platforms"] = nlohmann::json::array();
    std::map<int, std::size_t> slot;
    for (const auto& d : devices) {
      if (!slot.count(d.platform)) {
        slot[d.platform] = j["platforms"].size();
        j["platforms"].push_back({{"index", d.platform},
                                  {"name", d.platform_name},
                                  {"vendor", d.platform_vendor},
                                  {"version", d.platform_version},
                                  {"devices", nlohmann::json::array()}});
      }
      j["platforms"][slot[d.platform]]["devices"].push_back({{"index", d.device},
                                                             {"id", fmt::format("{}:{}", d.platform, d.device)},
                                                             {"name", d.name},
                                                             {"vendor", d.vendor},
                                                             {"type", d.type},
                                                             {"version", d.version},
                                                             {"driver_version", d.driver_version},
                                                             {"opencl_c_version", d.opencl_c_version},
                                                             {"compute_units", d.compute_units},
                                                             {"global_memory_bytes", d.global_memory},
                                                             {"local_memory_bytes", d.local_memory},
                                                             {"max_work_group", d.max_work_group}});
    }
    std::cout << j.dump(2) << "\n";
    return;
  }
  if (devices.empty()) {
    std::cout << "no OpenCL platform found (kernels run on the CPU path)\n";
    return;
  }
  int last = -1;
  for (const auto& d : devices) {
    if (d.platform != last) {
      std::cout << fmt::format("platform {}: {} ({}), {}\n", d.platform, d.platform_name, d.platform_vendor,
                               d.platform_version);
      last = d.platform;
    }
    std::cout << fmt::format("  device {}:{}  {} [{}]\n    vendor {}, {}, {}\n    {} compute units, {:.1f} GiB global, "
                             "{} KiB local memory, work-groups up to {}\n",
                             d.platform, d.device, d.name, d.type, d.vendor, d.version, d.opencl_c_version,
                             d.compute_units, double(d.global_memory) / (1024.0 * 1024 * 1024),
                             d.local_memory / 1024, d.max_work_group);
  }
}

void setup(CLI::App& app, int&) {
  auto* sub = app.add_subcommand(
      "devices",
      "List the OpenCL platforms and devices (choose one with JISHOU_OPENCL_DEVICE=P:D or a name substring)");
  static bool json = false;
  sub->add_flag("--json", json, "Print JSON: platforms with their devices");
  sub->footer(jishou::cli::example("jishou devices --json"));
  sub->callback([] { run(json); });
}

}  // namespace
JISHOU_REGISTER_COMMAND(850, setup);
