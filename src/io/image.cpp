#include "hmcrad/io/image.hpp"

#include <png.h>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <system_error>

namespace hmcrad {

// ---- display mapping ------------------------------------------------------------------------------

std::optional<ToneCurve> parse_tone_curve(const std::string& name) {
  for (ToneCurve c : {ToneCurve::aces, ToneCurve::reinhard, ToneCurve::clip})
    if (name == tone_curve_name(c)) return c;
  return std::nullopt;
}

const char* tone_curve_name(ToneCurve curve) {
  switch (curve) {
    case ToneCurve::aces: return "aces";
    case ToneCurve::reinhard: return "reinhard";
    default: return "clip";
  }
}

double tone(ToneCurve curve, double x) {
  if (!(x > 0)) return 0;  // also NaN
  switch (curve) {
    case ToneCurve::aces: return std::min(1.0, x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14));
    case ToneCurve::reinhard: return x / (1 + x);
    default: return std::min(x, 1.0);
  }
}

double tone_inverse(ToneCurve curve, double y) {
  if (curve == ToneCurve::clip) return y;
  if (curve == ToneCurve::reinhard) return y / (1 - y);
  // ACES: y (x (2.43 x + 0.59) + 0.14) = x (2.51 x + 0.03), a quadratic in x; its positive root.
  const double a = 2.43 * y - 2.51, b = 0.59 * y - 0.03, c = 0.14 * y;
  return (-b - std::sqrt(b * b - 4 * a * c)) / (2 * a);
}

DisplayMapping DisplayMapping::automatic(const std::vector<Rgb>& values, ToneCurve curve) {
  std::vector<double> lum;
  lum.reserve(values.size());
  for (const Rgb& v : values) {
    const double l = luminance(v);
    if (std::isfinite(l)) lum.push_back(std::max(0.0, l));
  }
  if (lum.empty()) return DisplayMapping(1, curve);
  if (curve != ToneCurve::clip) {
    // The photographic key (Reinhard et al. 2002): the log-average luminance of what is lit exposed
    // to middle grey, 0.18; the tone curve's shoulder then holds the highlights.
    double sum = 0;
    std::size_t n = 0;
    for (double l : lum)
      if (l > 0) sum += std::log(l), ++n;
    return DisplayMapping(n ? 0.18 / std::exp(sum / double(n)) : 1.0, curve);
  }
  auto p99 = lum.begin() + static_cast<std::ptrdiff_t>(0.99 * double(lum.size() - 1));
  std::nth_element(lum.begin(), p99, lum.end());
  double reference = *p99;
  // A mostly black picture (a few lit pixels): expose for the brightest instead.
  if (!(reference > 0)) reference = *std::max_element(lum.begin(), lum.end());
  return DisplayMapping(reference > 0 ? 0.9 / reference : 1.0, curve);
}

DisplayMapping DisplayMapping::stops(double stops, ToneCurve curve) { return DisplayMapping(std::exp2(stops), curve); }

DisplayMapping DisplayMapping::choose(const std::optional<double>& stops, const std::vector<Rgb>& values,
                                      ToneCurve curve) {
  return stops ? DisplayMapping::stops(*stops, curve) : automatic(values, curve);
}

double srgb_transfer(double linear) {
  return linear <= 0.0031308 ? 12.92 * linear : 1.055 * std::pow(linear, 1.0 / 2.4) - 0.055;
}

double DisplayMapping::display(double linear) const { return tone(curve_, linear * scale_); }

std::uint8_t DisplayMapping::encode(double linear) const {
  return static_cast<std::uint8_t>(std::lround(255.0 * srgb_transfer(display(linear))));
}

Image8 to_display(const Image& image, const DisplayMapping& mapping) {
  Image8 out{image.width, image.height, std::vector<std::uint8_t>(image.rgb.size())};
  for (std::size_t i = 0; i < image.rgb.size(); ++i) out.rgb[i] = mapping.encode(image.rgb[i]);
  return out;
}

std::vector<Rgb> pixels(const Image& image) {
  std::vector<Rgb> out;
  out.reserve(std::size_t(image.width) * image.height);
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) out.push_back(image.at(x, y));
  return out;
}

// ---- files ----------------------------------------------------------------------------------------

namespace {

std::string temp_name(const std::string& path) { return path + ".tmp"; }

// Move the finished temporary file into place; on failure remove it so nothing half-done remains.
void commit(const std::string& tmp, const std::string& path) {
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error(path + ": cannot move the finished file into place");
  }
}

