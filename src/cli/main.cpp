// hmcrad: hierarchical Monte Carlo radiosity by photon shooting (see README.md).
#include <cstdio>
#include <cstdlib>

#include "commands.hpp"
#include "hmcrad/errors.hpp"
#include "hmcrad/version.hpp"

namespace hmcrad::cli {

int launcher_rank() {
  for (const char* var : {"OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK"})
    if (const char* v = std::getenv(var)) return std::atoi(v);
  return 0;
}

int input_error(const std::string& message) {
  if (launcher_rank() == 0) std::fprintf(stderr, "hmcrad: %s\n", message.c_str());
  return kExitInputError;
}

}  // namespace hmcrad::cli

int main(int argc, char** argv) {
  using namespace hmcrad;
  CLI::App app{"hmcrad: view-independent global illumination by photon shooting into adaptive quad-trees\n"
               "(hierarchical Monte Carlo radiosity). Run a scene, then probe, render or export its result."};
  app.set_version_flag("--version", std::string("hmcrad ") + kVersion);
  app.require_subcommand(1);
  app.footer("Exit codes: 0 success, 2 bad input (scene, flag, file), 75 stopped at a checkpoint (resume it).\n"
             "Run 'hmcrad COMMAND --help' for each command's options.");
  cli::Action action;
  cli::add_run(app, action, &argc, &argv);
  cli::add_probe(app, action);
  cli::add_render(app, action);
  cli::add_export(app, action);
  cli::add_error(app, action);
  cli::add_reference(app, action, &argc, &argv);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string what = e.what();
    return cli::input_error(what + " (see 'hmcrad --help')");
  }
  try {
    return action();
  } catch (const InputError& e) {
    return cli::input_error(e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hmcrad: error: %s\n", e.what());
    return 1;
  }
}
