// hmcrad settings: every run setting from the one table that defines them (include/hmcrad/settings.hpp).
#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "hmcrad/settings.hpp"

namespace hmcrad::cli {

void add_settings(CLI::App& app, Action& action) {
  CLI::App* cmd = app.add_subcommand(
      "settings", "List every run setting: [run] key, flag, type, default, valid values and meaning (Markdown).");
  cmd->footer("docs/scene-format.md holds this table; a test keeps the two equal.");
  cmd->callback([&action] {
    action = []() -> int {
      std::fputs(settings_markdown().c_str(), stdout);
      return 0;
    };
  });
}

}  // namespace hmcrad::cli
