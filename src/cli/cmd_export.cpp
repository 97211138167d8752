// hmcrad export RESULT.h5 -o MESH.ply|MESH.glb: the triangulated surfaces with per-vertex radiosity.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>

#include "commands.hpp"
#include "hmcrad/errors.hpp"
#include "hmcrad/io/gltf.hpp"
#include "hmcrad/io/ply.hpp"
#include "hmcrad/version.hpp"

namespace hmcrad::cli {

namespace {

struct ExportArgs {
  std::string result, out, ply, gltf, tone = "aces";
  std::optional<double> exposure;
  bool interpolate = false, ascii = false, force = false, quiet = false;
};

enum class Format { ply, glb };

// The one output file and its format: -o's extension, or the format-named flag.
std::pair<std::string, Format> output(const ExportArgs& a) {
  const int given = !a.out.empty() + !a.ply.empty() + !a.gltf.empty();
  if (given != 1) throw InputError("export: give the output file once, as -o FILE.ply or -o FILE.glb");
  if (!a.ply.empty()) return {a.ply, Format::ply};
  if (!a.gltf.empty()) return {a.gltf, Format::glb};
  const std::string ext = std::filesystem::path(a.out).extension().string();
  if (ext == ".ply") return {a.out, Format::ply};
  if (ext == ".glb") return {a.out, Format::glb};
  throw InputError(a.out + ": unknown mesh format '" + ext + "'; name the file .ply (PLY) or .glb (glTF 2.0 binary)");
}

int run_export(const ExportArgs& a) {
  const auto [path, format] = output(a);
  if (format == Format::glb && a.ascii) throw InputError(path + ": --ascii is for PLY only");
  if (!a.force && std::filesystem::exists(path))
    throw InputError(path + ": a mesh already exists; pass --force to replace it");
  require_writable(path);
  const Solution solution = Solution::load(a.result);
  const SurfaceMesh mesh = surface_mesh(solution, a.interpolate, a.exposure, *parse_tone_curve(a.tone));
  if (format == Format::ply)
    write_ply(path, mesh, a.ascii);
  else
    write_glb(path, mesh, std::string("hmcrad ") + kVersion);
  if (!a.quiet)
    std::fprintf(stderr, "hmcrad: wrote %s: %zu vertices, %zu triangles (%s, %s)\n", path.c_str(),
                 mesh.positions.size(), mesh.faces.size(), a.interpolate ? "interpolated" : "constant per leaf",
                 format == Format::glb ? "glTF 2.0 binary" : a.ascii ? "ASCII PLY" : "binary PLY");
  return 0;
}

}  // namespace

void add_export(CLI::App& app, Action& action) {
  auto args = std::make_shared<ExportArgs>();
  CLI::App* cmd = app.add_subcommand("export", "Export a result's surfaces as a mesh with per-vertex radiosity (PLY or glTF).");
  cmd->add_option("result", args->result, "Result file (HDF5) written by 'hmcrad run'")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out,-o", args->out, "Mesh file to write; the format from its extension: .ply or .glb (glTF 2.0)");
  cmd->add_option("--ply", args->ply, "Mesh file to write as PLY, whatever its name");
  cmd->add_option("--gltf", args->gltf, "Mesh file to write as glTF 2.0 binary, whatever its name");
  cmd->add_flag("--interpolate", args->interpolate,
                "The T-vertex-free triangulation with shared vertices (default: each leaf its own two triangles)");
  cmd->add_flag("--ascii", args->ascii, "ASCII PLY instead of binary little-endian");
  cmd->add_option("--exposure", args->exposure, "Vertex colour exposure in stops, as render's (default: auto)");
  add_tone_option(cmd, args->tone);
  cmd->add_flag("--force", args->force, "Replace an existing mesh");
  cmd->add_flag("--quiet,-q", args->quiet, "No summary line");
  cmd->footer("PLY vertex properties: float x,y,z; float radiosity_r,radiosity_g,radiosity_b (W/m^2); uchar red,green,blue\n"
              "(display colour of B/pi, exposure + tone curve + sRGB). Faces: list uchar int vertex_indices, CCW from the front.\n"
              "glTF: POSITION, COLOR_0 (the display colour, linear), _RADIOSITY (W/m^2); unlit material (KHR_materials_unlit).");
  cmd->callback([&action, args] { action = [args]() -> int { return run_export(*args); }; });
}

}  // namespace hmcrad::cli
