// Loading a scene from TOML. Every value is checked where it is read, so that an error can name the
// file, line and column of the offending value and say how to fix it; nothing half-valid escapes.
#include "hmcrad/scene.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include "hmcrad/chart.hpp"
#include "hmcrad/errors.hpp"
#include "hmcrad/mesh.hpp"

namespace hmcrad {

double Scene::total_power() const {
  double sum = 0;
  for (const Light& light : lights) sum += light.power.sum();
  return sum;
}

namespace {

constexpr std::array<std::string_view, 6> kBoxFaces = {"bottom", "top", "x-", "x+", "z-", "z+"};

// Face `face` of the box [lo, hi]. The edge order is chosen so that cross(edge_u, edge_v) points out
// of the box: transport decides front/back by that cross product, so getting it wrong flips a face.
Parallelogram box_face(std::size_t face, const Vec3& lo, const Vec3& hi) {
  const Vec3 dx{hi.x - lo.x, 0, 0}, dy{0, hi.y - lo.y, 0}, dz{0, 0, hi.z - lo.z};
  switch (face) {
    case 0: return {lo, dx, dz};                   // bottom: x * z = -y
    case 1: return {{lo.x, hi.y, lo.z}, dz, dx};   // top:    z * x = +y
    case 2: return {lo, dz, dy};                   // x-:     z * y = -x
    case 3: return {{hi.x, lo.y, lo.z}, dy, dz};   // x+:     y * z = +x
    case 4: return {lo, dy, dx};                   // z-:     y * x = -z
    default: return {{lo.x, lo.y, hi.z}, dx, dy};  // z+:     x * y = +z
  }
}

using Keys = std::span<const std::string_view>;

bool contains(Keys list, std::string_view s) { return std::find(list.begin(), list.end(), s) != list.end(); }

}  // namespace

void add_box(Scene& scene, const std::string& name, const Vec3& lo, const Vec3& hi, const Rgb& reflectance,
             const std::vector<std::string>& omit) {
  if (!(lo.x < hi.x && lo.y < hi.y && lo.z < hi.z))
    throw std::invalid_argument("add_box: box '" + name + "' needs lo < hi on every axis");
  for (const std::string& face : omit)
    if (std::find(kBoxFaces.begin(), kBoxFaces.end(), face) == kBoxFaces.end())
      throw std::invalid_argument("add_box: unknown face '" + face + "'");
  for (std::size_t f = 0; f < kBoxFaces.size(); ++f) {
    if (std::find(omit.begin(), omit.end(), kBoxFaces[f]) != omit.end()) continue;
    scene.patches.push_back({name + "." + std::string(kBoxFaces[f]), box_face(f, lo, hi), reflectance});
  }
}

namespace {

// The keys each table accepts; unknown keys are errors (a typo must not silently become a default).
constexpr std::string_view kTopLevel[] = {"run", "camera", "patch", "box", "light", "sphere", "mesh"};
constexpr std::string_view kPatchKeys[] = {"name", "origin", "edge_u", "edge_v", "shape", "reflectance"};
constexpr std::string_view kBoxKeys[] = {"name", "min", "max", "reflectance", "omit"};
constexpr std::string_view kLightKeys[] = {"name", "origin", "edge_u", "edge_v", "shape", "power"};
constexpr std::string_view kShapes[] = {"parallelogram", "triangle"};
constexpr std::string_view kMeshKeys[] = {"name",        "file",  "scale",     "rotate",         "translate",
                                         "reflectance", "materials", "light", "power", "skip_degenerate"};
constexpr std::string_view kSphereKeys[] = {"name", "centre", "radius", "ior"};
constexpr std::string_view kCameraKeys[] = {"eye", "look_at", "up", "vfov", "width", "height"};

// Edges whose cross product is below this fraction of |u||v| are treated as parallel: such a patch
// has no usable normal and its area is rounding noise.
constexpr double kDegenerateSine = 1e-9;

std::string suggestion(std::string_view given, Keys valid) { return did_you_mean(given, valid); }

std::string format(double x) {
  std::ostringstream out;
  out << x;
  return out.str();
}

std::string describe(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number (" + format(n.as_floating_point()->get()) + ")";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::array: return "an array of " + std::to_string(n.as_array()->size()) + " elements";
    case toml::node_type::table: return "a table";
    default: return "a date/time";
  }
}

// Reads one scene file; knows the file name so every failure can be located.
class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const toml::source_region& at, const std::string& what) const {
    throw InputError(located(file_, static_cast<int>(at.begin.line), static_cast<int>(at.begin.column), what));
  }

  toml::table parse(const std::string& text) const {
    try {
      return toml::parse(std::string_view(text), std::string_view(file_));
    } catch (const toml::parse_error& e) {
      std::string what(e.description());
      std::replace(what.begin(), what.end(), '\n', ' ');  // the message must stay one line
      fail(e.source(), "TOML syntax error: " + what);
    }
  }

  void check_keys(const toml::table& t, Keys valid, const std::string& section) const {
    for (auto&& [key, node] : t)
      if (!contains(valid, key.str()))
        fail(key.source(), "unknown key '" + std::string(key.str()) + "' in " + section + suggestion(key.str(), valid));
  }

  const toml::node& require(const toml::table& t, std::string_view key, const std::string& section) const {
    if (const toml::node* n = t.get(key)) return *n;
    fail(t.source(), "missing required key '" + std::string(key) + "' in " + section);
  }

  const toml::table& table(const toml::node& n, const std::string& name) const {
    if (const toml::table* t = n.as_table()) return *t;
    fail(n.source(), "'" + name + "' must be a table: write [" + name + "] followed by its keys");
  }

  // The entries of [[name]]; a single [name] table is the likely slip, so it gets its own hint.
  std::vector<const toml::table*> tables(const toml::table& root, const std::string& name) const {
    std::vector<const toml::table*> out;
    const toml::node* n = root.get(name);
    if (!n) return out;
    const toml::array* a = n->as_array();
    if (!a) fail(n->source(), "'" + name + "' must be an array of tables: write [[" + name + "]] for each one");
    for (const toml::node& e : *a) {
      if (!e.is_table()) fail(e.source(), "each '" + name + "' entry must be a table, got " + describe(e));
      out.push_back(e.as_table());
    }
    return out;
  }

  double number(const toml::node& n, const std::string& what) const {
    if (const auto* f = n.as_floating_point()) return f->get();
    if (const auto* i = n.as_integer()) return static_cast<double>(i->get());
    fail(n.source(), what + ": expected a number, got " + describe(n));
  }

  double finite(const toml::node& n, const std::string& what) const {
    const double x = number(n, what);
    if (!std::isfinite(x)) fail(n.source(), what + ": must be a finite number, got " + format(x));
    return x;
  }

  // Integers may also be written as integral floats (1e6), which is how people write photon counts.
  std::int64_t integer(const toml::node& n, const std::string& what, std::int64_t lo, std::int64_t hi) const {
    std::int64_t v = 0;
    if (const auto* i = n.as_integer()) {
      v = i->get();
    } else if (const auto* f = n.as_floating_point();
               f && std::abs(f->get()) < 9e15 && f->get() == std::floor(f->get())) {
      v = static_cast<std::int64_t>(f->get());
    } else {
      fail(n.source(), what + ": expected an integer, got " + describe(n));
    }
    if (v < lo || v > hi) {
      const bool open = hi == std::numeric_limits<std::int64_t>::max();
      fail(n.source(),
           what + " must be " +
               (open ? "at least " + std::to_string(lo) : "in " + std::to_string(lo) + ".." + std::to_string(hi)) +
               ", got " + std::to_string(v));
    }
    return v;
  }

  bool boolean(const toml::node& n, const std::string& what) const {
    if (const auto* b = n.as_boolean()) return b->get();
    fail(n.source(), what + ": expected true or false, got " + describe(n));
  }

  std::string string(const toml::node& n, const std::string& what) const {
    const auto* s = n.as_string();
    if (!s) fail(n.source(), what + ": expected a string, got " + describe(n));
    if (s->get().empty()) fail(n.source(), what + ": must not be empty");
    return s->get();
  }

  // Three numbers, shape-checked only; callers decide what values are valid.
  const toml::array& triple(const toml::node& n, const std::string& what) const {
    const toml::array* a = n.as_array();
    const bool ok =
        a && a->size() == 3 && std::all_of(a->begin(), a->end(), [](const toml::node& e) { return e.is_number(); });
    if (!ok) fail(n.source(), what + ": expected an array of 3 numbers, got " + describe(n));
    return *a;
  }

  Vec3 point(const toml::node& n, const std::string& what) const {
    const toml::array& a = triple(n, what);
    return {finite(a[0], what), finite(a[1], what), finite(a[2], what)};
  }

  Rgb reflectance(const toml::node& n, const std::string& what) const {
    const toml::array& a = triple(n, what);
    Rgb rho;
    for (int c = 0; c < kChannels; ++c) {
      rho[c] = number(a[c], what);
      if (!(rho[c] >= 0 && rho[c] <= 1))  // also catches NaN
        fail(a[c].source(), what + ": each channel must be in [0, 1], got " + format(rho[c]));
    }
    return rho;
  }

  Rgb power(const toml::node& n, const std::string& what) const {
    const toml::array& a = triple(n, what);
    Rgb p;
    for (int c = 0; c < kChannels; ++c) {
      p[c] = finite(a[c], what);
      if (p[c] < 0) fail(a[c].source(), what + ": must not be negative, got " + format(p[c]));
    }
    if (p.sum() <= 0) fail(n.source(), what + ": is zero in every channel; a light must emit (watts per channel)");
    return p;
  }

  // Names identify patches, lights and spheres in results, so they must be unique across all three.
  void claim(const std::string& name, const toml::node& at) {
    const auto [it, fresh] = lines_.emplace(name, static_cast<int>(at.source().begin.line));
    if (!fresh)
      fail(at.source(), "duplicate name '" + name + "' (already used at line " + std::to_string(it->second) + ")");
  }

  std::string name(const toml::table& t, const std::string& section) {
    const toml::node& n = require(t, "name", section);
    std::string s = string(n, "name in " + section);
    claim(s, n);
    return s;
  }

  Parallelogram parallelogram(const toml::table& t, const std::string& section) const {
    const toml::node& u_node = require(t, "edge_u", section);
    const toml::node& v_node = require(t, "edge_v", section);
    const Parallelogram p{point(require(t, "origin", section), "origin in " + section),
                          point(u_node, "edge_u in " + section), point(v_node, "edge_v in " + section),
                          shape_kind(t, section)};
    const double lu = length(p.edge_u), lv = length(p.edge_v);
    if (lu == 0) fail(u_node.source(), "edge_u in " + section + ": has zero length, so the area is 0");
    if (lv == 0) fail(v_node.source(), "edge_v in " + section + ": has zero length, so the area is 0");
    if (!(p.area() > kDegenerateSine * lu * lv))
      fail(v_node.source(),
           "edge_v in " + section + ": is parallel to edge_u, so the area is 0; give two non-parallel edges");
    return p;
  }

  // shape = "parallelogram" (the default) or "triangle" (corners origin, origin + edge_u, origin + edge_v).
  ShapeKind shape_kind(const toml::table& t, const std::string& section) const {
    const toml::node* n = t.get("shape");
    if (!n) return ShapeKind::parallelogram;
    const std::string name = string(*n, "shape in " + section);
    if (name == "parallelogram") return ShapeKind::parallelogram;
    if (name == "triangle") return ShapeKind::triangle;
    fail(n->source(), "shape in " + section + ": unknown shape '" + name + "'" + suggestion(name, kShapes));
  }

  Patch patch(const toml::table& t) {
    check_keys(t, kPatchKeys, "[[patch]]");
    Patch p;
    p.name = name(t, "[[patch]]");
    const std::string section = "[[patch]] '" + p.name + "'";
    p.shape = parallelogram(t, section);
    p.reflectance = reflectance(require(t, "reflectance", section), "reflectance in " + section);
    return p;
  }

  Light light(const toml::table& t) {
    check_keys(t, kLightKeys, "[[light]]");
    Light l;
    l.name = name(t, "[[light]]");
    const std::string section = "[[light]] '" + l.name + "'";
    l.shape = parallelogram(t, section);
    l.power = power(require(t, "power", section), "power in " + section);
    return l;
  }

  Sphere sphere(const toml::table& t) {
    check_keys(t, kSphereKeys, "[[sphere]]");
    Sphere s;
    s.name = name(t, "[[sphere]]");
    const std::string section = "[[sphere]] '" + s.name + "'";
    s.centre = point(require(t, "centre", section), "centre in " + section);
    const toml::node& r = require(t, "radius", section);
    s.radius = finite(r, "radius in " + section);
    if (s.radius <= 0) fail(r.source(), "radius in " + section + ": must be positive, got " + format(s.radius));
    if (const toml::node* n = t.get("ior")) {
      s.ior = finite(*n, "ior in " + section);
      if (s.ior < 1)
        fail(n->source(), "ior in " + section + ": index of refraction must be at least 1, got " + format(s.ior));
    }
    return s;
  }

  void box(const toml::table& t, Scene& scene) {
    check_keys(t, kBoxKeys, "[[box]]");
    const toml::node& name_node = require(t, "name", "[[box]]");
    const std::string box_name = string(name_node, "name in [[box]]");
    const std::string section = "[[box]] '" + box_name + "'";
    const Vec3 lo = point(require(t, "min", section), "min in " + section);
    const toml::node& hi_node = require(t, "max", section);
    const Vec3 hi = point(hi_node, "max in " + section);
    for (int axis = 0; axis < 3; ++axis)
      if (!(lo[axis] < hi[axis]))
        fail(hi_node.source(), "max in " + section + ": must exceed min on every axis, but " +
                                   std::string(1, "xyz"[axis]) + " max " + format(hi[axis]) + " <= min " +
                                   format(lo[axis]));
    const Rgb rho = reflectance(require(t, "reflectance", section), "reflectance in " + section);
    const std::vector<std::string> omit =
        t.get("omit") ? faces(*t.get("omit"), "omit in " + section) : std::vector<std::string>{};
    const std::size_t first = scene.patches.size();
    add_box(scene, box_name, lo, hi, rho, omit);
    for (std::size_t i = first; i < scene.patches.size(); ++i) claim(scene.patches[i].name, name_node);
  }

  std::vector<std::string> faces(const toml::node& n, const std::string& what) const {
    const toml::array* a = n.as_array();
    if (!a) fail(n.source(), what + ": expected an array of face names such as [\"bottom\"], got " + describe(n));
    std::vector<std::string> out;
    for (const toml::node& e : *a) {
      const std::string face = string(e, what);
      if (std::find(kBoxFaces.begin(), kBoxFaces.end(), face) == kBoxFaces.end())
        fail(e.source(), what + ": unknown face '" + face + "'" + suggestion(face, kBoxFaces));
      out.push_back(face);
    }
    return out;
  }

  // A [[mesh]]: the file read and checked (mesh.cpp), placed, merged into charts (chart.cpp), and each
  // chart made a patch (reflectance from the material or the overrides) or a light (an emissive
  // material, or the whole mesh with light = true).
  void mesh(const toml::table& t, Scene& scene) {
    check_keys(t, kMeshKeys, "[[mesh]]");
    const toml::node& name_node = require(t, "name", "[[mesh]]");
    const std::string mesh_name = string(name_node, "name in [[mesh]]");
    const std::string section = "[[mesh]] '" + mesh_name + "'";
    const toml::node& file_node = require(t, "file", section);
    const std::filesystem::path given = string(file_node, "file in " + section);
    const std::string path =
        (given.is_absolute() ? given : std::filesystem::path(file_).parent_path() / given).lexically_normal().string();
    const Placement placement = this->placement(t, section);
    MeshReadOptions options;
    if (const toml::node* n = t.get("skip_degenerate")) options.skip_degenerate = boolean(*n, "skip_degenerate in " + section);
    const bool is_light = t.get("light") && boolean(*t.get("light"), "light in " + section);
    std::optional<Rgb> power;
    if (const toml::node* n = t.get("power")) {
      if (!is_light) fail(n->source(), "power in " + section + ": only a mesh with light = true has a power; add light = true or remove power");
      power = this->power(*n, "power in " + section);
    } else if (is_light) {
      fail(t.get("light")->source(), "light in " + section + ": a light mesh needs power = [r, g, b] (W per channel)");
    }

    MeshData data = read_mesh_file(path, options);
    const std::vector<Rgb> rho = mesh_reflectances(t, section, data, is_light);
    for (MeshTriangle& tri : data.triangles) tri = {placement.apply(tri.a), placement.apply(tri.b), placement.apply(tri.c), tri.material};
    double total_area = 0;
    for (const MeshTriangle& tri : data.triangles) total_area += 0.5 * length(cross(tri.b - tri.a, tri.c - tri.a));

    const std::vector<Chart> charts = build_charts(data.triangles);
    for (std::size_t i = 0; i < charts.size(); ++i) {
      const Chart& c = charts[i];
      const MeshMaterial& m = data.materials[c.material];
      const std::string element = mesh_name + "." + std::to_string(i);
      if (is_light || m.emission.sum() > 0) {
        const Rgb p = is_light ? *power * (c.shape.area() / total_area) : m.emission * c.shape.area();
        scene.lights.push_back({element, c.shape, p});
      } else {
        scene.patches.push_back({element, c.shape, rho[c.material]});
      }
      claim(element, name_node);
    }
    for (MeshFileDigest& f : data.files) scene.mesh_files.push_back(std::move(f));
  }

  Placement placement(const toml::table& t, const std::string& section) const {
    Placement p;
    if (const toml::node* n = t.get("scale")) {
      const std::string what = "scale in " + section;
      if (n->is_number()) {
        const double k = finite(*n, what);
        p.scale = {k, k, k};
      } else {
        p.scale = point(*n, what);
      }
      for (int axis = 0; axis < 3; ++axis)
        if (!(p.scale[axis] > 0))
          fail(n->source(), what + ": must be positive on every axis (a mirror turns faces inside out), got " +
                                format(p.scale[axis]));
    }
    if (const toml::node* n = t.get("rotate")) p.rotation_degrees = point(*n, "rotate in " + section);
    if (const toml::node* n = t.get("translate")) p.translation = point(*n, "translate in " + section);
    return p;
  }

  // Reflectance per material: the [[mesh]]'s `materials` entry for it, else the mesh's `reflectance`,
  // else the file's colour; a material that ends up with none is an error naming both fixes.
  std::vector<Rgb> mesh_reflectances(const toml::table& t, const std::string& section, const MeshData& data,
                                     bool is_light) const {
    std::vector<std::optional<Rgb>> rho;
    for (const MeshMaterial& m : data.materials) rho.push_back(m.diffuse);
    if (const toml::node* n = t.get("reflectance")) {
      const Rgb all = reflectance(*n, "reflectance in " + section);
      for (auto& r : rho) r = all;
    }
    if (const toml::node* n = t.get("materials")) {
      const toml::table* table = n->as_table();
      if (!table)
        fail(n->source(), "materials in " + section + ": expected a table of material names to reflectances, such as { wood = [0.5, 0.4, 0.3] }, got " + describe(*n));
      std::vector<std::string> names;
      for (const MeshMaterial& m : data.materials) names.push_back(m.name);
      const std::vector<std::string_view> valid(names.begin(), names.end());
      for (auto&& [key, value] : *table) {
        if (std::find(names.begin(), names.end(), key.str()) == names.end())
          fail(key.source(), "materials in " + section + ": the mesh file has no material '" + std::string(key.str()) + "'" + suggestion(key.str(), valid));
        const Rgb r = reflectance(value, "materials." + std::string(key.str()) + " in " + section);
        for (std::size_t m = 0; m < names.size(); ++m)  // a name may be given to several materials (glTF)
          if (names[m] == key.str()) rho[m] = r;
      }
    }
    std::vector<bool> used(data.materials.size(), false);
    for (const MeshTriangle& tri : data.triangles) used[tri.material] = true;
    std::vector<Rgb> out;
    for (std::size_t m = 0; m < rho.size(); ++m) {
      if (!rho[m] && used[m] && !is_light && data.materials[m].emission.sum() <= 0)
        fail(t.source(), section + ": material '" + data.materials[m].name + "' of " + data.files.front().path +
                             " has no diffuse colour; give reflectance = [r, g, b] or materials = { \"" +
                             data.materials[m].name + "\" = [r, g, b] }");
      out.push_back(rho[m].value_or(Rgb()));
    }
    return out;
  }

  Camera camera(const toml::table& t) const {
    check_keys(t, kCameraKeys, "[camera]");
    Camera c;
    c.eye = point(require(t, "eye", "[camera]"), "eye in [camera]");
    const toml::node& at = require(t, "look_at", "[camera]");
    c.look_at = point(at, "look_at in [camera]");
    const Vec3 view = c.look_at - c.eye;
    if (length(view) == 0) fail(at.source(), "look_at in [camera]: equals eye, so there is no view direction");
    if (const toml::node* n = t.get("up")) {
      c.up = point(*n, "up in [camera]");
      if (!(length(cross(view, c.up)) > kDegenerateSine * length(view) * length(c.up)))
        fail(n->source(), "up in [camera]: must not be zero or parallel to the view direction (look_at - eye)");
    }
    if (const toml::node* n = t.get("vfov")) {
      c.vfov_degrees = finite(*n, "vfov in [camera]");
      if (!(c.vfov_degrees > 0 && c.vfov_degrees < 180))
        fail(n->source(), "vfov in [camera]: vertical field of view must be between 0 and 180 degrees, got " +
                              format(c.vfov_degrees));
    }
    constexpr std::int64_t kMaxPixels = 1 << 16;
    if (const toml::node* n = t.get("width"))
      c.width = static_cast<int>(integer(*n, "width in [camera]", 1, kMaxPixels));
    if (const toml::node* n = t.get("height"))
      c.height = static_cast<int>(integer(*n, "height in [camera]", 1, kMaxPixels));
    return c;
  }

  std::vector<Stage> stages(const toml::node& n) const {
    const toml::array* a = n.as_array();
    if (!a)
      fail(n.source(),
           "stages in [run]: expected an array of [hits, threshold] pairs such as [[300, 0.33], [1200, 0.16]], got " +
               describe(n));
    std::vector<Stage> out;
    for (const toml::node& e : *a) {
      const toml::array* pair = e.as_array();
      if (!pair || pair->size() != 2)
        fail(e.source(), "stages in [run]: each stage must be a [hits, threshold] pair, got " + describe(e));
      Stage s;
      s.hits = static_cast<std::uint64_t>(
          integer((*pair)[0], "stage hits in [run]", 1, std::numeric_limits<std::int64_t>::max()));
      if (!out.empty() && s.hits <= out.back().hits)
        fail((*pair)[0].source(), "stage hits in [run]: must increase strictly from stage to stage, but " +
                                      std::to_string(s.hits) + " follows " + std::to_string(out.back().hits));
      s.threshold = finite((*pair)[1], "stage threshold in [run]");
      if (s.threshold <= 0)
        fail((*pair)[1].source(), "stage threshold in [run]: must be positive, got " + format(s.threshold));
      out.push_back(s);
    }
    return out;
  }

  // A [run] value in its setting's type; the range and every other check is the setting's own
  // (src/settings.cpp), so the scene file and the command line accept exactly the same values.
  SettingValue value(const Setting& def, const toml::node& n) const {
    const std::string what = std::string(def.name) + " in [run]";
    switch (def.type) {
      case SettingType::integer:
        return integer(n, what, std::numeric_limits<std::int64_t>::min(), std::numeric_limits<std::int64_t>::max());
      case SettingType::real: return number(n, what);
      case SettingType::boolean: return boolean(n, what);
      case SettingType::choice: {
        const std::string word = string(n, what);
        if (def.check(word).empty()) return word;
        const std::vector<std::string_view> choices(def.choices.begin(), def.choices.end());
        fail(n.source(), what + ": unknown value '" + word + "'" + suggestion(word, choices));
      }
      case SettingType::text: return string(n, what);
      case SettingType::stages: return stages(n);
    }
    fail(n.source(), what + ": unsupported setting type");
  }

  RunSettings run(const toml::table& t) const {
    std::vector<std::string_view> keys;
    for (const Setting& def : settings()) keys.push_back(def.name);
    check_keys(t, keys, "[run]");
    RunSettings s;
    for (const Setting& def : settings()) {
      const toml::node* n = t.get(def.name);
      if (!n) continue;
      const SettingValue v = value(def, *n);
      if (const std::string why = def.check(v); !why.empty())
        fail(n->source(), std::string(def.name) + " in [run]: " + why);
      def.set(s, v);
    }
    return s;
  }

  // A run or camera key written above every table is the likely slip; say where it belongs.
  static std::string top_level_hint(const std::string& key) {
    if (find_setting(key)) return "; it belongs in [run]";
    if (contains(kCameraKeys, key)) return "; it belongs in [camera]";
    return suggestion(key, kTopLevel);
  }

  void check_top_level(const toml::table& root) const {
    for (auto&& [key, node] : root)
      if (!contains(kTopLevel, key.str()))
        fail(key.source(), "unknown top-level " +
                               std::string(node.is_table() || node.is_array_of_tables() ? "table" : "key") + " '" +
                               std::string(key.str()) + "'" + top_level_hint(std::string(key.str())));
  }

 private:
  std::string file_;
  std::map<std::string, int> lines_;  // name -> line of first use
};

}  // namespace

