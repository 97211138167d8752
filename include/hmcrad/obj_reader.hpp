#pragma once
// Plain OBJ files read without assimp: the subset that scripts and most exporters write for triangle
// meshes (v, vt, vn, f with three corners, usemtl, one mtllib, o, g, s and comments; in the MTL newmtl,
// Kd, Ke and the properties this program does not read). Assimp's generic OBJ reader spends most of a
// large scene's start on one such file; this one reads it in one pass and gives the same MeshData to the
// bit: the same triangles in the same order (assimp keeps the file's order of faces for these files),
// the same materials, numbers parsed with assimp's own arithmetic (parse_obj_number), the same files
// read. A file that uses anything else, or that is wrong in any way, is left to assimp, which reads it
// or says what is wrong with it: this reader never reports an error of its own.
#include <optional>
#include <string>
#include <string_view>

#include "hmcrad/mesh.hpp"

namespace hmcrad {

// The mesh of `path` if it is a plain OBJ file (above) that assimp would read without complaint, else
// nothing (the caller then reads it with assimp). Without digests, like the importer module's MeshData.
std::optional<MeshData> read_plain_obj(const std::string& path, const MeshReadOptions& options);

// A number as assimp's OBJ and MTL readers parse it (version 5, fast_atoreal_move<float>): the integer
// digits converted to float, the first 15 fraction digits as an integer scaled by a power of ten in
// double and rounded to float, the two added in float. That is not always the float nearest to the
// decimal (for 7 or more significant digits), so it is reproduced rather than replaced: a file gives the
// same triangles whichever reader took it. `text` must be the whole number: [-]digits[.[digits]];
// anything else (a leading '+' or '.', which assimp does not count as a number, exponents, nan, inf,
// a decimal comma, 19 or more integer digits) gives nothing.
std::optional<float> parse_obj_number(std::string_view text);
// file_decimal(parse_obj_number(text)), the coordinate the importers hand on, found without printing
// the float where the text has at most 6 significant digits (the office's all have).
std::optional<double> parse_obj_coordinate(std::string_view text);

}  // namespace hmcrad
