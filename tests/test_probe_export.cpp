// probe and export through the command line: leaf values read back at leaf centres, CSV errors with
// line numbers, and the PLY mesh parsed back and checked against probe at its vertices.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <optional>
#include <string>
#include <vector>

#include "hmcrad/io/checksum.hpp"
#include "hmcrad/io/h5.hpp"
#include "hmcrad/io/ply.hpp"
#include "hmcrad/probe.hpp"
#include "hmcrad/solution.hpp"
#include "program.hpp"

namespace hmcrad {
namespace {

namespace fs = std::filesystem;

using test_support::kBinary;
using test_support::kSource;
using test_support::shell;

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

struct ProbeRow {
  Vec3 point;
  std::string patch;
  Rgb e, b;
};

// Parses probe's output, checking its header.
std::vector<ProbeRow> parse_probe(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "x,y,z,patch,E_r,E_g,E_b,B_r,B_g,B_b");
  std::vector<ProbeRow> rows;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string field; std::getline(ss, field, ',');) f.push_back(field);
    EXPECT_EQ(f.size(), 10u) << line;
    if (f.size() != 10) continue;
    ProbeRow r;
    r.point = {std::stod(f[0]), std::stod(f[1]), std::stod(f[2])};
    r.patch = f[3];
    for (int c = 0; c < 3; ++c) {
      r.e[c] = std::stod(f[4 + c]);
      r.b[c] = std::stod(f[7 + c]);
    }
    rows.push_back(r);
  }
  return rows;
}

class ProbeExportTest : public ::testing::Test {
 protected:
  // The runs every test reads. A failure here must fail each test (gtest would report a failed
  // SetUpTestSuite as skipped tests), so it is recorded and asserted in SetUp.
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("hmcrad_test_probe_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    setup_failure_.clear();
    for (const char* scene : {"open-floor", "scene1"}) {
      const std::string cmd = kBinary + " run " + kSource + "/config/" + scene + ".toml --photons 100000 -q --out " +
                              path(std::string(scene) + ".h5");
      if (shell(cmd) != 0) setup_failure_ += cmd + " failed; ";
    }
  }
  void SetUp() override { ASSERT_EQ(setup_failure_, ""); }
  static inline std::string setup_failure_;
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string path(const std::string& name) { return (dir_ / name).string(); }

  // Runs probe on `csv_text`; returns the exit code, stdout and stderr.
  static int probe(const std::string& result, const std::string& csv_text, const std::string& flags,
                   std::string& out, std::string& err) {
    const std::string csv = path("points.csv");
    std::ofstream(csv) << csv_text;
    const int rc = shell(kBinary + " probe " + path(result) + " --points " + csv + " " + flags + " >" +
                         path("out.txt") + " 2>" + path("err.txt"));
    out = slurp(path("out.txt"));
    err = slurp(path("err.txt"));
    return rc;
  }
  static fs::path dir_;
};
fs::path ProbeExportTest::dir_;

// Every leaf of the result, read from the file's /leaves group (not through Solution).
struct StoredLeaves {
  std::vector<std::int32_t> patch;
  std::vector<double> bounds, irradiance, radiosity;  // 4 and 3 columns
};

StoredLeaves stored_leaves(const std::string& file) {
  const h5::Group g = h5::open_file(file).open_group("leaves");
  return {g.read<std::int32_t>("patch"), g.read<double>("bounds"), g.read<double>("irradiance"),
          g.read<double>("radiosity")};
}

void expect_leaf_values_at_centres(const std::string& name, const std::string& result, const std::string& probe_out) {
  const Solution solution = Solution::load(result);
  const StoredLeaves leaves = stored_leaves(result);
  const std::vector<ProbeRow> rows = parse_probe(probe_out);
  ASSERT_EQ(rows.size(), leaves.patch.size()) << name;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].patch, solution.scene().patches[leaves.patch[i]].name) << name << " leaf " << i;
    for (int c = 0; c < 3; ++c) {
      EXPECT_EQ(rows[i].e[c], leaves.irradiance[3 * i + c]) << name << " leaf " << i;
      EXPECT_EQ(rows[i].b[c], leaves.radiosity[3 * i + c]) << name << " leaf " << i;
    }
  }
}

