#pragma once
// The solution as glTF 2.0 binary (.glb) for Blender, three.js and <model-viewer>: one mesh of
// triangles, unlit (KHR_materials_unlit), so viewers show the vertex colours as they are.
//
// Per vertex: POSITION (float, metres), COLOR_0 (float RGB: the tone-mapped display colour of the
// radiance B / pi, linear as glTF colours are, under the same exposure and tone curve as `hmcrad
// render`), _RADIOSITY (float RGB, W/m^2: the linear radiosity, an application-specific attribute).
// Triangles are counter-clockwise seen from the front, as glTF's front faces are.
#include <string>

#include "hmcrad/io/ply.hpp"

namespace hmcrad {

// Writes through a temporary file and a rename. Throws std::runtime_error naming the file.
void write_glb(const std::string& path, const SurfaceMesh& mesh, const std::string& generator);

}  // namespace hmcrad
