#include "hmcrad/viewer.hpp"

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "hmcrad/io/ply.hpp"
#include "hmcrad/render.hpp"

namespace hmcrad {

namespace {

// A JavaScript array of numbers, 6 significant digits (a micrometre in a 100 m scene).
class Numbers {
 public:
  void add(double v) {
    if (!text_.empty()) text_ += ',';
    if (!std::isfinite(v)) {
      text_ += "null";
      return;
    }
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    text_ += buf;
  }
  void add(const Vec3& v) { add(v.x), add(v.y), add(v.z); }
  void add(const Rgb& v) { add(v[0]), add(v[1]), add(v[2]); }
  std::string str() const { return "[" + text_ + "]"; }

 private:
  std::string text_;
};

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += static_cast<unsigned char>(c) < 0x20 ? ' ' : c;
  }
  return out + "\"";
}

std::string object(const std::vector<std::pair<std::string, std::string>>& fields) {
  std::string out = "{";
  for (const auto& [k, v] : fields) {
    if (out.size() > 1) out += ',';
    out += quoted(k);
    out += ':';
    out += v;
  }
  return out + "}";
}

std::string camera_object(const Camera& c) {
  Numbers eye, at, up;
  eye.add(c.eye), at.add(c.look_at), up.add(c.up);
  return object({{"eye", eye.str()}, {"look_at", at.str()}, {"up", up.str()},
                 {"vfov", std::to_string(c.vfov_degrees)}, {"width", std::to_string(c.width)},
                 {"height", std::to_string(c.height)}});
}

// Every current leaf as a quad (corners counter-clockwise from the front; a triangle repeats its last
// corner, so its second half is empty), with what picking shows.
std::string leaves_object(const Solution& solution) {
  const RunState& state = solution.state();
  const Scene& scene = solution.scene();
  const NodeStatistics& st = state.statistics;
  Numbers corners, radiance, irradiance, stderr_, patch;
  for (NodeId id : state.forest.current_nodes()) {
    const Node n = state.forest.node(id);
    const Patch& p = scene.patches[n.patch];
    std::vector<Vec3> c = leaf_corners(n, p.shape);
    if (c.size() == 3) c.push_back(c.back());
    for (const Vec3& v : c) corners.add(v);
    // Drawn: the displayed value (the estimator's); picked: the leaf's own tally and its standard error.
    const Rgb& e = solution.node_irradiance()[id];
    radiance.add(p.reflectance * e / kPi);
    irradiance.add(node_irradiance(n, st.weight[id], scene, state.photons_done, solution.meta().watts_per_weight));
    stderr_.add(node_irradiance_stderr(n, st.weight[id], st.weight_sq[id], scene, state.photons_done,
                                       solution.meta().watts_per_weight));
    patch.add(double(n.patch));
  }
  return object({{"corners", corners.str()}, {"radiance", radiance.str()}, {"irradiance", irradiance.str()},
                 {"irradiance_stderr", stderr_.str()}, {"patch", patch.str()}});
}

std::string interpolated_object(const SurfaceMesh& mesh) {
  Numbers positions, radiance, indices;
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    positions.add(mesh.positions[i]);
    radiance.add(mesh.radiosity[i] / kPi);
  }
  for (const auto& t : mesh.faces)
    for (std::uint32_t v : t) indices.add(double(v));
  return object({{"positions", positions.str()}, {"radiance", radiance.str()}, {"indices", indices.str()}});
}

// Lights show their emitted radiance power / (area pi) on the front, as render's do.
std::string lights_object(const Scene& scene) {
  Numbers corners, radiance;
  for (const Light& l : scene.lights) {
    const Shape& s = l.shape;
    for (const Vec3& c : {s.origin, s.origin + s.edge_u, s.origin + s.edge_u + s.edge_v, s.origin + s.edge_v})
      corners.add(c);
    radiance.add(l.power / (s.area() * kPi));
  }
  return object({{"corners", corners.str()}, {"radiance", radiance.str()}});
}

std::string spheres_object(const Scene& scene) {
  Numbers centres, radii;
  for (const Sphere& s : scene.spheres) centres.add(s.centre), radii.add(s.radius);
  return object({{"centres", centres.str()}, {"radii", radii.str()}});
}

}  // namespace

std::string viewer_data_script(const Solution& solution, const ViewOptions& options, const std::string& title) {
  const Scene& scene = solution.scene();
  const SurfaceMesh interpolated = surface_mesh(solution, true, options.exposure_stops, options.curve);
  std::vector<Rgb> radiance;
  for (const Rgb& b : interpolated.radiosity) radiance.push_back(b / kPi);
  const DisplayMapping mapping = DisplayMapping::choose(options.exposure_stops, radiance, options.curve);
  std::string names = "[";
  for (const Patch& p : scene.patches) {
    if (names.size() > 1) names += ',';
    names += quoted(p.name);
  }
  names += "]";
  char scale[32];
  std::snprintf(scale, sizeof scale, "%.9g", mapping.scale());
  const std::string data = object({
      {"title", quoted(title)},
      {"camera", camera_object(scene.camera ? *scene.camera : default_camera(scene))},
      {"exposure_scale", scale},
      {"tone", quoted(tone_curve_name(options.curve))},
      {"patch_names", names},
      {"leaves", leaves_object(solution)},
      {"interpolated", interpolated_object(interpolated)},
      {"lights", lights_object(scene)},
      {"spheres", spheres_object(scene)},
  });
  return "// Written by hmcrad view: the solution as the viewer draws it (see viewer.js).\nwindow.HMCRAD_SCENE = " +
         data + ";\n";
}

}  // namespace hmcrad