// The centres of all leaves, in world coordinates, as CSV with the columns shuffled among others.
std::string leaf_centre_csv(const std::string& result) {
  const Solution solution = Solution::load(result);
  const StoredLeaves leaves = stored_leaves(result);
  std::string csv = "id,z,label,x,y\n";
  char buf[200];
  for (std::size_t i = 0; i < leaves.patch.size(); ++i) {
    const double* b = &leaves.bounds[4 * i];
    const Vec3 p = solution.scene().patches[leaves.patch[i]].shape.point(0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]));
    std::snprintf(buf, sizeof buf, "%zu, %.17g ,leaf,%.17g,%.17g\n", i, p.z, p.x, p.y);
    csv += buf;
  }
  return csv;
}

// With the leaves' own estimator, probe at leaf centres gives the file's leaf values exactly; the
// default (multi-level) estimator pools ancestors, so it gives other values (the check could fail).
TEST_F(ProbeExportTest, LeafCentresReturnTheLeafValues) {
  for (const char* scene : {"open-floor", "scene1"}) {
    const std::string result = std::string(scene) + ".h5";
    std::string out, err, pooled;
    ASSERT_EQ(probe(result, leaf_centre_csv(path(result)), "--estimator leaves", out, err), 0) << err;
    expect_leaf_values_at_centres(scene, path(result), out);
    ASSERT_EQ(probe(result, leaf_centre_csv(path(result)), "", pooled, err), 0) << err;
    EXPECT_NE(out, pooled) << scene;
  }
}

