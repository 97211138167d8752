#pragma once
// Probing a solution at world points: which patch a point lies on, and the irradiance and radiosity
// the solution gives there. `hmcrad probe` reads the points from a CSV file and writes a CSV table.
#include <optional>
#include <string>
#include <vector>

#include "hmcrad/solution.hpp"

namespace hmcrad {

// A point lies on a patch when it is within this distance of the patch's plane (metres) and inside
// the parallelogram (or triangle) up to the same distance beyond its edges.
inline constexpr double kProbeTolerance = 1e-4;

struct PatchPoint {
  int patch = -1;
  double s = 0, t = 0;     // clamped onto the shape (Shape::clamp)
  double distance = 0;     // from the patch's plane, signed: > 0 on the front side
};

// The patch `point` lies on. Several candidates (a room corner, back-to-back patches): the nearest to
// its plane, then one whose front side the point is on, then the lowest index.
std::optional<PatchPoint> find_patch(const Scene& scene, const Vec3& point);

// (s, t) of the projection of `point` onto the parallelogram's plane (not clamped).
void parallelogram_coordinates(const Parallelogram& q, const Vec3& point, double& s, double& t);

struct ProbePoint {
  Vec3 point;
  int line = 0;  // 1-based line of the CSV file it came from
};

// Reads a CSV file whose header names x, y and z columns (in any position, besides any others, which
// are ignored). Blank lines are skipped; fields are not quoted. Throws InputError("FILE:LINE: ...") on
// a missing file or column, a short line or a field that is not a finite number.
std::vector<ProbePoint> read_points_csv(const std::string& path);

// The patch a CSV point lies on; throws InputError("FILE:LINE: ...") when it lies on none.
PatchPoint locate_point(const Scene& scene, const ProbePoint& point, const std::string& file);

struct ProbeSample {
  Vec3 point;
  PatchPoint where;
  Rgb irradiance, radiosity;  // W/m^2
};

// Throws InputError("FILE:LINE: ...") naming the first point that lies on no patch; `file` is the name
// used in that message.
std::vector<ProbeSample> probe(const Solution& solution, const std::vector<ProbePoint>& points, bool interpolate,
                               const std::string& file);

// The output table: header x,y,z,patch,E_r,E_g,E_b,B_r,B_g,B_b and one row per sample, numbers %.17g.
std::string probe_csv(const Solution& solution, const std::vector<ProbeSample>& samples);

}  // namespace hmcrad
