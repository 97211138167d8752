// hmcrad view RESULT.h5 --out DIR: a self-contained page to walk through the solution in a browser.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>

#include "commands.hpp"
#include "hmcrad/errors.hpp"
#include "hmcrad/viewer.hpp"
#include "view_assets.hpp"

namespace hmcrad::cli {

namespace {

struct ViewArgs {
  std::string result, out, tone = "aces";
  std::optional<double> exposure;
  bool force = false, quiet = false;
};

constexpr const char* kPageFiles[] = {"index.html", "viewer.js", "three.min.js", "scene.js"};

// Each file goes through a temporary name and a rename, like every file hmcrad writes.
void write_file(const std::filesystem::path& path, const std::string& text) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    f << text;
    if (!f) throw std::runtime_error(path.string() + ": cannot write (is the folder writable?)");
  }
  std::filesystem::rename(tmp, path);
}

int run_view(const ViewArgs& a) {
  if (std::string(kThreeJs).empty())
    throw InputError("view: this hmcrad was built without three.js; run scripts/install-deps.sh (npm ci in viewer/), "
                     "then configure and build again");
  const std::filesystem::path dir(a.out);
  if (std::filesystem::exists(dir) && !std::filesystem::is_directory(dir))
    throw InputError(a.out + ": exists and is not a folder; give a folder for the page");
  if (!a.force)
    for (const char* name : kPageFiles)
      if (std::filesystem::exists(dir / name))
        throw InputError((dir / name).string() + ": a page already exists; pass --force to replace it");
  const Solution solution = Solution::load(a.result);
  ViewOptions options;
  options.exposure_stops = a.exposure;
  options.curve = *parse_tone_curve(a.tone);
  const std::string data = viewer_data_script(solution, options, std::filesystem::path(a.result).filename().string());
  std::filesystem::create_directories(dir);
  write_file(dir / "three.min.js", kThreeJs);
  write_file(dir / "viewer.js", kViewerScript);
  write_file(dir / "scene.js", data);
  write_file(dir / "index.html", kViewerIndexHtml);  // last: a page that exists is complete
  if (!a.quiet)
    std::fprintf(stderr, "hmcrad: wrote %s (open it in a browser, from file:// or any static web server)\n",
                 (dir / "index.html").string().c_str());
  return 0;
}

}  // namespace

void add_view(CLI::App& app, Action& action) {
  auto args = std::make_shared<ViewArgs>();
  CLI::App* cmd = app.add_subcommand("view", "Write a self-contained web page to walk through a result (three.js).");
  cmd->add_option("result", args->result, "Result file (HDF5) written by 'hmcrad run'")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out,-o", args->out, "Folder for the page: index.html, viewer.js, three.min.js, scene.js")->required();
  cmd->add_option("--exposure", args->exposure, "Start exposure in stops, as render's (default: auto over the surfaces)");
  add_tone_option(cmd, args->tone);
  cmd->add_flag("--force", args->force, "Replace an existing page");
  cmd->add_flag("--quiet,-q", args->quiet, "No summary line");
  cmd->footer("The page starts at the scene's camera. Drag to orbit, W A S D or the arrows to walk, Q E to move down and up;\n"
              "the menu switches constant, interpolated and mesh edges; the slider sets the exposure; a click shows the\n"
              "irradiance and its standard error at that point. URL parameters (for scripts and tests): ui=0 hides the\n"
              "panel, mode=constant|interpolated|edges, exposure=STOPS (added to the start), orbit=AZ,EL (degrees),\n"
              "walk=FORWARD,RIGHT,UP (metres), pick=X,Y (pixel).");
  cmd->callback([&action, args] { action = [args]() -> int { return run_view(*args); }; });
}

}  // namespace hmcrad::cli
