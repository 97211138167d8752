#pragma once
// The boundary between the library and the mesh importer module (src/importer/), which read_mesh_file
// loads with dlopen the first time a scene has a mesh, so that runs without meshes never load assimp.
// Both sides are built together from this tree, so C++ types may cross; exceptions do not.
#include <string>

#include "hmcrad/mesh.hpp"

#define HMCRAD_IMPORTER_EXPORT __attribute__((visibility("default")))

namespace hmcrad {

// Reads and checks `path` into `out` (MeshData::files without digests) and returns true; or returns
// false with the InputError message ("FILE: what is wrong") in `error`.
using ImportMeshFunction = bool (*)(const char* path, const MeshReadOptions* options, MeshData* out, std::string* error);
inline constexpr const char* kImportMeshSymbol = "hmcrad_import_mesh";
// The module's file name, found next to the program, in the installed library directory, or where
// HMCRAD_IMPORTER names it (a full path).
inline constexpr const char* kImporterModule = "hmcrad_assimp.so";

}  // namespace hmcrad
