// hmcrad export RESULT.h5 --ply MESH.ply: the triangulated surfaces with per-vertex radiosity.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>

#include "commands.hpp"
#include "hmcrad/errors.hpp"
#include "hmcrad/io/ply.hpp"

namespace hmcrad::cli {

namespace {

struct ExportArgs {
  std::string result, ply;
  std::optional<double> exposure;
  bool interpolate = false, ascii = false, force = false, quiet = false;
};

int run_export(const ExportArgs& a) {
  if (!a.force && std::filesystem::exists(a.ply))
    throw InputError(a.ply + ": a mesh already exists; pass --force to replace it");
  require_writable(a.ply);
  const Solution solution = Solution::load(a.result);
  const SurfaceMesh mesh = surface_mesh(solution, a.interpolate, a.exposure);
  write_ply(a.ply, mesh, a.ascii);
  if (!a.quiet)
    std::fprintf(stderr, "hmcrad: wrote %s: %zu vertices, %zu triangles (%s, %s)\n", a.ply.c_str(),
                 mesh.positions.size(), mesh.faces.size(), a.interpolate ? "interpolated" : "constant per leaf",
                 a.ascii ? "ASCII" : "binary");
  return 0;
}

}  // namespace

void add_export(CLI::App& app, Action& action) {
  auto args = std::make_shared<ExportArgs>();
  CLI::App* cmd = app.add_subcommand("export", "Export a result's surfaces as a PLY mesh with per-vertex radiosity.");
  cmd->add_option("result", args->result, "Result file (HDF5) written by 'hmcrad run'")->required()->check(CLI::ExistingFile);
  cmd->add_option("--ply", args->ply, "Mesh file to write (PLY)")->required();
  cmd->add_flag("--interpolate", args->interpolate,
                "The T-vertex-free triangulation with shared vertices (default: each leaf its own two triangles)");
  cmd->add_flag("--ascii", args->ascii, "ASCII PLY instead of binary little-endian");
  cmd->add_option("--exposure", args->exposure, "Vertex colour exposure in stops, as render's (default: auto)");
  cmd->add_flag("--force", args->force, "Replace an existing mesh");
  cmd->add_flag("--quiet,-q", args->quiet, "No summary line");
  cmd->footer("Vertex properties: float x,y,z; float radiosity_r,radiosity_g,radiosity_b (W/m^2); uchar red,green,blue\n"
              "(display colour of B/pi, auto exposure + sRGB). Faces: list uchar int vertex_indices, CCW from the front.");
  cmd->callback([&action, args] { action = [args]() -> int { return run_export(*args); }; });
}

}  // namespace hmcrad::cli
