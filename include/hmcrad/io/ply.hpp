#pragma once
// The solution as a triangle mesh for external viewers (MeshLab, Blender, ParaView), in PLY.
//
// Per vertex: float x, y, z (world, metres); float radiosity_r, radiosity_g, radiosity_b (W/m^2);
// uchar red, green, blue (a display colour: the radiance B / pi under the same exposure and sRGB
// transfer as the PNG previews of `hmcrad render`). Faces: list uchar int vertex_indices, counter-
// clockwise seen from the patch's front.
//
// Interpolated: each patch's T-vertex-free triangulation (leaf centres plus boundary corners, see
// triangulate.hpp), one shared vertex per triangulation vertex, so viewers' linear (Gouraud) shading
// reproduces the interpolated solution exactly. Constant: each leaf is its own quad split into two
// triangles, with four vertices of its own carrying the leaf's value, so the steps between leaves stay
// steps (vertices on leaf edges are duplicated, one per leaf).
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hmcrad/io/image.hpp"
#include "hmcrad/solution.hpp"

namespace hmcrad {

struct SurfaceMesh {
  std::vector<Vec3> positions;
  std::vector<Rgb> radiosity;
  std::vector<std::array<std::uint8_t, 3>> colour;  // sRGB-encoded display colour
  std::vector<Rgb> display;                         // the same before the sRGB encoding, in [0, 1]
  std::vector<std::array<std::uint32_t, 3>> faces;
};

// `exposure_stops`: as render's --exposure; empty = automatic over the vertices' radiance. `curve`: as
// render's --tone.
SurfaceMesh surface_mesh(const Solution& solution, bool interpolate, const std::optional<double>& exposure_stops,
                         ToneCurve curve = ToneCurve::clip);

// Writes binary_little_endian (or ASCII) through a temporary file and a rename. Throws
// std::runtime_error naming the file.
void write_ply(const std::string& path, const SurfaceMesh& mesh, bool ascii);

// Reads back a PLY file with exactly the layout write_ply produces (either format), checking the
// header and the counts. Throws std::runtime_error("FILE: ...") on anything else.
SurfaceMesh read_ply(const std::string& path);

}  // namespace hmcrad
