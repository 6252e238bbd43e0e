#pragma once
#include <CLI/CLI.hpp>

namespace mvio::app {

/// Each verb registers its subcommand and options; the callback runs it and returns the
/// process exit code.
void addPreintegrateCommand(CLI::App& app, int* exit_code);
void addRunCommand(CLI::App& app, int* exit_code);
void addExperimentCommand(CLI::App& app, int* exit_code);
void addSimulateCommand(CLI::App& app, int* exit_code);
void addEvalCommand(CLI::App& app, int* exit_code);
/// `mvio experiment sequences`, registered under `experiment` by addExperimentCommand.
void addSequencesCommand(CLI::App* experiment, int* exit_code);

}  // namespace mvio::app
