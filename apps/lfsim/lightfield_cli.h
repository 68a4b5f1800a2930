// `lfsim lightfield build|render|info`: options and dispatch.
#pragma once

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "lightfield_gate.h"

namespace lfsim::cli {

struct LightfieldCommands {
  CLI::App* lightfield = nullptr;
  CLI::App* build = nullptr;
  CLI::App* render = nullptr;
  CLI::App* info = nullptr;
};

LightfieldCommands add_lightfield_commands(CLI::App& app);
// Runs the parsed lightfield subcommand; returns the exit code.
int run_lightfield(const LightfieldCommands& commands);

}  // namespace lfsim::cli