Scene parse_scene(const std::string& text, const std::string& path) {
  Reader reader(path);
  const toml::table root = reader.parse(text);
  reader.check_top_level(root);
  Scene scene;
  scene.path = path;
  scene.text = text;
  if (const toml::node* n = root.get("run")) scene.settings = reader.run(reader.table(*n, "run"));
  if (const toml::node* n = root.get("camera")) scene.camera = reader.camera(reader.table(*n, "camera"));
  // Fixed order, independent of where the tables sit in the file: patches, then box faces.
  for (const toml::table* t : reader.tables(root, "patch")) scene.patches.push_back(reader.patch(*t));
  for (const toml::table* t : reader.tables(root, "box")) reader.box(*t, scene);
  for (const toml::table* t : reader.tables(root, "light")) scene.lights.push_back(reader.light(*t));
  for (const toml::table* t : reader.tables(root, "mesh")) reader.mesh(*t, scene);
  for (const toml::table* t : reader.tables(root, "sphere")) scene.spheres.push_back(reader.sphere(*t));
  if (scene.lights.empty())
    throw InputError(
        located(path, 1, 1, "the scene has no light; add a [[light]] with name, origin, edge_u, edge_v and power"));
  if (scene.patches.empty())
    throw InputError(located(path, 1, 1, "the scene has no surface to measure; add a [[patch]], a [[box]] or a [[mesh]]"));
  return scene;
}

Scene load_scene(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InputError(located(path, 0, 0, "cannot read the scene file: it is a directory"));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(located(path, 0, 0, std::string("cannot read the scene file: ") + std::strerror(errno)));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError(located(path, 0, 0, "cannot read the scene file: read error"));
  return parse_scene(text.str(), path);
}

}  // namespace hmcrad
