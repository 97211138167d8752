#pragma once
// Charts: the elements a mesh becomes. Connected, coplanar faces of one material whose union is a
// parallelogram (or a triangle) become ONE element of that shape, so a floor given as 2 triangles or as a
// 100 x 100 grid is the same element and the refinement, not the input tessellation, decides how fine
// the solution gets. Every other face stays its own triangle. Design and limits: docs/meshes.md.
#include <cstddef>
#include <vector>

#include "hmcrad/mesh.hpp"
#include "hmcrad/scene.hpp"

namespace hmcrad {

struct Chart {
  Shape shape;
  int material = 0;       // the faces' material (into MeshData::materials)
  std::size_t faces = 0;  // input triangles merged into it
};

// Faces are near-coplanar when their normals differ by less than this angle (radians) ...
inline constexpr double kChartAngle = 1e-4;
// ... and every vertex of the chart lies within this fraction of the mesh's bounding-box diagonal of
// the chart's plane.
inline constexpr double kChartPlaneDistance = 1e-7;

// Charts of `triangles` (placed in the scene: faces are welded by exact vertex position), in a
// deterministic order: by each chart's first face in the input.
std::vector<Chart> build_charts(const std::vector<MeshTriangle>& triangles);

}  // namespace hmcrad
