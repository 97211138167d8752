#pragma once
// The command line: one file per subcommand, each registering itself on the app and setting the
// action to run once parsing succeeded.
#include <functional>
#include <string>

#include <CLI/CLI.hpp>

namespace hmcrad::cli {

using Action = std::function<int()>;

void add_run(CLI::App& app, Action& action, int* argc, char*** argv);
void add_probe(CLI::App& app, Action& action);
void add_render(CLI::App& app, Action& action);
void add_export(CLI::App& app, Action& action);
void add_view(CLI::App& app, Action& action);
void add_error(CLI::App& app, Action& action);
void add_reference(CLI::App& app, Action& action, int* argc, char*** argv);
void add_settings(CLI::App& app, Action& action);

// A finite number of at least `lo`; its message names the bound as written (CLI11's own range
// validators print the largest double in full, 310 digits).
CLI::Validator at_least(double lo);

// Throws InputError naming `path` when a file cannot be created there (the folder is missing or not
// writable); nothing is left behind. Checked before the work, so that none is lost to a typo.
void require_writable(const std::string& path);

// Rank of this process as the MPI launcher announces it (0 when not launched by one), so that only
// one rank prints errors found before MPI starts.
int launcher_rank();

// Prints "hmcrad: message" on rank 0 and returns the input-error exit code.
int input_error(const std::string& message);

// --tone NAME for the commands that make display colours (render, export, view); default aces.
void add_tone_option(CLI::App* cmd, std::string& tone);

}  // namespace hmcrad::cli
