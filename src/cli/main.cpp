// hmcrad: hierarchical Monte Carlo radiosity by photon shooting (see README.md).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <cstdio>
#include <cstdlib>
#include <string_view>
#include <vector>

#include "commands.hpp"
#include "hmcrad/errors.hpp"
#include "hmcrad/io/image.hpp"
#include "hmcrad/provenance.hpp"
#include "hmcrad/version.hpp"

namespace hmcrad::cli {

CLI::Validator at_least(double lo) {
  std::ostringstream bound;
  bound << lo;
  return CLI::Validator(
      [lo, b = bound.str()](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (text.empty() || end != text.c_str() + text.size()) return "expected a number, got '" + text + "'";
        if (!std::isfinite(v) || v < lo) return "must be a finite number of at least " + b + ", got " + text;
        return "";
      },
      ">= " + bound.str());
}

void require_writable(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw InputError(path + ": is a folder; give a file name");
  const std::string probe = path + ".tmp";
  const bool existed = fs::exists(probe, ec);
  std::ofstream f(probe, std::ios::app);
  if (!f) throw InputError(path + ": cannot write here (does the folder exist and is it writable?)");
  f.close();
  if (!existed) fs::remove(probe, ec);
}

int launcher_rank() {
  for (const char* var : {"OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK"})
    if (const char* v = std::getenv(var)) return std::atoi(v);
  return 0;
}

int input_error(const std::string& message) {
  if (launcher_rank() == 0) std::fprintf(stderr, "hmcrad: %s\n", message.c_str());
  return kExitInputError;
}

void add_tone_option(CLI::App* cmd, std::string& tone) {
  cmd->add_option("--tone", tone,
                  std::string("Tone curve from exposed radiance to display: ") + kToneCurveNames +
                      " (aces: a filmic shoulder instead of clipping highlights)")
      ->capture_default_str()
      ->check([](const std::string& v) {
        return parse_tone_curve(v) ? std::string() : "unknown tone curve '" + v + "'; use one of " + kToneCurveNames;
      });
}

}  // namespace hmcrad::cli

int main(int argc, char** argv) {
  using namespace hmcrad;
  CLI::App app{"hmcrad: view-independent global illumination by photon shooting into adaptive quad-trees\n"
               "(hierarchical Monte Carlo radiosity). Run a scene, then probe, render, export or view its result."};
  record_command_line(argc, argv);
  app.set_version_flag("--version", std::string("hmcrad ") + kVersion + " (source revision " + source_revision() + ")");
  app.require_subcommand(1);
  app.footer("Exit codes: 0 success, 2 bad input (scene, flag, file), 75 stopped at a checkpoint (resume it).\n"
             "Run 'hmcrad COMMAND --help' for each command's options.");
  cli::Action action;
  cli::add_run(app, action, &argc, &argv);
  cli::add_probe(app, action);
  cli::add_render(app, action);
  cli::add_export(app, action);
  cli::add_view(app, action);
  cli::add_error(app, action);
  cli::add_reference(app, action, &argc, &argv);
  cli::add_settings(app, action);
  // CLI11 reads an unknown first word as a missing subcommand; name it instead.
  std::vector<std::string_view> names;
  for (const CLI::App* sub : app.get_subcommands({})) names.push_back(sub->get_name());
  if (argc > 1 && argv[1][0] != '-' && std::find(names.begin(), names.end(), argv[1]) == names.end()) {
    return cli::input_error("unknown command '" + std::string(argv[1]) + "'" + did_you_mean(argv[1], names) +
                            " (see 'hmcrad --help')");
  }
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
