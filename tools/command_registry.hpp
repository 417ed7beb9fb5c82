// Subcommand registry of the jishou CLI. Each cmd_*.cpp registers its subcommands with
// JISHOU_REGISTER_COMMAND; main() adds them to the CLI11 app in `order`, then runs the chosen one.
#pragma once
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace jishou::cli {

// Adds a subcommand (with its options and callback) to `app`. The callback sets `exit_code`
// when it wants a non-zero exit without an exception.
using CommandSetup = std::function<void(CLI::App& app, int& exit_code)>;

struct CommandEntry {
  int order;
  CommandSetup setup;
};

std::vector<CommandEntry>& command_registry();

struct CommandRegistrar {
  CommandRegistrar(int order, CommandSetup setup) { command_registry().push_back({order, std::move(setup)}); }
};

// Lines of the form "Example:\n  jishou ..." for a subcommand's footer.
std::string example(const std::string& text);

}  // namespace jishou::cli

#define JISHOU_CONCAT_INNER(a, b) a##b
#define JISHOU_CONCAT(a, b) JISHOU_CONCAT_INNER(a, b)
#define JISHOU_REGISTER_COMMAND(order, fn) \
  static ::jishou::cli::CommandRegistrar JISHOU_CONCAT(jishou_cmd_, __LINE__)(order, fn)