TEST_F(ProbeExportTest, ABadLineIsReportedWithItsNumber) {
  std::string out, err;
  EXPECT_EQ(probe("scene1.h5", "x,y,z\n1,0,1\n\n2,zz,3\n", "", out, err), 2);
  EXPECT_EQ(out, "");
  EXPECT_NE(err.find("points.csv:4:"), std::string::npos) << err;  // blank line 3 still counts
  EXPECT_NE(err.find("'zz'"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;

  EXPECT_EQ(probe("scene1.h5", "x,y,z\n1,0,1\n2,0\n", "", out, err), 2);
  EXPECT_NE(err.find("points.csv:3:"), std::string::npos) << err;
  EXPECT_EQ(probe("scene1.h5", "x,y,z\n1.5e,0,1\n", "", out, err), 2);
  EXPECT_NE(err.find("points.csv:2:"), std::string::npos) << err;
  EXPECT_EQ(probe("scene1.h5", "x,why,z\n1,0,1\n", "", out, err), 2);
  EXPECT_NE(err.find("points.csv:1:"), std::string::npos) << err;
  EXPECT_NE(err.find("'y'"), std::string::npos) << err;
  EXPECT_EQ(out, "");
}

TEST_F(ProbeExportTest, APointOnNoPatchIsAnErrorNamingItsLine) {
  std::string out, err;
  // Line 3 floats in the middle of the room; line 4 is 1 mm above the floor.
  EXPECT_EQ(probe("scene1.h5", "x,y,z\n2.5,0,2.5\n2.5,2,2.5\n", "", out, err), 2);
  EXPECT_EQ(out, "");
  EXPECT_NE(err.find("points.csv:3:"), std::string::npos) << err;
  EXPECT_NE(err.find("no patch"), std::string::npos) << err;
  EXPECT_EQ(probe("scene1.h5", "x,y,z\n2.5,0.001,2.5\n", "--interpolate", out, err), 2);
  EXPECT_NE(err.find("points.csv:2:"), std::string::npos) << err;
  // Within the 0.1 mm tolerance it is on the floor; off the floor's edge by 1 cm it is not.
  EXPECT_EQ(probe("scene1.h5", "x,y,z\n2.5,0.00005,2.5\n", "", out, err), 0) << err;
  EXPECT_EQ(parse_probe(out).at(0).patch, "floor");
  EXPECT_EQ(probe("open-floor.h5", "x,y,z\n2.01,0,0\n", "", out, err), 2);
  EXPECT_NE(err.find("points.csv:2:"), std::string::npos) << err;
}

TEST(FindPatch, PrefersTheNearestPlaneThenTheFront) {
  Scene scene;
  scene.patches.push_back({"up", {{0, 0, 0}, {0, 0, 1}, {1, 0, 0}}, {0.5, 0.5, 0.5}});    // y = 0 facing +y
  scene.patches.push_back({"down", {{0, 0, 0}, {1, 0, 0}, {0, 0, 1}}, {0.5, 0.5, 0.5}});  // y = 0 facing -y
  scene.patches.push_back({"high", {{0, 5e-5, 0}, {0, 0, 1}, {1, 0, 0}}, {0.5, 0.5, 0.5}});
  auto name = [&](const Vec3& p) { return scene.patches[find_patch(scene, p)->patch].name; };
  EXPECT_EQ(name({0.5, 0, 0.5}), "up");        // on both y = 0 planes: the one whose front it is on
  EXPECT_EQ(name({0.5, -1e-6, 0.5}), "down");  // just below: the front of "down"
  EXPECT_EQ(name({0.5, 6e-5, 0.5}), "high");   // nearest plane
  const std::optional<PatchPoint> p = find_patch(scene, {0.25, 0, 0.75});
  ASSERT_TRUE(p);
  EXPECT_DOUBLE_EQ(p->s, 0.75);  // s runs along edge_u = z
  EXPECT_DOUBLE_EQ(p->t, 0.25);
  EXPECT_FALSE(find_patch(scene, {1.001, 0, 0.5}));
}

// Interpolated export: shared vertices, one per triangulation vertex; their values are what the
// interpolated probe gives at their positions.
TEST_F(ProbeExportTest, InterpolatedPlyMatchesProbeAtItsVertices) {
  const std::string result = path("scene1.h5");
  const std::string ply = path("scene1.ply"), ascii = path("scene1-ascii.ply");
  ASSERT_EQ(shell(kBinary + " export " + result + " --ply " + ply + " --interpolate -q"), 0);
  ASSERT_EQ(shell(kBinary + " export " + result + " --ply " + ascii + " --interpolate --ascii -q"), 0);
  EXPECT_EQ(slurp(ply).rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  EXPECT_EQ(slurp(ascii).rfind("ply\nformat ascii 1.0\n", 0), 0u);
  const SurfaceMesh mesh = read_ply(ply), text = read_ply(ascii);
  // Both formats carry the same floats.
  EXPECT_EQ(mesh.positions, text.positions);
  EXPECT_EQ(mesh.radiosity, text.radiosity);
  EXPECT_EQ(mesh.colour, text.colour);
  EXPECT_EQ(mesh.faces, text.faces);

  const Solution solution = Solution::load(result);
  std::size_t vertices = 0, triangles = 0;
  for (int p = 0; p < int(solution.scene().patches.size()); ++p) {
    vertices += solution.triangulation(p).vertices().size();
    triangles += solution.triangulation(p).triangles().size();
  }
  EXPECT_EQ(mesh.positions.size(), vertices);
  EXPECT_EQ(mesh.faces.size(), triangles);

  // Probe every leaf-centre vertex. Boundary vertices are left out: they lie on two patches' edges,
  // and a patch's boundary corner may lie inside another patch (the occluder's bottom edge on the
  // floor), where probe rightly answers for the other patch. Inside a leaf whose own fit departs from
  // the interpolation, the interpolated probe adds the edge rule, which the vertices cannot carry
  // (docs/criteria.md, "Edges inside the display"): there probe must give the solution's edge-ruled
  // value instead (`edged`).
  std::string csv = "x,y,z\n";
  std::vector<std::size_t> probed;
  std::vector<std::optional<Rgb>> edged;
  char buf[128];
  std::size_t base = 0;
  for (int p = 0; p < int(solution.scene().patches.size()); ++p) {
    const std::vector<TriVertex>& tv = solution.triangulation(p).vertices();
    for (std::size_t i = 0; i < tv.size(); ++i) {
      if (tv[i].kind != VertexKind::leaf_centre) continue;
      const Vec3& x = mesh.positions[base + i];
      const std::optional<PatchPoint> where = find_patch(solution.scene(), x);
      ASSERT_TRUE(where && where->patch == p) << "vertex " << base + i << " is not on patch " << p;
      std::snprintf(buf, sizeof buf, "%.9g,%.9g,%.9g\n", x.x, x.y, x.z);
      csv += buf;
      probed.push_back(base + i);
      const Rgb shown = solution.radiosity(p, where->s, where->t, true);
      const Rgb plain = solution.scene().patches[p].reflectance *
                        solution.triangulation(p).interpolate(where->s, where->t);
      bool moved = false;
      for (int c = 0; c < 3; ++c) moved |= std::abs(shown.c[c] - plain.c[c]) > 1e-9 * std::abs(plain.c[c]) + 1e-12;
      edged.push_back(moved ? std::optional<Rgb>(shown) : std::nullopt);
    }
    base += tv.size();
  }
  ASSERT_GT(probed.size(), vertices / 2);
  std::string out, err;
  ASSERT_EQ(probe("scene1.h5", csv, "--interpolate", out, err), 0) << err;
  const std::vector<ProbeRow> rows = parse_probe(out);
  ASSERT_EQ(rows.size(), probed.size());
  // The PLY holds floats: positions off by up to half a float ulp (~2e-7 m at 5 m), values rounded
  // to 2^-24 relative; against leaves a few cm wide that moves the interpolated value by < 1e-4.
  std::size_t plain = 0;
  for (std::size_t k = 0; k < rows.size(); ++k) {
    plain += !edged[k];
    for (int c = 0; c < 3; ++c) {
      const double want = edged[k] ? edged[k]->c[c] : double(mesh.radiosity[probed[k]][c]);
      EXPECT_NEAR(rows[k].b[c], want, 1e-4 * std::abs(want) + 1e-9) << "vertex " << probed[k];
    }
  }
  // The edge rule acts near sharp edges only: most leaf centres are compared against the PLY itself.
  EXPECT_GT(plain, 9 * probed.size() / 10);
}

// Constant export: each leaf its own two triangles and four vertices with the leaf's value; the
// quad's centre is the leaf's centre, where the constant probe gives that value.
TEST_F(ProbeExportTest, ConstantPlyHasOneQuadPerLeaf) {
  const std::string result = path("scene1.h5");
  const std::string ply = path("scene1-constant.ply");
  ASSERT_EQ(shell(kBinary + " export " + result + " --ply " + ply + " -q"), 0);
  EXPECT_EQ(shell(kBinary + " export " + result + " --ply " + ply + " -q 2>/dev/null"), 2) << "kept without --force";
  const SurfaceMesh mesh = read_ply(ply);
  const StoredLeaves leaves = stored_leaves(result);
  ASSERT_EQ(mesh.positions.size(), 4 * leaves.patch.size());
  ASSERT_EQ(mesh.faces.size(), 2 * leaves.patch.size());
  std::string csv = "x,y,z\n";
  char buf[128];
  for (std::size_t q = 0; q < leaves.patch.size(); ++q) {
    EXPECT_EQ(mesh.faces[2 * q][0], 4 * q);
    Vec3 c;
    for (int k = 0; k < 4; ++k) {
      c += mesh.positions[4 * q + k] * 0.25;
      EXPECT_EQ(mesh.radiosity[4 * q + k], mesh.radiosity[4 * q]);
    }
    std::snprintf(buf, sizeof buf, "%.9g,%.9g,%.9g\n", c.x, c.y, c.z);
    csv += buf;
  }
  std::string out, err;
  ASSERT_EQ(probe("scene1.h5", csv, "", out, err), 0) << err;
  const std::vector<ProbeRow> rows = parse_probe(out);
  ASSERT_EQ(rows.size(), leaves.patch.size());
  for (std::size_t q = 0; q < rows.size(); ++q)
    for (int c = 0; c < 3; ++c)
      EXPECT_FLOAT_EQ(static_cast<float>(rows[q].b[c]), static_cast<float>(mesh.radiosity[4 * q][c])) << "quad " << q;
}


// The display solution is built on several threads at the end of a run (the job's idle cores): the
// same bits on any number, in memory and in the results file's /mesh.
TEST_F(ProbeExportTest, TheDisplaySolutionDoesNotDependOnTheThreadCount) {
  const RunFile file = read_run_file(path("scene1.h5"));
  ASSERT_GT(file.state.forest.size(), 1024u) << "several blocks of level fits";
  const Solution one(file, Estimator::levels, 1);
  for (int threads : {2, 5}) {
    const Solution many(file, Estimator::levels, threads);
    ASSERT_EQ(many.node_irradiance().size(), one.node_irradiance().size());
    for (std::size_t i = 0; i < one.node_irradiance().size(); ++i)
      for (int c = 0; c < 3; ++c)
        ASSERT_EQ(many.node_irradiance()[i][c], one.node_irradiance()[i][c]) << threads << " threads, node " << i;
    for (int p = 0; p < int(file.scene.patches.size()); ++p) {
      const auto &a = one.triangulation(p).vertices(), &b = many.triangulation(p).vertices();
      ASSERT_EQ(a.size(), b.size()) << threads << " threads, patch " << p;
      for (std::size_t v = 0; v < a.size(); ++v)
        for (int c = 0; c < 3; ++c)
          ASSERT_EQ(a[v].value[c], b[v].value[c]) << threads << " threads, patch " << p << " vertex " << v;
    }
  }
  std::vector<std::vector<double>> mesh;  // /mesh's irradiance, then its vertices
  for (int threads : {1, 2}) {
    const std::string out = path("scene1-threads" + std::to_string(threads) + ".h5");
    write_run_file(out, false, file.scene, file.meta, file.state, threads);
    const h5::Group g = h5::open_file(out).open_group("mesh");
    mesh.push_back(g.read<double>("irradiance"));
    const std::vector<double> vertices = g.read<double>("vertices");
    mesh.back().insert(mesh.back().end(), vertices.begin(), vertices.end());
  }
  ASSERT_FALSE(mesh[0].empty());
  EXPECT_EQ(mesh[0], mesh[1]);
}

// Dataset `name` of `group` read as T, as bytes (NaN corners compare equal to themselves).
template <class T> std::vector<unsigned char> dataset_bytes(const h5::Group& group, const std::string& name) {
  const std::vector<T> values = group.read<T>(name);
  const auto* p = reinterpret_cast<const unsigned char*>(values.data());
  return std::vector<unsigned char>(p, p + values.size() * sizeof(T));
}

// The results file's columns are built on the job's threads too (/forest's and /leaves' rows, /mesh's
// patches, in blocks of 256 rows or 4 patches): every dataset of those groups is the same bytes on 1
// and 3 threads.
TEST_F(ProbeExportTest, TheResultsColumnsDoNotDependOnTheThreadCount) {
  const RunFile file = read_run_file(path("scene1.h5"));
  ASSERT_GT(file.state.forest.size(), 3 * 256u) << "several blocks of node rows";
  ASSERT_GT(file.state.forest.current_count(), 2 * 256u) << "several blocks of leaf rows";
  ASSERT_GT(file.scene.patches.size(), 2 * 4u) << "several blocks of patches";
  using Bytes = std::vector<unsigned char>;
  std::vector<std::vector<Bytes>> columns;
  for (int threads : {1, 3}) {
    const std::string out = path("scene1-columns" + std::to_string(threads) + ".h5");
    write_run_file(out, false, file.scene, file.meta, file.state, threads);
    verify_checksum(out);
    const h5::Group f = h5::open_file(out);
    const h5::Group forest = f.open_group("forest"), leaves = f.open_group("leaves"), mesh = f.open_group("mesh");
    std::vector<Bytes> c;
    for (const char* n : {"parent", "first_child", "patch"}) c.push_back(dataset_bytes<std::int32_t>(forest, n));
    for (const char* n : {"depth", "role", "cell"}) c.push_back(dataset_bytes<std::uint8_t>(forest, n));
    for (const char* n : {"ix", "iy", "next_stage"}) c.push_back(dataset_bytes<std::uint32_t>(forest, n));
    for (const char* n : {"start_photon", "hits", "preview_base"}) c.push_back(dataset_bytes<std::uint64_t>(forest, n));
    for (const char* n : {"weight", "weight_sq", "moment1", "moment2"}) c.push_back(dataset_bytes<double>(forest, n));
    for (const char* n : {"node", "patch"}) c.push_back(dataset_bytes<std::int32_t>(leaves, n));
    for (const char* n : {"depth", "cell"}) c.push_back(dataset_bytes<std::uint8_t>(leaves, n));
    c.push_back(dataset_bytes<std::uint64_t>(leaves, "hits"));
    for (const char* n : {"bounds", "corners", "weight", "irradiance", "irradiance_stderr", "radiosity", "radiosity_stderr"})
      c.push_back(dataset_bytes<double>(leaves, n));
    for (const char* n : {"vertices", "irradiance", "radiosity"}) c.push_back(dataset_bytes<double>(mesh, n));
    c.push_back(dataset_bytes<std::uint32_t>(mesh, "triangles"));
    for (const char* n : {"patch", "leaf"}) c.push_back(dataset_bytes<std::int32_t>(mesh, n));
    columns.push_back(std::move(c));
  }
  ASSERT_EQ(columns[0].size(), columns[1].size());
  for (std::size_t k = 0; k < columns[0].size(); ++k) {
    EXPECT_FALSE(columns[0][k].empty()) << "dataset " << k;
    EXPECT_EQ(columns[0][k], columns[1][k]) << "dataset " << k << " differs between 1 and 3 threads";
  }
}

}  // namespace
}  // namespace hmcrad
