// hmcrad run SCENE.toml: trace photons into the forest (or a uniform grid) and write the result.
#include <algorithm>
#include <cctype>
#include <map>
#include <memory>

#include "commands.hpp"
#include "hmcrad/comm.hpp"
#include "hmcrad/errors.hpp"
#include "hmcrad/heap.hpp"
#include "hmcrad/run.hpp"
#include "hmcrad/scene.hpp"
#include "hmcrad/settings.hpp"

namespace hmcrad::cli {

namespace {

struct RunArgs {
  std::string scene;
  std::map<std::string, std::string> flags;  // setting name -> the flag's text, for the flags given
  RunOptions options;
};

// The flags of every setting, from the one table of settings (include/hmcrad/settings.hpp).
void add_setting_flags(CLI::App& cmd, RunArgs& args) {
  const RunSettings defaults;
  for (const Setting& def : settings()) {
    if (!def.flag) continue;
    std::string names = def.flag_name();
    if (def.short_flag) names += ",-" + std::string(1, def.short_flag);
    const std::string help = std::string(def.help) + " [" + def.valid() + "; default " + def.format(def.get(defaults)) +
                             "; overrides [run] " + std::string(def.name) + "]";
    std::string type = def.type_name();
    std::transform(type.begin(), type.end(), type.begin(), [](unsigned char c) { return std::toupper(c); });
    cmd.add_option_function<std::string>(
           names, [&args, name = std::string(def.name)](const std::string& text) { args.flags[name] = text; }, help)
        ->type_name(type);
  }
}

// Flags over the scene file's [run] values, each checked exactly as the scene file's value would be.
void apply_flags(const RunArgs& a, Scene& scene) {
  for (const auto& [name, text] : a.flags) {
    const Setting& def = *find_setting(name);
    SettingValue v;
    if (const std::string why = def.parse(text, v); !why.empty()) throw InputError(def.flag_name() + ": " + why);
    def.set(scene.settings, v);
  }
  if (const std::string why = check_setting_combination(scene.settings, scene.patches.size()); !why.empty())
    throw InputError(scene.path + ": " + why + " (the scene's [run] table and the flags together)");
}

}  // namespace

void add_run(CLI::App& app, Action& action, int* argc, char*** argv) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* cmd = app.add_subcommand("run", "Trace photons for a scene and write its radiosity solution (HDF5).");
  cmd->add_option("scene", args->scene, "Scene file (TOML), e.g. config/scene1.toml")->required()->check(CLI::ExistingFile);
  add_setting_flags(*cmd, *args);
  cmd->add_option("--out,-o", args->options.out, "Result file (HDF5)")->capture_default_str();
  cmd->add_flag("--force", args->options.force, "Replace an existing result file");
  cmd->add_option("--resume", args->options.resume, "Continue from this checkpoint (any rank count)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--checkpoint", args->options.checkpoint, "Checkpoint file (default: OUT with .checkpoint.h5)");
  cmd->add_option("--checkpoint-every", args->options.checkpoint_every_epochs, "Checkpoint every K epochs (0 = off)")
      ->check(at_least(0));
  cmd->add_option("--checkpoint-seconds", args->options.checkpoint_seconds, "Checkpoint every T seconds (0 = off)")
      ->check(at_least(0));
  cmd->add_option("--reference", args->options.reference,
                  "Reference result (or 'closed-form' for open-floor): record the error at 1,2,3,5 x 10^k photons")
      ->check(CLI::ExistingFile | CLI::IsMember({"closed-form"}));
  cmd->add_option("--threads,-t", args->options.threads,
                  "Tracing threads per rank (default: the cores this rank may use); results do not depend on it")
      ->check(CLI::Range(1, 4096));
  cmd->add_flag("--quiet,-q", args->options.quiet, "No progress output");
  cmd->footer("SIGTERM or SIGUSR1 checkpoints at the next epoch boundary and exits with code 75.\n"
              "Run on several ranks with: mpirun -np P hmcrad run SCENE.toml");
  cmd->callback([&action, args, argc, argv] {
    action = [args, argc, argv]() -> int {
      install_stop_handlers();  // before MPI's start-up and the scene: a stop request then is kept
      keep_freed_memory();      // before the scene: its temporaries are the heap's first pages
      Scene scene = load_scene(args->scene);
      apply_flags(*args, scene);
      Comm comm(argc, argv);
      return run(scene, args->options, comm);
    };
  });
}

}  // namespace hmcrad::cli
