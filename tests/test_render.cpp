// Images: OpenEXR/PNG round trips, the display mapping, and a render of open-floor checked against
// Lambert's closed form at the pixel that looks at a floor leaf's centre.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "hmcrad/errors.hpp"
#include "hmcrad/evaluate.hpp"
#include "hmcrad/io/image.hpp"
#include "hmcrad/render.hpp"
#include "hmcrad/solution.hpp"
#include "program.hpp"

namespace hmcrad {
namespace {

namespace fs = std::filesystem;

using test_support::kBinary;
using test_support::kSource;
using test_support::shell;

class RenderTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("hmcrad_test_render_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string path(const std::string& name) { return (dir_ / name).string(); }
  static fs::path dir_;
};
fs::path RenderTest::dir_;

TEST_F(RenderTest, ExrReadsBackTheValuesWritten) {
  Image image(5, 3);
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 5; ++x) image.set(x, y, Rgb(x + 0.25 * y, 1e-7 * (x + 1), -3.5 + 1e6 * y));
  write_exr(path("known.exr"), image);
  EXPECT_FALSE(fs::exists(path("known.exr.tmp")));
  const Image back = read_exr(path("known.exr"));
  ASSERT_EQ(back.width, 5);
  ASSERT_EQ(back.height, 3);
  EXPECT_EQ(back.rgb, image.rgb);  // float channels, lossless compression: bit-exact
}

TEST_F(RenderTest, PngReadsBackTheBytesWritten) {
  Image8 image{4, 2, {}};
  for (int i = 0; i < 24; ++i) image.rgb.push_back(static_cast<std::uint8_t>(11 * i));
  write_png(path("known.png"), image);
  const Image8 back = read_png(path("known.png"));
  EXPECT_EQ(back.width, 4);
  EXPECT_EQ(back.height, 2);
  EXPECT_EQ(back.rgb, image.rgb);
}

TEST_F(RenderTest, ReadingAMissingImageNamesTheFile) {
  try {
    read_exr(path("missing.exr"));
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("missing.exr"), std::string::npos);
  }
}

TEST(DisplayMapping, AutoExposureShowsThe99thPercentileAt09) {
  std::vector<Rgb> values;
  for (int i = 1; i <= 1000; ++i) values.push_back(Rgb(i, i, i));  // luminance i
  const DisplayMapping m = DisplayMapping::automatic(values);
  // The 99th percentile of 1..1000 by nearest rank from below: index floor(0.99 * 999) = 989, value 990.
  EXPECT_DOUBLE_EQ(m.scale(), 0.9 / 990);
  EXPECT_DOUBLE_EQ(DisplayMapping::stops(2).scale(), 4.0);
  EXPECT_DOUBLE_EQ(DisplayMapping::automatic({}).scale(), 1.0);
}

TEST(DisplayMapping, SrgbEncoding) {
  const DisplayMapping m(1.0);
  EXPECT_EQ(m.encode(0.0), 0);
  EXPECT_EQ(m.encode(-1.0), 0);
  EXPECT_EQ(m.encode(std::nan("")), 0);
  EXPECT_EQ(m.encode(1.0), 255);
  EXPECT_EQ(m.encode(7.0), 255);  // clipped
  EXPECT_EQ(m.encode(0.5), 188);  // 1.055 * 0.5^(1/2.4) - 0.055 = 0.7354
  EXPECT_EQ(m.encode(0.001), 3);  // linear segment: 12.92 * 0.001 * 255 = 3.29
}

TEST(ToneCurve, AcesCompressesHighlightsInsteadOfClipping) {
  // Narkowicz's fit: 0 at 0, about 0.8 at 1, still below 1 at 5 (clipping is at 1.0 already).
  EXPECT_EQ(tone(ToneCurve::aces, 0.0), 0.0);
  EXPECT_NEAR(tone(ToneCurve::aces, 1.0), 2.54 / 3.16, 1e-12);
  EXPECT_LT(tone(ToneCurve::aces, 5.0), 1.0);
  EXPECT_GT(tone(ToneCurve::aces, 5.0), tone(ToneCurve::aces, 2.0));  // highlights keep their order
  EXPECT_EQ(tone(ToneCurve::clip, 5.0), 1.0);
  EXPECT_DOUBLE_EQ(tone(ToneCurve::reinhard, 3.0), 0.75);
  for (ToneCurve c : {ToneCurve::aces, ToneCurve::reinhard, ToneCurve::clip})
    for (double y : {0.05, 0.5, 0.9}) EXPECT_NEAR(tone(c, tone_inverse(c, y)), y, 1e-12) << tone_curve_name(c);
  EXPECT_EQ(parse_tone_curve("aces"), ToneCurve::aces);
  EXPECT_FALSE(parse_tone_curve("filmic"));
}

