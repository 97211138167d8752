#pragma once
// Film output: a linear RGB image (what the renderer measures, radiance in W/(m^2 sr)), written as an
// OpenEXR file of 32-bit float R, G, B channels, and its display preview: an exposure scale, a tone
// curve and the sRGB transfer curve, written as an 8-bit PNG. Writers go through a temporary name and rename, so an
// interrupted write never leaves a half file under the final name.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hmcrad/vec3.hpp"

namespace hmcrad {

// Linear RGB, row-major, row 0 at the top (as EXR and PNG store them).
struct Image {
  int width = 0, height = 0;
  std::vector<float> rgb;  // 3 * width * height

  Image() = default;
  Image(int w, int h) : width(w), height(h), rgb(std::size_t(3) * w * h, 0.0f) {}
  std::size_t offset(int x, int y) const { return 3 * (std::size_t(y) * width + x); }
  Rgb at(int x, int y) const {
    const std::size_t i = offset(x, y);
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
  }
  void set(int x, int y, const Rgb& v) {
    const std::size_t i = offset(x, y);
    for (int c = 0; c < kChannels; ++c) rgb[i + c] = static_cast<float>(v[c]);
  }
};

// 8-bit sRGB-encoded RGB, row-major, row 0 at the top.
struct Image8 {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // 3 * width * height
};

// Rec. 709 / sRGB-primaries luminance of linear RGB.
inline double luminance(const Rgb& v) { return 0.2126 * v[0] + 0.7152 * v[1] + 0.0722 * v[2]; }

// How exposed linear values become display values in [0, 1], per channel. `aces` is Narkowicz's fit of
// the ACES filmic curve, x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14): a toe, a nearly linear middle and
// a shoulder that compresses highlights (the lit floor, a caustic) instead of clipping them. `reinhard`
// is x / (1 + x). `clip` is min(x, 1), the curve of a plain exposure.
enum class ToneCurve { aces, reinhard, clip };
inline constexpr const char* kToneCurveNames = "aces, reinhard, clip";
std::optional<ToneCurve> parse_tone_curve(const std::string& name);
const char* tone_curve_name(ToneCurve curve);
double tone(ToneCurve curve, double exposed);    // [0, inf) -> [0, 1]
double tone_inverse(ToneCurve curve, double y);  // the exposed value that `tone` maps to y in [0, 1)

// Linear value -> display code value: scale (exposure), tone curve, sRGB transfer curve, 8 bits.
class DisplayMapping {
 public:
  explicit DisplayMapping(double scale, ToneCurve curve = ToneCurve::clip) : scale_(scale), curve_(curve) {}
  // Auto exposure. With a tone curve: the log-average luminance of the lit `values` exposed to 0.18
  // (middle grey; the curve's shoulder compresses the highlights). With `clip`: the 99th percentile
  // luminance shown at 0.9, so a few highlights (a light, a caustic) clip. 1 when everything is black.
  static DisplayMapping automatic(const std::vector<Rgb>& values, ToneCurve curve = ToneCurve::clip);
  // Exposure in photographic stops: scale 2^stops (stops = 0 shows linear 1.0 as white under `clip`).
  static DisplayMapping stops(double stops, ToneCurve curve = ToneCurve::clip);
  // `stops` if given, else automatic(values).
  static DisplayMapping choose(const std::optional<double>& stops, const std::vector<Rgb>& values,
                               ToneCurve curve = ToneCurve::clip);

  double scale() const { return scale_; }
  ToneCurve curve() const { return curve_; }
  double display(double linear) const;       // one channel, in [0, 1] before the sRGB encoding
  std::uint8_t encode(double linear) const;  // one channel
  std::array<std::uint8_t, 3> encode(const Rgb& linear) const {
    return {encode(linear[0]), encode(linear[1]), encode(linear[2])};
  }

 private:
  double scale_ = 1;
  ToneCurve curve_ = ToneCurve::clip;
};

double srgb_transfer(double linear);  // IEC 61966-2-1 encoding of a value in [0, 1]

Image8 to_display(const Image& image, const DisplayMapping& mapping);
std::vector<Rgb> pixels(const Image& image);  // every pixel, for automatic exposure

// Throw std::runtime_error naming the file on failure; nothing is left under `path` then.
void write_exr(const std::string& path, const Image& image);
Image read_exr(const std::string& path);  // R, G, B channels (missing ones read as 0)
void write_png(const std::string& path, const Image8& image);
Image8 read_png(const std::string& path);  // converted to 8-bit RGB

}  // namespace hmcrad
