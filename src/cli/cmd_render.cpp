// hmcrad render RESULT.h5 --out IMAGE.exr: an image of the solution (OpenEXR, with a PNG preview).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <vector>

#include "commands.hpp"
#include "hmcrad/errors.hpp"
#include "hmcrad/render.hpp"

namespace hmcrad::cli {

namespace {

struct RenderArgs {
  std::string result, out;
  RenderOptions options;
  std::optional<double> exposure, fov;
  std::string tone = "aces";
  std::vector<double> eye, look_at, up;
  bool force = false, quiet = false;
};

Vec3 vec(const std::vector<double>& v) { return {v[0], v[1], v[2]}; }

// The scene's camera (or the default one), with any camera flags applied over it.
Camera choose_camera(const Scene& scene, const RenderArgs& a) {
  Camera c = scene.camera ? *scene.camera : default_camera(scene);
  if (!a.eye.empty()) c.eye = vec(a.eye);
  if (!a.look_at.empty()) c.look_at = vec(a.look_at);
  if (!a.up.empty()) c.up = vec(a.up);
  if (a.fov) c.vfov_degrees = *a.fov;
  return c;
}

std::string preview_path(const std::string& exr) {
  return std::filesystem::path(exr).replace_extension(".png").string();
}

void check_outputs(const RenderArgs& a) {
  if (std::filesystem::path(a.out).extension() != ".exr")
    throw InputError(a.out + ": the image name must end in .exr (the PNG preview goes beside it)");
  for (const std::string& p : {a.out, preview_path(a.out)}) {
    if (!a.force && std::filesystem::exists(p))
      throw InputError(p + ": an image already exists; pass --force to replace it");
    require_writable(p);
  }
}

int run_render(const RenderArgs& a) {
  check_outputs(a);
  const ToneCurve curve = *parse_tone_curve(a.tone);  // checked by the option
  const Solution solution = Solution::load(a.result);
  const Camera camera = choose_camera(solution.scene(), a);
  RenderStats stats;
  const Image image = render(solution, camera, a.options, &stats);
  write_exr(a.out, image);
  const DisplayMapping mapping = DisplayMapping::choose(a.exposure, pixels(image), curve);
  write_png(preview_path(a.out), to_display(image, mapping));
  if (!a.quiet)
    std::fprintf(stderr, "hmcrad: wrote %s and %s: %d x %d, %d spp, %s%s, exposure %+.2f stops, %s, %.2f s\n",
                 a.out.c_str(), preview_path(a.out).c_str(), image.width, image.height, a.options.spp,
                 a.options.interpolate ? "interpolated" : "constant", a.options.show_mesh ? " with mesh" : "",
                 std::log2(mapping.scale()), a.tone.c_str(), stats.seconds);
  return 0;
}

}  // namespace

void add_render(CLI::App& app, Action& action) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd = app.add_subcommand("render", "Render an image of a result: OpenEXR (linear) plus a PNG preview.");
  cmd->add_option("result", args->result, "Result file (HDF5) written by 'hmcrad run'")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out,-o", args->out, "Image file (.exr); the PNG preview is written beside it")->required();
  cmd->add_flag("--interpolate", args->options.interpolate, "Interpolated (T-vertex-free) radiosity instead of constant leaves");
  cmd->add_flag("--show-mesh", args->options.show_mesh, "Draw the quad-tree leaves' edges");
  cmd->add_option("--width", args->options.width, "Image width in pixels (default: the camera's)")->check(CLI::Range(1, 16384));
  cmd->add_option("--height", args->options.height, "Image height in pixels (default: the camera's)")->check(CLI::Range(1, 16384));
  cmd->add_option("--spp", args->options.spp, "Samples per pixel (stratified)")->capture_default_str()->check(CLI::Range(1, 4096));
  cmd->add_option("--exposure", args->exposure,
                  "PNG exposure in stops: scale 2^E on the linear radiance (default: auto: the log-average "
                  "luminance at 0.18 with a tone curve, the 99th percentile at 0.9 with --tone clip)");
  add_tone_option(cmd, args->tone);
  cmd->add_option("--eye", args->eye, "Camera position x y z (overrides the scene's camera)")->expected(3);
  cmd->add_option("--look-at", args->look_at, "Point the camera looks at, x y z")->expected(3);
  cmd->add_option("--up", args->up, "Camera up direction, x y z")->expected(3);
  cmd->add_option("--fov", args->fov, "Vertical field of view, degrees");
  cmd->add_option("--specular-depth", args->options.max_specular_depth, "Glass interactions per eye path")
      ->capture_default_str()->check(CLI::Range(0, 64));
  cmd->add_option("--threads", args->options.threads, "Rendering threads (0 = one per hardware thread)")
      ->capture_default_str()->check(at_least(0));
  cmd->add_flag("--force", args->force, "Replace an existing image");
  cmd->add_flag("--quiet,-q", args->quiet, "No summary line");
  cmd->footer("A scene without a [camera] is seen from 30 degrees above and in front (+z), looking at the centre of its\n"
              "bounding box with a 45 degree field of view, 640 x 512 pixels; --eye/--look-at/--up/--fov change it.");
  cmd->callback([&action, args] { action = [args]() -> int { return run_render(*args); }; });
}

}  // namespace hmcrad::cli
