// jishou: rebuilds the roof decorative components of Ming and Qing official buildings from survey data.
#include <algorithm>
#include <cerrno>
#include <exception>
#include <filesystem>
#include <iostream>
#include <string_view>

#include "library/error.hpp"
#include "library/log.hpp"
#include "tools/command_registry.hpp"

namespace jishou::cli {

std::vector<CommandEntry>& command_registry() {
  static std::vector<CommandEntry> registry;
  return registry;
}

std::string example(const std::string& text) { return "\nExample:\n  " + text + "\n"; }

}  // namespace jishou::cli

int main(int argc, char** argv) {
  using namespace jishou;
  CLI::App app{"jishou (脊兽) — fits template models of ridge beasts and other roof decorative components\n"
               "of Ming and Qing official-style buildings into survey point clouds."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "jishou 0.1.0");
  // Logging level is read before parsing so that it applies inside every subcommand callback.
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "-q" || a == "--quiet") set_log_level(LogLevel::warn);
    if (a == "-v" || a == "--verbose") set_log_level(LogLevel::debug);
  }
  bool quiet_flag = false, verbose_flag = false;  // applied above; declared so --help lists them
  app.add_flag("-q,--quiet", quiet_flag, "Only warnings and errors on stderr");
  app.add_flag("-v,--verbose", verbose_flag, "Debug logging on stderr");
  app.footer("Run `jishou COMMAND --help` for the options and an example of each command.\n"
             "Exit codes: 0 ok, 2 usage, 65 bad input data, 66 missing input, 70 internal, 73 cannot create output,\n"
             "75 temporary failure (disk full, resource busy: worth retrying).");
  int exit_code = 0;
  auto& registry = cli::command_registry();
  std::stable_sort(registry.begin(), registry.end(),
                   [](const auto& a, const auto& b) { return a.order < b.order; });
  for (auto& entry : registry) entry.setup(app, exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return int(ExitCode::usage);
  } catch (const Error& e) {
    log_error("{}", e.what());
    return int(e.code());
  } catch (const std::filesystem::filesystem_error& e) {
    // A folder or file the command could not make or read: the errno says which kind of fault.
    const int err = e.code().value();
    log_error("{}{}", e.what(), err == ENOSPC || err == EDQUOT ? " (disk full)" : "");
    return int(err == ENOENT ? ExitCode::no_input : output_exit_code(err));
  } catch (const std::bad_alloc&) {
    log_error("out of memory");
    return int(ExitCode::temp_fail);
  } catch (const std::exception& e) {
    log_error("internal error: {}", e.what());
    return int(ExitCode::internal);
  }
  return exit_code;
}
