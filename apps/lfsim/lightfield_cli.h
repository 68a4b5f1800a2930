// `lfsim lightfield build|render|info`: options and dispatch.
#pragma once

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "lfsim/calib/verify.h"

namespace lfsim::cli {

// --thresholds FILE and --threshold key=limit, as `lfsim verify` takes them.
calib::Thresholds thresholds_from_args(const std::string& file, const std::vector<std::string>& pairs);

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
