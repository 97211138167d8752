#include "hmcrad/io/results.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "hmcrad/errors.hpp"
#include "hmcrad/fault.hpp"
#include "hmcrad/io/checksum.hpp"
#include "hmcrad/io/h5.hpp"
#include "hmcrad/parallel.hpp"
#include "hmcrad/provenance.hpp"
#include "hmcrad/settings.hpp"
#include "hmcrad/solution.hpp"
#include "hmcrad/version.hpp"

namespace hmcrad {

Rgb node_irradiance(const Node& node, const Rgb& weight, const Scene& scene, std::uint64_t photons,
                    double watts_per_weight) {
  if (photons <= node.start_photon) return {};
  const double area = scene.patches[node.patch].shape.area() * node.area_fraction();
  return weight * (watts_per_weight / (double(photons - node.start_photon) * area));
}

std::vector<Vec3> leaf_corners(const Node& n, const Shape& shape) {
  const double s0 = n.s0(), t0 = n.t0(), s1 = s0 + n.size(), t1 = t0 + n.size();
  std::vector<std::pair<double, double>> st;
  switch (n.cell) {
    case Cell::square: st = {{s0, t0}, {s1, t0}, {s1, t1}, {s0, t1}}; break;
    case Cell::triangle: st = {{s0, t0}, {s1, t0}, {s0, t1}}; break;
    case Cell::triangle_flipped: st = {{s1, t1}, {s0, t1}, {s1, t0}}; break;
  }
  std::vector<Vec3> out;
  for (auto [s, t] : st) out.push_back(shape.point(s, t));
  return out;
}

Rgb node_irradiance_stderr(const Node& node, const Rgb& weight, const Rgb& weight_sq, const Scene& scene,
                           std::uint64_t photons, double watts_per_weight) {
  if (photons <= node.start_photon + 1) return {};
  const double n = double(photons - node.start_photon);
  const double scale = watts_per_weight / (scene.patches[node.patch].shape.area() * node.area_fraction());
  Rgb out;
  for (int c = 0; c < kChannels; ++c) {
    const double mean = weight[c] / n;  // per photon
    const double var = std::max(0.0, weight_sq[c] / n - mean * mean) * n / (n - 1);
    out[c] = scale * std::sqrt(var / n);
  }
  return out;
}

namespace {

std::vector<Rgb> unflatten(const std::vector<double>& values) {
  std::vector<Rgb> out(values.size() / kChannels);
  for (std::size_t i = 0; i < out.size(); ++i)
    for (int c = 0; c < kChannels; ++c) out[i][c] = values[i * kChannels + c];
  return out;
}

// Rows (patches for /mesh) per block of the results' column builds (parallel_for): enough work per
// block that taking one is rare, few enough blocks that the threads even out.
constexpr std::size_t kRowBlock = 256, kPatchBlock = 4;

// Three values a row, filled on `threads` threads.
std::vector<double> flatten(const std::vector<Rgb>& values, int threads) {
  std::vector<double> out(values.size() * kChannels);
  parallel_for(values.size(), threads, [&](std::size_t i) {
    for (int c = 0; c < kChannels; ++c) out[i * kChannels + std::size_t(c)] = values[i][c];
  }, kRowBlock);
  return out;
}

// The structure's arrays and the statistics' arrays side by side in one group, one row per node. The
// columns are built on `threads` threads (each row its own slots, so the bytes do not depend on how
// many); HDF5 is called from this thread only.
void write_forest(const h5::Group& g, const Forest& forest, const NodeStatistics& st, int threads) {
  const std::size_t n = forest.size();
  std::vector<std::int32_t> parent(n), first_child(n), patch(n);
  std::vector<std::uint8_t> depth(n), role(n), cell(n);
  std::vector<std::uint32_t> ix(n), iy(n);
  std::vector<std::uint64_t> start(n);
  parallel_for(n, threads, [&](std::size_t i) {
    const Node node = forest.node(NodeId(i));
    parent[i] = node.parent;
    first_child[i] = node.first_child;
    patch[i] = node.patch;
    depth[i] = node.depth;
    role[i] = std::uint8_t(node.role);
    cell[i] = std::uint8_t(node.cell);
    ix[i] = node.ix;
    iy[i] = node.iy;
    start[i] = node.start_photon;
  }, kRowBlock);
  g.set_attr("patch_count", std::int64_t(forest.patch_count()));
  g.set_attr("max_depth", std::int64_t(forest.max_depth()));
  g.write("parent", parent);
  g.write("first_child", first_child);
  g.write("patch", patch);
  g.write("depth", depth);
  g.write("role", role);
  g.write("cell", cell);
  g.write("ix", ix);
  g.write("iy", iy);
  g.write("start_photon", start);
  g.write("hits", st.hits);
  g.write("weight", flatten(st.weight, threads), kChannels);
  g.write("weight_sq", flatten(st.weight_sq, threads), kChannels);
  g.write("moment1", flatten(st.moment1, threads), kChannels);
  g.write("moment2", flatten(st.moment2, threads), kChannels);
  g.write("preview_base", st.preview_base);
  g.write("next_stage", st.next_stage);
}

void read_forest(const h5::Group& g, Forest& forest, NodeStatistics& st) {
  const auto parent = g.read<std::int32_t>("parent");
  const auto first_child = g.read<std::int32_t>("first_child");
  const auto patch = g.read<std::int32_t>("patch");
  const auto depth = g.read<std::uint8_t>("depth");
  const auto role = g.read<std::uint8_t>("role");
  const auto cell = g.read<std::uint8_t>("cell");
  const auto ix = g.read<std::uint32_t>("ix");
  const auto iy = g.read<std::uint32_t>("iy");
  const auto start = g.read<std::uint64_t>("start_photon");
  st.hits = g.read<std::uint64_t>("hits");
  const auto weight = g.read<double>("weight");
  const auto weight_sq = g.read<double>("weight_sq");
  const auto moment1 = g.read<double>("moment1");
  const auto moment2 = g.read<double>("moment2");
  st.preview_base = g.read<std::uint64_t>("preview_base");
  st.next_stage = g.read<std::uint32_t>("next_stage");
  const std::size_t n = parent.size();
  for (std::size_t size : {first_child.size(), patch.size(), depth.size(), role.size(), cell.size(), ix.size(),
                           iy.size(), start.size(), st.hits.size(), st.preview_base.size(), st.next_stage.size(),
                           weight.size() / 3, weight_sq.size() / 3, moment1.size() / 3, moment2.size() / 3})
    if (size != n) g.fail("forest arrays have different lengths");
  st.weight = unflatten(weight);
  st.weight_sq = unflatten(weight_sq);
  st.moment1 = unflatten(moment1);
  st.moment2 = unflatten(moment2);
  std::vector<Node> nodes(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (role[i] > 2) g.fail("forest has an unknown node role");
    if (cell[i] > 2) g.fail("forest has an unknown node cell");
    nodes[i] = Node{parent[i], first_child[i], patch[i], depth[i], Role(role[i]), Cell(cell[i]), ix[i], iy[i], start[i]};
  }
  try {
    forest = Forest::from_nodes(nodes, int(g.attr_int("patch_count")), int(g.attr_int("max_depth")));
    st.check(forest);
  } catch (const std::exception& e) {
    g.fail(std::string("inconsistent forest: ") + e.what());
  }
}

std::vector<double> vec3_column(const std::vector<Vec3>& v) {
  std::vector<double> out;
  out.reserve(v.size() * 3);
  for (const Vec3& p : v) out.insert(out.end(), {p.x, p.y, p.z});
  return out;
}

// A shape's frame: origin, edge_u, edge_v (m), kind.
struct Frames {
  std::vector<Vec3> origin, edge_u, edge_v;
  std::vector<std::uint8_t> kind;
  std::vector<double> area;
  std::vector<std::string> name;
  void add(const std::string& n, const Shape& s) {
    name.push_back(n);
    origin.push_back(s.origin);
    edge_u.push_back(s.edge_u);
    edge_v.push_back(s.edge_v);
    kind.push_back(std::uint8_t(s.kind));
    area.push_back(s.area());
  }
  void write(const h5::Group& g) const {
    g.write_strings("name", name);
    g.write("kind", kind);
    g.set_attr("kind_values", std::string("0 parallelogram (s, t in [0, 1]), 1 triangle (s, t >= 0, s + t <= 1)"));
    for (auto [key, v] : {std::pair{"origin", &origin}, {"edge_u", &edge_u}, {"edge_v", &edge_v}}) {
      g.write(key, vec3_column(*v), 3);
      g.set_units(key, "m");
    }
    g.write("area", area);
    g.set_units("area", "m^2");
  }
};

// Per surface, in the order node and leaf `patch` indices refer to: what a reader needs to place
// results in the world without the scene reader.
void write_patches(const h5::Group& g, const Scene& scene) {
  Frames f;
  std::vector<double> rho;
  for (const Patch& p : scene.patches) {
    f.add(p.name, p.shape);
    rho.insert(rho.end(), p.reflectance.c.begin(), p.reflectance.c.end());
  }
  f.write(g);
  g.write("reflectance", rho, kChannels);
  g.set_units("reflectance", "1");
}

void write_lights(const h5::Group& g, const Scene& scene) {
  Frames f;
  std::vector<double> power;
  for (const Light& l : scene.lights) {
    f.add(l.name, l.shape);
    power.insert(power.end(), l.power.c.begin(), l.power.c.end());
  }
  f.write(g);
  g.write("power", power, kChannels);
  g.set_units("power", "W");
}

// The clear dielectric spheres (scene1's glass ball, which focuses its caustic): what a reader needs to
// place them, or to find where they send light, without the scene reader. Empty datasets when there are none.
void write_spheres(const h5::Group& g, const Scene& scene) {
  std::vector<std::string> name;
  std::vector<Vec3> centre;
  std::vector<double> radius, ior;
  for (const Sphere& s : scene.spheres) {
    name.push_back(s.name);
    centre.push_back(s.centre);
    radius.push_back(s.radius);
    ior.push_back(s.ior);
  }
  g.write_strings("name", name);
  g.write("centre", vec3_column(centre), 3);
  g.set_units("centre", "m");
  g.write("radius", radius);
  g.set_units("radius", "m");
  g.write("ior", ior);
  g.set_units("ior", "1");
}

// The program's own interpolated solution (what `export --interpolate` writes and `render --interpolate`
// shows): per patch its T-vertex-free triangulation, vertices shared by the triangles that meet there,
// each vertex valued by the Solution's interpolation. Results only: a checkpoint is for resuming.
// Patch p's vertices and triangles follow patch p-1's; each patch fills its own rows, on `threads` threads.
void write_mesh(const h5::Group& g, const Scene& scene, const RunMeta& meta, const RunState& state, int threads) {
  const Solution solution(scene, meta, state, Estimator::levels, threads);  // over the run's state, not a copy
  std::vector<std::int32_t> leaf_row(state.forest.size(), -1);
  {
    std::int32_t row = 0;
    for (NodeId id : state.forest.current_nodes()) leaf_row[std::size_t(id)] = row++;  // write_leaves' order
  }
  const std::size_t patches = scene.patches.size();
  std::vector<std::size_t> first_vertex(patches + 1, 0), first_triangle(patches + 1, 0);
  for (std::size_t p = 0; p < patches; ++p) {
    first_vertex[p + 1] = first_vertex[p] + solution.triangulation(int(p)).vertices().size();
    first_triangle[p + 1] = first_triangle[p] + solution.triangulation(int(p)).triangles().size();
  }
  const std::size_t vertex_count = first_vertex[patches], triangle_count = first_triangle[patches];
  std::vector<double> vertices(3 * vertex_count), irradiance(kChannels * vertex_count), radiosity(kChannels * vertex_count);
  std::vector<std::uint32_t> triangles(3 * triangle_count);
  std::vector<std::int32_t> patch_of(triangle_count), leaf_of(triangle_count);
  parallel_for(patches, threads, [&](std::size_t p) {
    const Patch& patch = scene.patches[p];
    const PatchTriangulation& tri = solution.triangulation(int(p));
    const std::vector<NodeId> nodes = patch_leaf_nodes(state.forest, int(p));
    const auto base = static_cast<std::uint32_t>(first_vertex[p]);
    for (std::size_t k = 0; k < tri.vertices().size(); ++k) {
      const TriVertex& v = tri.vertices()[k];
      const std::size_t row = first_vertex[p] + k;
      const Vec3 x = patch.shape.point(v.s, v.t);
      const Rgb b = patch.reflectance * v.value;  // radiosity B = rho E
      vertices[3 * row] = x.x, vertices[3 * row + 1] = x.y, vertices[3 * row + 2] = x.z;
      for (int c = 0; c < kChannels; ++c) {
        irradiance[kChannels * row + std::size_t(c)] = v.value[c];
        radiosity[kChannels * row + std::size_t(c)] = b[c];
      }
    }
    for (std::size_t k = 0; k < tri.triangles().size(); ++k) {
      const Triangle& t = tri.triangles()[k];
      const std::size_t row = first_triangle[p] + k;
      for (int c = 0; c < 3; ++c) triangles[3 * row + std::size_t(c)] = base + t.v[c];
      patch_of[row] = std::int32_t(p);
      leaf_of[row] = leaf_row[std::size_t(nodes.at(t.owner))];
    }
  }, kPatchBlock);
  g.write("vertices", vertices, 3);
  g.set_units("vertices", "m");
  g.write("irradiance", irradiance, kChannels);
  g.set_units("irradiance", "W/m^2");
  g.write("radiosity", radiosity, kChannels);
  g.set_units("radiosity", "W/m^2");
  g.write("triangles", triangles, 3);
  g.write("patch", patch_of);
  g.write("leaf", leaf_of);
  g.set_attr("estimator", estimator_description(solution.estimator()));
}

// Four rows of three at `out` per leaf; a triangular leaf leaves the fourth NaN.
void append_corners(double* out, const Node& n, const Shape& shape) {
  const std::vector<Vec3> corners = leaf_corners(n, shape);
  std::fill(out, out + 12, std::numeric_limits<double>::quiet_NaN());
  for (const Vec3& p : corners) *out++ = p.x, *out++ = p.y, *out++ = p.z;
}

// One tree per patch, each root the patch's shape: a file edited by hand (or a scene text that does not
// match its forest) is refused rather than read as if triangles were squares.
void check_forest_shapes(const std::string& path, const Scene& scene, const Forest& forest) {
  if (std::size_t(forest.patch_count()) != scene.patches.size())
    throw InputError(path + ": the forest has " + std::to_string(forest.patch_count()) + " trees but the scene has " +
                     std::to_string(scene.patches.size()) + " patches");
  for (int p = 0; p < forest.patch_count(); ++p) {
    const bool triangle = forest.node(forest.root(p)).is_triangle();
    if (triangle != scene.patches[std::size_t(p)].shape.is_triangle())
      throw InputError(path + ": the tree of patch '" + scene.patches[std::size_t(p)].name + "' is a " +
                       (triangle ? "triangle" : "square") + " but the patch is not");
  }
}

// One row per current node, in id order; the rows are built on `threads` threads.
void write_leaves(const h5::Group& g, const Scene& scene, const RunMeta& meta, const RunState& state, int threads) {
  const NodeStatistics& st = state.statistics;
  const std::vector<NodeId> ids = state.forest.current_nodes();
  const std::size_t n = ids.size();
  std::vector<std::int32_t> patch(n);
  std::vector<std::uint8_t> depth(n), cell(n);
  std::vector<std::uint64_t> hits(n);
  std::vector<double> bounds(4 * n), corners(12 * n), weight(kChannels * n), irradiance(kChannels * n),
      irradiance_stderr(kChannels * n), radiosity(kChannels * n), radiosity_stderr(kChannels * n);
  parallel_for(n, threads, [&](std::size_t i) {
    const NodeId id = ids[i];
    const Node node = state.forest.node(id);
    const Shape& shape = scene.patches[node.patch].shape;
    const Rgb& rho = scene.patches[node.patch].reflectance;
    patch[i] = node.patch;
    depth[i] = node.depth;
    cell[i] = std::uint8_t(node.cell);
    hits[i] = st.hits[id];
    const double s0 = node.s0(), t0 = node.t0();
    const double box[4] = {s0, t0, s0 + node.size(), t0 + node.size()};
    std::copy(box, box + 4, bounds.begin() + std::ptrdiff_t(4 * i));
    append_corners(corners.data() + 12 * i, node, shape);
    const Rgb e = node_irradiance(node, st.weight[id], scene, state.photons_done, meta.watts_per_weight);
    const Rgb e_err =
        node_irradiance_stderr(node, st.weight[id], st.weight_sq[id], scene, state.photons_done, meta.watts_per_weight);
    const Rgb b = rho * e, b_err = rho * e_err;
    for (int c = 0; c < kChannels; ++c) {
      const std::size_t k = kChannels * i + std::size_t(c);
      weight[k] = st.weight[id][c];
      irradiance[k] = e[c];
      irradiance_stderr[k] = e_err[c];
      radiosity[k] = b[c];
      radiosity_stderr[k] = b_err[c];
    }
  }, kRowBlock);
  g.write("node", std::vector<std::int32_t>(ids.begin(), ids.end()));
  g.write("patch", patch);
  g.write("depth", depth);
  g.write("bounds", bounds, 4);
  g.set_units("bounds", "1");
  g.write("corners", corners, 3);  // (4 L, 3): leaf i's corners are rows 4i .. 4i+3
  g.set_units("corners", "m");
  // The leaf's shape within its bounds (docs/results-format.md): 0 the square, 1 the triangle with corners
  // (s0,t0) (s1,t0) (s0,t1), 2 the triangle with corners (s1,t1) (s0,t1) (s1,t0).
  g.write("cell", cell);
  g.write("hits", hits);
  g.write("weight", weight, kChannels);
  g.set_units("weight", "1");
  g.write("irradiance", irradiance, kChannels);
  g.write("irradiance_stderr", irradiance_stderr, kChannels);
  g.write("radiosity", radiosity, kChannels);
  g.write("radiosity_stderr", radiosity_stderr, kChannels);
  for (const char* name : {"irradiance", "irradiance_stderr", "radiosity", "radiosity_stderr"}) g.set_units(name, "W/m^2");
}

void write_history(const h5::Group& g, const std::vector<EpochRecord>& h) {
  auto col = [&](auto f) {
    std::vector<decltype(f(h[0]))> out;
    for (const auto& r : h) out.push_back(f(r));
    return out;
  };
  if (h.empty()) return;
  g.write("photons", col([](const EpochRecord& r) { return r.photons; }));
  g.write("leaves", col([](const EpochRecord& r) { return r.leaves; }));
  g.write("nodes", col([](const EpochRecord& r) { return r.nodes; }));
  g.write("splits", col([](const EpochRecord& r) { return r.splits; }));
  g.write("error", col([](const EpochRecord& r) { return r.error; }));
  g.write("error_interpolated", col([](const EpochRecord& r) { return r.error_interpolated; }));
  for (const char* name : {"error", "error_interpolated"}) g.set_units(name, "1");
}

std::vector<EpochRecord> read_history(const h5::Group& root) {
  if (!root.exists("history") || !root.open_group("history").exists("photons")) return {};
  const h5::Group g = root.open_group("history");
  const auto photons = g.read<std::uint64_t>("photons");
  const auto leaves = g.read<std::uint64_t>("leaves");
  const auto nodes = g.read<std::uint64_t>("nodes");
  const auto splits = g.read<std::uint64_t>("splits");
  const auto error = g.read<double>("error");
  const auto error_i = g.read<double>("error_interpolated");
  const auto seconds = root.open_group("provenance").read<double>("epoch_seconds");
  std::vector<EpochRecord> h(photons.size());
  for (std::size_t i = 0; i < h.size(); ++i) {
    if (i >= leaves.size() || i >= nodes.size() || i >= splits.size() || i >= seconds.size() || i >= error.size() ||
        i >= error_i.size())
      g.fail("history arrays have different lengths");
    h[i] = {photons[i], leaves[i], nodes[i], splits[i], seconds[i], error[i], error_i[i]};
  }
  return h;
}

void write_stages(const h5::Group& g, const std::vector<Stage>& stages) {
  std::vector<double> table;
  for (const Stage& s : stages) table.insert(table.end(), {double(s.hits), s.threshold});
  g.write("stages", table, 2);
}

// Every scalar setting as a /run attribute of the same name (the stage table actually used is the
// /run/stages dataset); booleans as int64 0/1.
void write_settings(const h5::Group& run, const RunSettings& s) {
  for (const Setting& def : settings()) {
    const SettingValue v = def.get(s);
    if (const auto* i = std::get_if<std::int64_t>(&v)) run.set_attr(std::string(def.name), *i);
    else if (const auto* d = std::get_if<double>(&v)) run.set_attr(std::string(def.name), *d);
    else if (const auto* b = std::get_if<bool>(&v)) run.set_attr(std::string(def.name), std::int64_t(*b));
    else if (const auto* t = std::get_if<std::string>(&v)) run.set_attr(std::string(def.name), *t);
  }
}

// The settings the run used, each checked as the scene file's would be: a damaged file is refused,
// never run with a value no user could have given.
void read_settings(const h5::Group& run, RunSettings& s) {
  for (const Setting& def : settings()) {
    const std::string name(def.name);
    SettingValue v = def.get(s);
    if (def.type == SettingType::stages) continue;  // the /run/stages dataset, read with the criterion
    if (!run.has_attr(name)) run.fail("missing attribute '" + name + "'");
    switch (def.type) {
      case SettingType::integer: v = run.attr_int(name); break;
      case SettingType::real: v = run.attr_double(name); break;
      case SettingType::boolean: v = run.attr_int(name) != 0; break;
      case SettingType::choice:
      case SettingType::text: v = run.attr_string(name); break;
      case SettingType::stages: continue;
    }
    if (const std::string why = def.check(v); !why.empty()) run.fail("attribute '" + name + "' " + why);
    def.set(s, v);
  }
}

// The files the scene's meshes read, one "SHA256  PATH" line each (the format sha256sum -c checks).
std::string mesh_manifest(const Scene& scene) {
  std::string out;
  for (const MeshFileDigest& f : scene.mesh_files) out += f.sha256 + "  " + f.path + "\n";
  return out;
}

// The scene was re-read from its text, meshes from their files as they are now: each must be the file
// the run read, or the forest would be of other surfaces.
void check_mesh_files(const std::string& path, const std::string& recorded, const Scene& now) {
  std::istringstream lines(recorded);
  std::string line;
  std::size_t i = 0;
  for (; std::getline(lines, line); ++i) {
    const std::string sha = line.substr(0, 64), file = line.size() > 66 ? line.substr(66) : "";
    if (i >= now.mesh_files.size() || now.mesh_files[i].path != file)
      throw InputError(path + ": the scene's meshes now read other files than the run did (" + file +
                       "); restore the scene and mesh files the run used");
    if (now.mesh_files[i].sha256 != sha)
      throw InputError(path + ": mesh file " + file + " has changed since this file was written (SHA-256 " +
                       sha.substr(0, 12) + "..., now " + now.mesh_files[i].sha256.substr(0, 12) +
                       "...); restore the file the run used");
  }
  if (i != now.mesh_files.size())
    throw InputError(path + ": the scene's meshes now read more files than the run did (" + now.mesh_files[i].path +
                     "); restore the scene and mesh files the run used");
}

void write_contents(const h5::Group& f, bool checkpoint, const Scene& scene, const RunMeta& meta,
                    const RunState& state, int threads) {
  f.set_attr("filetype", std::string(checkpoint ? kCheckpointFileType : kResultFileType));
  f.set_attr("format_version", kFormatVersion);

  const h5::Group sc = f.create_group("scene");
  sc.write_string("text", scene.text);
  sc.set_attr("path", scene.path);
  if (!scene.mesh_files.empty()) sc.write_string("mesh_files", mesh_manifest(scene));

  const RunSettings& s = scene.settings;
  const h5::Group run = f.create_group("run");
  write_settings(run, s);
  run.set_attr("photons_done", std::int64_t(state.photons_done));
  run.set_attr("epochs_done", std::int64_t(state.epochs_done));
  run.set_attr("variance_k", meta.criterion.k);
  run.set_attr("watts_per_weight", meta.watts_per_weight);
  run.set_attr("reference_noise", meta.reference_noise);
  write_stages(run, meta.criterion.stages);

  write_patches(f.create_group("patches"), scene);
  write_lights(f.create_group("lights"), scene);
  write_spheres(f.create_group("spheres"), scene);
  write_forest(f.create_group("forest"), state.forest, state.statistics, threads);
  write_leaves(f.create_group("leaves"), scene, meta, state, threads);
  if (!checkpoint) write_mesh(f.create_group("mesh"), scene, meta, state, threads);
  f.write("nodes_per_depth", state.forest.nodes_per_depth());
  write_history(f.create_group("history"), state.history);

  const h5::Group st = f.create_group("stats");
  st.write("exact", state.stats.data);
  const TraceStats t = state.stats.totals();
  st.set_attr("photons", std::int64_t(t.photons));
  st.set_attr("rays", std::int64_t(t.rays));
  st.set_attr("diffuse_hits", std::int64_t(t.diffuse_hits));
  st.set_attr("capped_photons", std::int64_t(t.capped_photons));
  st.set_attr("escaped_photons", std::int64_t(t.escaped_photons));
  st.set_attr("roulette_kills", std::int64_t(t.roulette_kills));

  const h5::Group rf = f.create_group("refine");
  rf.write("report", std::vector<std::uint64_t>{state.refine.tests, state.refine.splits, state.refine.refused_depth,
                                                state.refine.refused_nodes});

  // What legitimately differs between equivalent runs: rank count, timings, program version.
  const h5::Group pv = f.create_group("provenance");
  pv.set_attr("program_version", std::string(kVersion));
  pv.set_attr("source_revision", source_revision());
  pv.set_attr("time_utc", utc_timestamp());
  pv.set_attr("command_line", recorded_command_line());
  pv.write_strings("hosts", meta.hosts);
  pv.set_attr("ranks", std::int64_t(meta.ranks));
  pv.set_attr("seconds", state.seconds);
  pv.set_attr("reduce_seconds", state.reduce_seconds);
  pv.set_attr("decide_seconds", state.decide_seconds);
  pv.set_attr("broadcast_seconds", state.broadcast_seconds);
  pv.set_attr("bytes_reduced", std::int64_t(state.bytes_reduced));
  pv.set_attr("bytes_broadcast", std::int64_t(state.bytes_broadcast));
  std::vector<double> seconds;
  for (const auto& r : state.history) seconds.push_back(r.seconds);
  pv.write("epoch_seconds", seconds);
  pv.set_units("epoch_seconds", "s");
}

}  // namespace

void write_run_file(const std::string& path, bool checkpoint, const Scene& scene, const RunMeta& meta,
                    const RunState& state, int threads) {
  const std::string tmp = path + ".tmp";
  std::error_code ec;
  try {
    h5::Group f = h5::create_file(tmp, kChecksumBlock);
    write_contents(f, checkpoint, scene, meta, state, threads);
    f.flush();
    f.close();
    write_checksum(tmp);
    fault_point("write");  // fault tests hold here: written in full, not yet in place
  } catch (const std::exception& e) {
    // The file is closed here (end of the try block): remove the partial one; `path` is untouched.
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error(std::string(e.what()) + "; " + path + " was not written (the previous one, if any, is intact)");
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error(path + ": cannot move the finished file into place (" + ec.message() + ")");
  }
}

RunFile read_run_file(const std::string& path) {
  verify_checksum(path);
  return read_run_file_unverified(path);
}

RunFile read_run_file_unverified(const std::string& path) {
  try {
    const h5::Group f = h5::open_file(path);
    RunFile out;
    out.path = path;
    const std::string type = f.has_attr("filetype") ? f.attr_string("filetype") : "";
    if (type != kResultFileType && type != kCheckpointFileType)
      throw InputError(path + ": not an hmcrad result or checkpoint (filetype '" + type + "')");
    out.checkpoint = type == kCheckpointFileType;
    const std::int64_t version = f.attr_int("format_version");
    if (version != kFormatVersion)
      throw InputError(path + ": format version " + std::to_string(version) + ", this program reads version " +
                       std::to_string(kFormatVersion) + "; use the hmcrad that wrote it");
    const h5::Group sc = f.open_group("scene");
    out.scene = parse_scene(sc.read_string("text"), sc.attr_string("path"));
    check_mesh_files(path, sc.exists("mesh_files") ? sc.read_string("mesh_files") : "", out.scene);
    const h5::Group run = f.open_group("run");
    out.meta.method = run.attr_string("method");  // as run: "uniform" or the criterion's name
    out.meta.watts_per_weight = run.attr_double("watts_per_weight");
    out.meta.reference_noise = run.has_attr("reference_noise") ? run.attr_double("reference_noise") : -1;
    out.meta.criterion.k = run.attr_double("variance_k");
    out.meta.criterion.retest = run.attr_int("retest_after_last_stage") != 0;
    std::size_t cols = 0;
    const auto table = run.read<double>("stages", &cols);
    for (std::size_t i = 0; i + 1 < table.size(); i += 2) {
      if (!(table[i] >= 0 && table[i] < 0x1p63))  // converted below: out of range is undefined
        throw InputError(path + ": run/stages holds a hit count that is not a number from 0 to 2^63 (damaged file?)");
      out.meta.criterion.stages.push_back({std::uint64_t(table[i]), table[i + 1]});
    }
    out.meta.ranks = int(f.open_group("provenance").attr_int("ranks"));
    read_settings(run, out.scene.settings);

    RunState& st = out.state;
    st.photons_done = std::uint64_t(run.attr_int("photons_done"));
    st.epochs_done = std::uint64_t(run.attr_int("epochs_done"));
    if (!(std::isfinite(out.meta.watts_per_weight) && out.meta.watts_per_weight > 0))
      throw InputError(path + ": run/watts_per_weight is not a positive number (damaged file?)");
    if (st.photons_done > out.scene.settings.photons)
      throw InputError(path + ": run/photons_done exceeds run/photons (damaged file?)");
    read_forest(f.open_group("forest"), st.forest, st.statistics);
    check_forest_shapes(path, out.scene, st.forest);
    st.history = read_history(f);
    st.stats.data = f.open_group("stats").read<std::uint64_t>("exact");
    if (st.stats.data.size() != ExactStats().data.size()) throw InputError(path + ": stats have the wrong length");
    const auto rep = f.open_group("refine").read<std::uint64_t>("report");
    if (rep.size() != 4) throw InputError(path + ": refine report has the wrong length");
    st.refine = {rep[0], rep[1], rep[2], rep[3]};
    const h5::Group pv = f.open_group("provenance");
    st.seconds = pv.attr_double("seconds");
    // Exchange timings are provenance only: files written before they were recorded still read.
    auto optional_double = [&](const char* name) { return pv.has_attr(name) ? pv.attr_double(name) : 0.0; };
    auto optional_int = [&](const char* name) { return pv.has_attr(name) ? std::uint64_t(pv.attr_int(name)) : 0; };
    st.reduce_seconds = optional_double("reduce_seconds");
    st.decide_seconds = optional_double("decide_seconds");
    st.broadcast_seconds = optional_double("broadcast_seconds");
    st.bytes_reduced = optional_int("bytes_reduced");
    st.bytes_broadcast = optional_int("bytes_broadcast");
    return out;
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(e.what());
  }
}

}  // namespace hmcrad