void discard(const std::string& tmp) {
  std::error_code ec;
  std::filesystem::remove(tmp, ec);
}

void check_size(const std::string& path, int width, int height, std::size_t values) {
  if (width <= 0 || height <= 0 || values != std::size_t(3) * width * height)
    throw std::runtime_error(path + ": image has no pixels or a wrong buffer size");
}

constexpr const char* kChannelNames[3] = {"R", "G", "B"};

}  // namespace

void write_exr(const std::string& path, const Image& image) {
  check_size(path, image.width, image.height, image.rgb.size());
  const std::string tmp = temp_name(path);
  try {
    Imf::Header header(image.width, image.height);
    for (const char* name : kChannelNames) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    header.compression() = Imf::ZIP_COMPRESSION;  // lossless; floats of smooth images compress well
    Imf::FrameBuffer frame;
    const std::size_t xs = 3 * sizeof(float), ys = xs * image.width;
    // OpenEXR's Slice takes a mutable pointer but only reads through it when writing.
    char* base = reinterpret_cast<char*>(const_cast<float*>(image.rgb.data()));
    for (int c = 0; c < 3; ++c) frame.insert(kChannelNames[c], Imf::Slice(Imf::FLOAT, base + c * sizeof(float), xs, ys));
    {
      Imf::OutputFile file(tmp.c_str(), header);
      file.setFrameBuffer(frame);
      file.writePixels(image.height);
    }  // closed (flushed) before the rename
  } catch (const std::exception& e) {
    discard(tmp);
    throw std::runtime_error(path + ": cannot write OpenEXR image: " + e.what());
  }
  commit(tmp, path);
}

Image read_exr(const std::string& path) {
  try {
    Imf::InputFile file(path.c_str());
    const Imath::Box2i dw = file.header().dataWindow();
    Image image(dw.max.x - dw.min.x + 1, dw.max.y - dw.min.y + 1);
    const std::size_t xs = 3 * sizeof(float), ys = xs * image.width;
    // The frame buffer is addressed in data-window coordinates, which need not start at (0, 0).
    char* base = reinterpret_cast<char*>(image.rgb.data()) -
                 std::ptrdiff_t(dw.min.x) * std::ptrdiff_t(xs) - std::ptrdiff_t(dw.min.y) * std::ptrdiff_t(ys);
    Imf::FrameBuffer frame;
    for (int c = 0; c < 3; ++c)
      frame.insert(kChannelNames[c], Imf::Slice(Imf::FLOAT, base + c * sizeof(float), xs, ys, 1, 1, 0.0));
    file.setFrameBuffer(frame);
    file.readPixels(dw.min.y, dw.max.y);
    return image;
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": cannot read OpenEXR image: " + e.what());
  }
}

// libpng's simplified API: no setjmp/longjmp across C++ frames, errors come back as a message.
void write_png(const std::string& path, const Image8& image) {
  check_size(path, image.width, image.height, image.rgb.size());
  const std::string tmp = temp_name(path);
  png_image png;
  std::memset(&png, 0, sizeof png);
  png.version = PNG_IMAGE_VERSION;
  png.width = static_cast<png_uint_32>(image.width);
  png.height = static_cast<png_uint_32>(image.height);
  png.format = PNG_FORMAT_RGB;
  if (!png_image_write_to_file(&png, tmp.c_str(), 0, image.rgb.data(), 0, nullptr)) {
    const std::string message = png.message;
    png_image_free(&png);
    discard(tmp);
    throw std::runtime_error(path + ": cannot write PNG image: " + message);
  }
  commit(tmp, path);
}

Image8 read_png(const std::string& path) {
  png_image png;
  std::memset(&png, 0, sizeof png);
  png.version = PNG_IMAGE_VERSION;
  Image8 image;
  bool ok = png_image_begin_read_from_file(&png, path.c_str());
  if (ok) {
    png.format = PNG_FORMAT_RGB;
    image.width = static_cast<int>(png.width);
    image.height = static_cast<int>(png.height);
    image.rgb.resize(PNG_IMAGE_SIZE(png));
    ok = png_image_finish_read(&png, nullptr, image.rgb.data(), 0, nullptr);
  }
  if (!ok) {
    const std::string message = png.message;
    png_image_free(&png);
    throw std::runtime_error(path + ": cannot read PNG image: " + message);
  }
  return image;
}

}  // namespace hmcrad