TEST(ToneCurve, AutoExposureTakesTheLogAverageToMiddleGrey) {
  std::vector<Rgb> values{Rgb(0, 0, 0)};  // black is left out of the average
  for (int i = 0; i < 500; ++i) values.push_back(Rgb(0.5, 0.5, 0.5)), values.push_back(Rgb(8, 8, 8));
  const DisplayMapping m = DisplayMapping::automatic(values, ToneCurve::aces);
  EXPECT_NEAR(m.scale(), 0.18 / 2.0, 1e-12);  // log-average of 0.5 and 8 is 2
  EXPECT_LT(m.display(8.0 * 10), 1.0);        // far above the key still short of white
  EXPECT_GT(m.encode(80.0), m.encode(8.0));
  std::vector<Rgb> ramp;
  for (int i = 1; i <= 1000; ++i) ramp.push_back(Rgb(i, i, i));
  EXPECT_EQ(DisplayMapping::automatic(ramp).scale(), 0.9 / 990);  // clip: as before
}

TEST(Camera, CentreRayLooksAtTheTarget) {
  Camera c;
  c.eye = {1, 2, 3};
  c.look_at = {1, 0, 0};
  const PinholeCamera cam(c, 65, 33);
  const Ray r = cam.generate_ray(32.5, 16.5);
  const Vec3 d = normalize(r.dir), want = normalize(c.look_at - c.eye);
  EXPECT_NEAR(length(d - want), 0, 1e-12);
  // Square pixels: one pixel step is the same angle in x and y.
  EXPECT_NEAR(length(r.ddir_dx), length(r.ddir_dy), 1e-15);
  c.up = want;
  EXPECT_THROW(PinholeCamera(c, 10, 10), InputError);
}

// open-floor (uniform 32 x 32 grid on the floor): the centre pixel of a narrow view onto the centre of
// floor leaf (16, 16), next to the floor's centre (which is a corner of four leaves), must show exactly the leaf's rho E / pi (all samples fall in the leaf), and that
// must agree with rho E_closed / pi, E_closed Lambert's form averaged over the leaf, within 4 standard
// errors. All the leaf's photons come straight from the light with equal weights, so its estimate is
// a count: relative standard error 1 / sqrt(hits).
TEST_F(RenderTest, OpenFloorCentrePixelMatchesTheClosedForm) {
  const std::string result = path("open-floor.h5");
  ASSERT_EQ(shell(kBinary + " run " + kSource + "/config/open-floor.toml --method uniform --grid-depth 5 --photons 1000000 -q --out " + result), 0);
  // Leaf (16, 16) of depth 5: s (along z) and t (along x) in [0.5, 0.53125], centre at x = z = 0.0625.
  const std::string exr = path("open-floor.exr");
  ASSERT_EQ(shell(kBinary + " render " + result + " --out " + exr +
                  " --width 65 --height 65 --fov 20 --eye 0.0625 1.2 2 --look-at 0.0625 0 0.0625 --spp 4 -q"),
            0);
  EXPECT_TRUE(fs::exists(path("open-floor.png")));
  const Image image = read_exr(exr);
  ASSERT_EQ(image.width, 65);
  const Rgb pixel = image.at(32, 32);

  const Solution solution = Solution::load(result);
  const Patch& floor = solution.scene().patches[0];
  const double s_centre = 16.5 / 32, t_centre = 16.5 / 32;
  const Rgb leaf_b = solution.radiosity(0, s_centre, t_centre, false);
  const Forest& forest = solution.forest();
  const NodeId leaf_id = forest.locate(0, s_centre, t_centre);
  const Node leaf = forest.node(leaf_id);
  const std::uint64_t leaf_hits = solution.state().statistics.hits[leaf_id];
  ASSERT_EQ(leaf.depth, 5);
  ASSERT_EQ(leaf.ix, 16u);
  ASSERT_EQ(leaf.iy, 16u);

  // Lambert's closed form averaged over the leaf (8 x 8 midpoints; it varies by < 0.5% across it).
  Rgb closed;
  const int m = 8;
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) {
      const double s = (16 + (i + 0.5) / m) / 32, t = (16 + (j + 0.5) / m) / 32;
      closed += closed_form_irradiance(solution.scene().lights[0], floor.shape.point(s, t), floor.shape.normal());
    }
  closed = closed / double(m * m);
  const double rel_se = 1 / std::sqrt(double(leaf_hits));
  for (int c = 0; c < kChannels; ++c) {
    const double want_exact = leaf_b[c] / kPi;
    const double want_closed = floor.reflectance[c] * closed[c] / kPi;
    EXPECT_NEAR(pixel[c], want_exact, 1e-6 * want_exact) << "channel " << c;
    EXPECT_NEAR(pixel[c], want_closed, 4 * rel_se * want_closed) << "channel " << c;
    if (c == 0)
      std::printf("open-floor centre pixel: render %.6f W/(m^2 sr), closed form %.6f, ratio %.4f, leaf hits %llu, "
                  "relative standard error %.4f (tolerance 4 se = %.4f)\n",
                  pixel[c], want_closed, pixel[c] / want_closed, static_cast<unsigned long long>(leaf_hits), rel_se,
                  4 * rel_se);
  }

  // --show-mesh: a pixel centred on a leaf corner lies on the drawn edges and comes out darker.
  const std::string plain = path("corner.exr"), mesh = path("corner-mesh.exr");
  const std::string corner_view = " --width 65 --height 65 --fov 20 --eye 0 1.2 2 --look-at 0 0 0 -q";
  ASSERT_EQ(shell(kBinary + " render " + result + " --out " + plain + corner_view), 0);
  ASSERT_EQ(shell(kBinary + " render " + result + " --out " + mesh + corner_view + " --show-mesh"), 0);
  const Image with = read_exr(mesh), without = read_exr(plain);
  EXPECT_LT(with.at(32, 32)[0], 0.5 * without.at(32, 32)[0]);
  // Elsewhere edges only ever darken, and leaves about 10 x 5 pixels big leave most pixels untouched.
  int darkened = 0, lit = 0;
  for (std::size_t i = 0; i < with.rgb.size(); ++i) {
    ASSERT_LE(with.rgb[i], without.rgb[i] * (1 + 1e-6f));
    lit += without.rgb[i] > 0;
    darkened += with.rgb[i] < 0.999f * without.rgb[i];
  }
  EXPECT_GT(darkened, lit / 10);
  EXPECT_LT(darkened, lit / 2);
}

