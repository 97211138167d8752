#pragma once
// Small value types: a 3-vector for geometry and an RGB triple for radiometric quantities.
#include <algorithm>
#include <array>
#include <cmath>

namespace hmcrad {

struct Vec3 {
  double x = 0, y = 0, z = 0;

  constexpr Vec3() = default;
  constexpr Vec3(double x_, double y_, double z_) : x(x_), y(y_), z(z_) {}

  constexpr double operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
  constexpr Vec3 operator+(const Vec3& o) const { return {x + o.x, y + o.y, z + o.z}; }
  constexpr Vec3 operator-(const Vec3& o) const { return {x - o.x, y - o.y, z - o.z}; }
  constexpr Vec3 operator-() const { return {-x, -y, -z}; }
  constexpr Vec3 operator*(double k) const { return {x * k, y * k, z * k}; }
  constexpr Vec3 operator/(double k) const { return {x / k, y / k, z / k}; }
  Vec3& operator+=(const Vec3& o) { x += o.x; y += o.y; z += o.z; return *this; }
  constexpr bool operator==(const Vec3&) const = default;
};

constexpr Vec3 operator*(double k, const Vec3& v) { return v * k; }
constexpr double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
constexpr Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double length(const Vec3& v) { return std::sqrt(dot(v, v)); }
inline Vec3 normalize(const Vec3& v) { return v / length(v); }
inline bool is_finite(const Vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// An orthonormal basis around a unit normal n (Duff et al. 2017, branchless).
struct Frame {
  Vec3 t, b, n;
  static Frame from_normal(const Vec3& n) {
    const double sign = std::copysign(1.0, n.z);
    const double a = -1.0 / (sign + n.z);
    const double c = n.x * n.y * a;
    return {{1.0 + sign * n.x * n.x * a, sign * c, -sign * n.x}, {c, sign + n.y * n.y * a, -n.y}, n};
  }
  Vec3 to_world(const Vec3& l) const { return t * l.x + b * l.y + n * l.z; }
};

// A radiometric triple, one value per channel (R, G, B).
struct Rgb {
  std::array<double, 3> c{0, 0, 0};

  constexpr Rgb() = default;
  constexpr Rgb(double r, double g, double b) : c{r, g, b} {}
  constexpr double& operator[](int i) { return c[i]; }
  constexpr double operator[](int i) const { return c[i]; }
  constexpr Rgb operator+(const Rgb& o) const { return {c[0] + o[0], c[1] + o[1], c[2] + o[2]}; }
  constexpr Rgb operator-(const Rgb& o) const { return {c[0] - o[0], c[1] - o[1], c[2] - o[2]}; }
  constexpr Rgb operator*(const Rgb& o) const { return {c[0] * o[0], c[1] * o[1], c[2] * o[2]}; }
  constexpr Rgb operator*(double k) const { return {c[0] * k, c[1] * k, c[2] * k}; }
  constexpr Rgb operator/(double k) const { return {c[0] / k, c[1] / k, c[2] / k}; }
  Rgb& operator+=(const Rgb& o) { c[0] += o[0]; c[1] += o[1]; c[2] += o[2]; return *this; }
  constexpr double sum() const { return c[0] + c[1] + c[2]; }
  constexpr double mean() const { return sum() / 3.0; }
  constexpr double max() const { return c[0] > c[1] ? (c[0] > c[2] ? c[0] : c[2]) : (c[1] > c[2] ? c[1] : c[2]); }
  constexpr bool operator==(const Rgb&) const = default;
};

inline constexpr int kChannels = 3;
// Each channel raised to at least 0 (an irradiance is never negative; a fit's extrapolation can be).
constexpr Rgb nonnegative(const Rgb& x) { return {std::max(0.0, x[0]), std::max(0.0, x[1]), std::max(0.0, x[2])}; }
inline constexpr double kPi = 3.14159265358979323846;

}  // namespace hmcrad
