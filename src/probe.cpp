#include "hmcrad/probe.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>

#include "hmcrad/errors.hpp"

namespace hmcrad {

// ---- points on patches ----------------------------------------------------------------------------

void parallelogram_coordinates(const Parallelogram& q, const Vec3& point, double& s, double& t) {
  // Least squares in the plane: the Gram system of the two edges (exact for points on the plane).
  const Vec3 r = point - q.origin;
  const double a = dot(q.edge_u, q.edge_u), b = dot(q.edge_u, q.edge_v), c = dot(q.edge_v, q.edge_v);
  const double ru = dot(r, q.edge_u), rv = dot(r, q.edge_v);
  const double det = a * c - b * b;
  s = (c * ru - b * rv) / det;
  t = (a * rv - b * ru) / det;
}

namespace {

// Candidate ordering: nearer the plane first, then the front side, then (by the caller's scan order)
// the lower index.
bool better(const PatchPoint& a, const PatchPoint& b) {
  if (std::abs(a.distance) != std::abs(b.distance)) return std::abs(a.distance) < std::abs(b.distance);
  return a.distance >= 0 && b.distance < 0;
}

}  // namespace

std::optional<PatchPoint> find_patch(const Scene& scene, const Vec3& point) {
  std::optional<PatchPoint> best;
  for (int p = 0; p < int(scene.patches.size()); ++p) {
    const Parallelogram& q = scene.patches[p].shape;
    const double distance = dot(point - q.origin, q.normal());
    if (!(std::abs(distance) <= kProbeTolerance)) continue;
    double s, t;
    parallelogram_coordinates(q, point, s, t);
    // The edge tolerance in parameter units is the metric tolerance over the edge's length.
    const double es = kProbeTolerance / length(q.edge_u), et = kProbeTolerance / length(q.edge_v);
    if (!(s >= -es && s <= 1 + es && t >= -et && t <= 1 + et)) continue;
    if (q.is_triangle()) {
      // The third edge s + t = 1: a point a distance d beyond it has s + t - 1 <= d / |edge_u| + d / |edge_v|.
      if (!(s + t <= 1 + es + et)) continue;
    }
    q.clamp(s, t);
    const PatchPoint candidate{p, s, t, distance};
    if (!best || better(candidate, *best)) best = candidate;
  }
  return best;
}

// ---- CSV input ------------------------------------------------------------------------------------

namespace {

std::string trim(const std::string& s) {
  const auto first = s.find_first_not_of(" \t\r");
  if (first == std::string::npos) return "";
  return s.substr(first, s.find_last_not_of(" \t\r") - first + 1);
}

std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> out;
  std::size_t begin = 0;
  for (;;) {
    const std::size_t comma = line.find(',', begin);
    out.push_back(trim(line.substr(begin, comma == std::string::npos ? std::string::npos : comma - begin)));
    if (comma == std::string::npos) return out;
    begin = comma + 1;
  }
}

// The whole field must be one finite number (strtod alone would accept "1.5abc" as 1.5).
bool parse_number(const std::string& field, double& out) {
  if (field.empty()) return false;
  char* end = nullptr;
  errno = 0;
  out = std::strtod(field.c_str(), &end);
  return end == field.c_str() + field.size() && errno != ERANGE && std::isfinite(out);
}

struct Columns {
  std::size_t index[3];
  std::size_t needed;  // fields a data line must have
};

Columns header_columns(const std::string& path, const std::string& line) {
  const std::vector<std::string> names = split_fields(line);
  Columns cols{};
  const char* wanted[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    const auto it = std::find(names.begin(), names.end(), wanted[k]);
    if (it == names.end())
      throw InputError(located(path, 1, 0, std::string("the header has no '") + wanted[k] +
                                               "' column (it needs x, y and z, e.g. 'x,y,z')"));
    if (std::find(it + 1, names.end(), wanted[k]) != names.end())
      throw InputError(located(path, 1, 0, std::string("the header names the '") + wanted[k] + "' column twice"));
    cols.index[k] = static_cast<std::size_t>(it - names.begin());
  }
  cols.needed = 1 + std::max({cols.index[0], cols.index[1], cols.index[2]});
  return cols;
}

Vec3 data_point(const std::string& path, int line_no, const std::string& line, const Columns& cols) {
  const std::vector<std::string> fields = split_fields(line);
  if (fields.size() < cols.needed)
    throw InputError(located(path, line_no, 0, "expected at least " + std::to_string(cols.needed) +
                                                   " comma-separated fields, found " + std::to_string(fields.size())));
  double v[3];
  const char* names[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k)
    if (!parse_number(fields[cols.index[k]], v[k]))
      throw InputError(located(path, line_no, 0, std::string(names[k]) + " is not a finite number: '" +
                                                     fields[cols.index[k]] + "'"));
  return {v[0], v[1], v[2]};
}

}  // namespace

std::vector<ProbePoint> read_points_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(located(path, 0, 0, "cannot open the points file"));
  std::string line;
  if (!std::getline(in, line) || trim(line).empty())
    throw InputError(located(path, 1, 0, "expected a header line naming the x, y and z columns"));
  const Columns cols = header_columns(path, line);
  std::vector<ProbePoint> points;
  for (int line_no = 2; std::getline(in, line); ++line_no) {
    if (trim(line).empty()) continue;
    points.push_back({data_point(path, line_no, line, cols), line_no});
  }
  return points;
}

// ---- probing --------------------------------------------------------------------------------------

PatchPoint locate_point(const Scene& scene, const ProbePoint& p, const std::string& file) {
  const std::optional<PatchPoint> where = find_patch(scene, p.point);
  if (!where) {
    char xyz[128];
    std::snprintf(xyz, sizeof xyz, "(%.9g, %.9g, %.9g)", p.point.x, p.point.y, p.point.z);
    throw InputError(located(file, p.line, 0, std::string("the point ") + xyz + " lies on no patch (within " +
                                                  "0.1 mm of a patch's plane and inside it)"));
  }
  return *where;
}

std::vector<ProbeSample> probe(const Solution& solution, const std::vector<ProbePoint>& points, bool interpolate,
                               const std::string& file) {
  std::vector<ProbeSample> out;
  out.reserve(points.size());
  for (const ProbePoint& p : points) {
    const PatchPoint where = locate_point(solution.scene(), p, file);
    const Rgb e = solution.irradiance(where.patch, where.s, where.t, interpolate);
    out.push_back({p.point, where, e, solution.scene().patches[where.patch].reflectance * e});
  }
  return out;
}

std::string probe_csv(const Solution& solution, const std::vector<ProbeSample>& samples) {
  std::string out = "x,y,z,patch,E_r,E_g,E_b,B_r,B_g,B_b\n";
  char buf[64];
  auto number = [&](double v, char sep) {
    std::snprintf(buf, sizeof buf, "%.17g%c", v, sep);
    out += buf;
  };
  for (const ProbeSample& s : samples) {
    number(s.point.x, ',');
    number(s.point.y, ',');
    number(s.point.z, ',');
    out += solution.scene().patches[s.where.patch].name + ",";
    for (int c = 0; c < kChannels; ++c) number(s.irradiance[c], ',');
    for (int c = 0; c < kChannels; ++c) number(s.radiosity[c], c + 1 < kChannels ? ',' : '\n');
  }
  return out;
}

}  // namespace hmcrad