TEST_F(RenderTest, AnExistingImageIsKeptWithoutForce) {
  const std::string result = path("small.h5");
  ASSERT_EQ(shell(kBinary + " run " + kSource + "/config/open-floor.toml --photons 20000 -q --out " + result), 0);
  const std::string exr = path("keep.exr");
  const std::string cmd = kBinary + " render " + result + " --out " + exr + " --width 16 --height 16 -q";
  ASSERT_EQ(shell(cmd), 0);
  const auto before = fs::last_write_time(exr);
  EXPECT_EQ(shell(cmd + " 2>/dev/null"), 2);
  EXPECT_EQ(fs::last_write_time(exr), before);
  EXPECT_EQ(shell(cmd + " --force"), 0);
  EXPECT_EQ(shell(kBinary + " render " + result + " --out " + path("wrong.png") + " -q 2>/dev/null"), 2);
}

// scene1 through its own camera: every pixel finite and non-negative, and the glass sphere (lower
// right of the view) shows the room through it rather than black.
TEST_F(RenderTest, Scene1RendersThroughTheGlass) {
  const std::string result = path("scene1.h5");
  ASSERT_EQ(shell(kBinary + " run " + kSource + "/config/scene1.toml --photons 100000 -q --out " + result), 0);
  const Solution solution = Solution::load(result);
  RenderOptions options;
  options.width = 80;
  options.height = 64;
  options.interpolate = true;
  options.threads = 2;
  const Image image = render(solution, *solution.scene().camera, options);
  for (float v : image.rgb) {
    ASSERT_TRUE(std::isfinite(v));
    ASSERT_GE(v, 0.0f);
  }
  // The sphere's centre (3.4, 1.3, 3.2) projects to about pixel (68, 44) of 80 x 64.
  EXPECT_GT(luminance(image.at(68, 44)), 0.05 * luminance(image.at(40, 32)));
  // Threads do not change the image.
  options.threads = 1;
  EXPECT_EQ(render(solution, *solution.scene().camera, options).rgb, image.rgb);
}

}  // namespace
}  // namespace hmcrad
