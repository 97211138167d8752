#include "hmcrad/transport.hpp"

#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <new>
#include <type_traits>
#include <utility>
#include <typeinfo>

#include "hmcrad/tally.hpp"
#include "hmcrad/uniform_grid.hpp"

namespace hmcrad {

void TraceStats::merge(const TraceStats& o) {
  photons += o.photons;
  rays += o.rays;
  diffuse_hits += o.diffuse_hits;
  capped_photons += o.capped_photons;
  escaped_photons += o.escaped_photons;
  roulette_kills += o.roulette_kills;
  emitted += o.emitted;
  absorbed_surfaces += o.absorbed_surfaces;
  absorbed_lights += o.absorbed_lights;
  escaped += o.escaped;
  capped += o.capped;
}

// ---- dielectric interface -------------------------------------------------------------------------

// Unpolarised Fresnel reflectance of a smooth dielectric interface: the mean of the s- and
// p-polarised amplitude ratios squared. cos_i is measured on the incident side (>= 0); returns 1 on
// total internal reflection.
double fresnel_dielectric(double cos_i, double eta_i, double eta_t) {
  cos_i = std::clamp(cos_i, 0.0, 1.0);
  const double sin_i = std::sqrt(std::max(0.0, 1.0 - cos_i * cos_i));
  const double sin_t = eta_i / eta_t * sin_i;  // Snell's law
  if (sin_t >= 1.0) return 1.0;
  const double cos_t = std::sqrt(std::max(0.0, 1.0 - sin_t * sin_t));
  const double r_s = (eta_i * cos_i - eta_t * cos_t) / (eta_i * cos_i + eta_t * cos_t);
  const double r_p = (eta_t * cos_i - eta_i * cos_t) / (eta_t * cos_i + eta_i * cos_t);
  return 0.5 * (r_s * r_s + r_p * r_p);
}

// Snell's law in vector form, eta_ratio = eta_i / eta_t; n faces the incident side (dot(d, n) < 0).
bool refract(const Vec3& d, const Vec3& n, double eta_ratio, Vec3& out) {
  const double cos_i = -dot(d, n);
  const double sin2_t = eta_ratio * eta_ratio * std::max(0.0, 1.0 - cos_i * cos_i);
  if (sin2_t >= 1.0) return false;  // total internal reflection
  const double cos_t = std::sqrt(1.0 - sin2_t);
  out = d * eta_ratio + n * (eta_ratio * cos_i - cos_t);
  return true;
}

Vec3 reflect(const Vec3& d, const Vec3& n) { return d - n * (2.0 * dot(d, n)); }

// ---- random numbers ------------------------------------------------------------------------------------

namespace {

// Photon i's random numbers: exactly PhotonRng's stream (Philox4x32-10 keyed by the seed, counter
// (i, block, 0), number j = word j % 4 of block j / 4, mapped to (u + 0.5) 2^-32), but computed four
// blocks at a time with AVX2 and ahead of need: when 8 computed numbers are left, the next 16 are made.
// The scalar generator ran 10 dependent multiply rounds per 4 numbers when a number was needed
// (2.65 ns a number, and the rejection sampler's branch waited for it); here the rounds of 8 blocks'
// words share vector instructions and finish while the photon's ray is in Embree.
class StreamRng {
 public:
  StreamRng(std::uint64_t seed, std::uint64_t photon)
      : key0_(static_cast<std::uint32_t>(seed)), key1_(static_cast<std::uint32_t>(seed >> 32)),
        ctr0_(static_cast<std::uint32_t>(photon)), ctr1_(static_cast<std::uint32_t>(photon >> 32)) {
    fill();
  }

  double uniform() {
    if (used_ + 8 == made_) fill();
    return buffer_[used_++ & (kRing - 1)];
  }

 private:
  static constexpr std::uint32_t kRing = 32, kBatch = 16;  // numbers; kBatch = 4 blocks

  void fill() {
    double* out = buffer_ + (made_ & (kRing - 1));
    const std::uint32_t block = made_ / 4;
    if (g_have_avx2) {
      philox_avx2(block, out);
    } else {
      for (std::uint32_t b = 0; b < 4; ++b) {
        const r123::Philox4x32::ctr_type ctr = {{ctr0_, ctr1_, block + b, 0u}};
        const r123::Philox4x32::key_type key = {{key0_, key1_}};
        const r123::Philox4x32::ctr_type r = r123::Philox4x32()(ctr, key);
        for (int w = 0; w < 4; ++w) out[4 * b + w] = (static_cast<double>(r.v[w]) + 0.5) * 0x1p-32;
      }
    }
    made_ += kBatch;
  }

  __attribute__((target("avx2"))) void philox_avx2(std::uint32_t block, double* out) const;

  static const bool g_have_avx2;

  std::uint32_t key0_, key1_, ctr0_, ctr1_;
  std::uint32_t used_ = 0, made_ = 0;
  alignas(64) double buffer_[kRing];
};

const bool StreamRng::g_have_avx2 = [] {
  __builtin_cpu_init();  // may run before the library's other constructors
  return __builtin_cpu_supports("avx2") != 0;
}();

// Blocks block..block+3. A 256-bit register holds two blocks' words (w0 w1 w2 w3 | w0 w1 w2 w3); one
// round is Random123's: (hi0, lo0) = M0 w0, (hi1, lo1) = M1 w2, out = (hi1^w1^k0, lo1, hi0^w3^k1, lo0).
// _mm256_mul_epu32 forms both 64-bit products of a block (lanes 0 and 2), a shuffle puts (hi1, lo1,
// hi0, lo0) in place and a 64-bit shift right by 32 brings (w1, 0, w3, 0) to xor with the key.
__attribute__((target("avx2"))) void StreamRng::philox_avx2(std::uint32_t block, double* out) const {
  const __m256i mult = _mm256_setr_epi32(static_cast<int>(0xD2511F53u), 0, static_cast<int>(0xCD9E8D57u), 0,
                                         static_cast<int>(0xD2511F53u), 0, static_cast<int>(0xCD9E8D57u), 0);
  const __m256i bump = _mm256_setr_epi32(static_cast<int>(0x9E3779B9u), 0, static_cast<int>(0xBB67AE85u), 0,
                                         static_cast<int>(0x9E3779B9u), 0, static_cast<int>(0xBB67AE85u), 0);
  __m256i key = _mm256_setr_epi32(static_cast<int>(key0_), 0, static_cast<int>(key1_), 0, static_cast<int>(key0_), 0,
                                  static_cast<int>(key1_), 0);
  const int c0 = static_cast<int>(ctr0_), c1 = static_cast<int>(ctr1_), b = static_cast<int>(block);
  __m256i x = _mm256_setr_epi32(c0, c1, b, 0, c0, c1, b + 1, 0);
  __m256i y = _mm256_setr_epi32(c0, c1, b + 2, 0, c0, c1, b + 3, 0);
  for (int round = 0; round < 10; ++round) {
    if (round > 0) key = _mm256_add_epi32(key, bump);
    const __m256i px = _mm256_shuffle_epi32(_mm256_mul_epu32(x, mult), 0x1B);
    const __m256i py = _mm256_shuffle_epi32(_mm256_mul_epu32(y, mult), 0x1B);
    x = _mm256_xor_si256(px, _mm256_xor_si256(_mm256_srli_epi64(x, 32), key));
    y = _mm256_xor_si256(py, _mm256_xor_si256(_mm256_srli_epi64(y, 32), key));
  }
  // (u + 0.5) 2^-32 exactly: the bits 0x43300000'00000000 | u are the double 2^52 + u.
  const __m256d magic = _mm256_set1_pd(0x1p52), half = _mm256_set1_pd(0.5), scale = _mm256_set1_pd(0x1p-32);
  const __m256i exponent = _mm256_set1_epi64x(0x4330000000000000LL);
  const __m128i words[4] = {_mm256_castsi256_si128(x), _mm256_extracti128_si256(x, 1), _mm256_castsi256_si128(y),
                            _mm256_extracti128_si256(y, 1)};
  for (int k = 0; k < 4; ++k) {
    const __m256d big = _mm256_castsi256_pd(_mm256_or_si256(_mm256_cvtepu32_epi64(words[k]), exponent));
    _mm256_storeu_pd(out + 4 * k, _mm256_mul_pd(_mm256_add_pd(_mm256_sub_pd(big, magic), half), scale));
  }
}

}  // namespace

// ---- sampling ---------------------------------------------------------------------------------------

namespace {

// Cosine-weighted direction about a frame's normal (Malley's method): a uniform point (x, y) on the unit disc,
// lifted to the hemisphere as (x, y, sqrt(1 - x^2 - y^2)). The disc point comes from rejection on the
// square (on average 4/pi pairs of numbers) rather than from sqrt(u1) and (cos, sin)(2 pi u2): the
// sincos call alone was ~15% of the tracer's time.
template <class Rng>
Vec3 sample_cosine(const Frame& frame, Rng& rng) {
  double x, y, r2;
  do {
    x = 2.0 * rng.uniform() - 1.0;
    y = 2.0 * rng.uniform() - 1.0;
    r2 = x * x + y * y;
  } while (r2 >= 1.0);
  return frame.to_world(Vec3(x, y, std::sqrt(1.0 - r2)));
}

}  // namespace

// ---- handing hits to the sink ---------------------------------------------------------------------------

namespace {

// What a two-step sink's prepare() returns (see HitBuffer); int for the others (unused).
template <class Sink>
struct PendingKey {
  using type = int;
};
template <class Sink>
  requires requires(Sink& k, const Hit& h) { k.commit(k.prepare(h), h.weight); }
struct PendingKey<Sink> {
  using type = decltype(std::declval<Sink&>().prepare(std::declval<const Hit&>()));
};

// A photon's hits, handed to the sink after its path, in order, at most kSize at a time. Sinks with a
// two-step record (UniformGrid, TallySink: prepare() at the bounce finds the cell or node and starts
// loading it, commit() adds the hit) get their cache misses overlapped with the rest of the path
// instead of each stalling a bounce; other sinks get record() on the buffered hits. The sink sees the
// same hits in the same order as from a record() per bounce.
template <class Sink>
class HitBuffer {
 public:
  explicit HitBuffer(Sink& sink) : sink_(sink) {}
  HitBuffer(const HitBuffer&) = delete;
  HitBuffer& operator=(const HitBuffer&) = delete;

  void add(const Hit& hit) {
    if constexpr (kTwoStep) {
      new (&slot(n_)) Slot{sink_.prepare(hit), hit.weight};
    } else {
      new (&slot(n_)) Slot{hit};
    }
    if (++n_ == kSize) flush();
  }

  void flush() {
    for (int k = 0; k < n_; ++k) {
      if constexpr (kTwoStep) {
        sink_.commit(slot(k).key, slot(k).weight);
      } else if constexpr (std::is_same_v<Sink, HitSink>) {
        sink_.record(slot(k).hit);
      } else {
        sink_.Sink::record(slot(k).hit);  // a known type: inlined, no virtual call
      }
    }
    n_ = 0;
  }

 private:
  static constexpr int kSize = 16;
  static constexpr bool kTwoStep = requires(Sink& k, const Hit& h) { k.commit(k.prepare(h), h.weight); };
  struct KeyedSlot {
    typename PendingKey<Sink>::type key;
    Rgb weight;
  };
  struct HitSlot {
    Hit hit;
  };
  using Slot = std::conditional_t<kTwoStep, KeyedSlot, HitSlot>;
  static_assert(std::is_trivially_destructible_v<Slot>);
  Slot& slot(int k) { return reinterpret_cast<Slot*>(storage_)[k]; }

  Sink& sink_;
  int n_ = 0;
  alignas(Slot) unsigned char storage_[kSize * sizeof(Slot)];  // uninitialised: no stores per photon
};

}  // namespace

// ---- tracer -------------------------------------------------------------------------------------------

Tracer::Tracer(const Scene& scene, const Geometry& geometry)
    : scene_(scene), geometry_(geometry), seed_(scene.settings.seed) {
  double total = 0;
  for (const Light& l : scene.lights) total += l.power.sum();
  if (scene.lights.empty() || !(total > 0)) throw std::invalid_argument("Tracer: the scene has no emitting light");

  // Photons of light L carry power_L / p_L = power_L * P_total / P_L_sum per photon (times 1/N);
  // dividing by the largest such channel value S makes every emission weight <= 1.
  double cumulative = 0, s_max = 0;
  for (const Light& l : scene.lights) {
    const double p_sum = l.power.sum();
    cumulative += p_sum;
    light_cdf_.push_back(cumulative / total);
    const Rgb flux = p_sum > 0 ? l.power * (total / p_sum) : Rgb{};
    emission_weight_.push_back(flux);
    s_max = std::max(s_max, flux.max());
  }
  light_cdf_.back() = 1.0;
  // Everything a bounce needs about its patch, in one place: the frame is fixed per surface (building
  // one per bounce put a division on every photon's path).
  for (const Patch& p : scene.patches)
    patch_data_.push_back({Frame::from_normal(p.shape.normal()), p.shape, p.reflectance, p.reflectance.mean()});
  for (const Light& l : scene.lights) light_frame_.push_back(Frame::from_normal(l.shape.normal()));
  for (Rgb& w : emission_weight_) w = w / s_max;
  watts_per_weight_ = s_max;
}

// The sinks run.cpp and the benchmarks use get the tracer with their record() inlined; any other
// HitSink goes through the virtual call. (typeid: a class derived from these keeps its own record().)
void Tracer::trace(std::uint64_t index, HitSink& sink, TraceStats& stats) const {
  const std::type_info& type = typeid(sink);
  if (type == typeid(TallySink)) {
    trace_with(index, static_cast<TallySink&>(sink), stats);
  } else if (type == typeid(UniformGrid)) {
    trace_with(index, static_cast<UniformGrid&>(sink), stats);
  } else {
    trace_with(index, sink, stats);
  }
}

template <class Sink>
void Tracer::trace_with(std::uint64_t index, Sink& sink, TraceStats& stats) const {
  const RunSettings& settings = scene_.settings;
  const double offset = geometry_.ray_offset();
  StreamRng rng(seed_, index);
  ++stats.photons;

  // The photon's hits go to the sink after its path (in order; see HitBuffer).
  HitBuffer<Sink> hits(sink);

  // Emission: a light by power, a uniform point on it, a cosine-distributed direction about its front.
  const double u_light = rng.uniform();
  const std::size_t light = std::min<std::size_t>(
      std::upper_bound(light_cdf_.begin(), light_cdf_.end(), u_light) - light_cdf_.begin(), light_cdf_.size() - 1);
  const Parallelogram& emitter = scene_.lights[light].shape;
  double s0 = rng.uniform(), t0 = rng.uniform();
  // A triangle light: the square's upper-right half folded onto the lower-left one (s + t > 1 ->
  // (1 - s, 1 - t)) is uniform over the triangle, from the same two numbers.
  if (emitter.is_triangle() && s0 + t0 > 1.0) s0 = 1.0 - s0, t0 = 1.0 - t0;
  const Vec3 n_light = light_frame_[light].n;
  Vec3 dir = sample_cosine(light_frame_[light], rng);
  Vec3 origin = emitter.point(s0, t0) + n_light * offset;
  Rgb w = emission_weight_[light];
  stats.emitted += w;

  for (int bounces = 0;;) {
    const NearestHit hit = geometry_.nearest(origin, dir);
    ++stats.rays;

    if (hit.kind == SurfaceKind::patch) {
      const PatchData& patch = patch_data_[hit.index];
      const Vec3& normal = patch.frame.n;
      // A patch's back side is never seen from inside a closed room; an open scene's photon arriving
      // there is absorbed and not tallied (patches tally their front side only).
      if (dot(dir, normal) >= 0) {
        stats.absorbed_surfaces += w;
        break;
      }
      // The point comes from (s, t) in double, so it lies on the patch exactly (clamped into it),
      // whatever the float error of Embree's distance.
      double s = hit.u, t = hit.v;
      patch.shape.clamp(s, t);
      hits.add(Hit{hit.index, s, t, w});
      ++stats.diffuse_hits;
      if (settings.absorption == Absorption::pattanaik) {
        // Reflect with probability p = mean reflectance, compensating the weight by rho / p. The
        // absorbed tally gets the matching estimator w (1 - rho) / (1 - p): its expectation is the
        // absorbed w (1 - rho) per channel, so the bookkeeping balances in expectation. (Adding
        // just w, as for grey surfaces where the two agree, would over-count coloured channels:
        // E = w (1 - p) + w rho != w.)
        const double p = patch.mean_reflectance;
        if (!(rng.uniform() < p)) {
          stats.absorbed_surfaces += w * (Rgb(1, 1, 1) - patch.reflectance) / (1 - p);
          break;
        }
        w = w * patch.reflectance / p;
      } else {
        // Suppressed absorption: the photon always survives carrying the reflected fraction.
        const Rgb reflected = w * patch.reflectance;
        stats.absorbed_surfaces += w - reflected;
        w = reflected;
      }
      dir = sample_cosine(patch.frame, rng);
      origin = patch.shape.point(s, t) + normal * offset;
    } else if (hit.kind == SurfaceKind::sphere) {
      // Smooth dielectric: Fresnel picks reflection or refraction; the weight is unchanged because
      // the choice probability equals the reflected (or transmitted) fraction.
      const Sphere& sphere = scene_.spheres[hit.index];
      // Projected onto the sphere so the next ray starts a known distance off it.
      const Vec3 radial = normalize(origin + dir * hit.distance - sphere.centre);
      const Vec3 point = sphere.centre + radial * sphere.radius;
      const double ior = sphere.ior;
      const double cos_out = -dot(dir, radial);
      const bool entering = cos_out > 0;
      const Vec3 n = entering ? radial : -radial;  // faces the incident side
      const double eta_i = entering ? 1.0 : ior, eta_t = entering ? ior : 1.0;
      const double fresnel = fresnel_dielectric(std::abs(cos_out), eta_i, eta_t);
      Vec3 refracted;
      if (rng.uniform() < fresnel || !refract(dir, n, eta_i / eta_t, refracted)) {
        dir = reflect(dir, n);
        origin = point + n * offset;
      } else {
        dir = refracted;
        origin = point - n * offset;
      }
    } else if (hit.kind == SurfaceKind::light) {  // emitters absorb on both sides
      stats.absorbed_lights += w;
      break;
    } else {
      stats.escaped += w;
      ++stats.escaped_photons;
      break;
    }

    if (settings.roulette) {
      const double m = w.max();
      if (m < settings.roulette_weight) {
        const double q = m / settings.roulette_weight;  // survival probability
        if (!(rng.uniform() < q)) {
          ++stats.roulette_kills;  // its weight goes nowhere: survivors' w / q carry it in expectation
          break;
        }
        w = w / q;
      }
    }
    if (++bounces >= settings.max_path_length) {
      stats.capped += w;
      ++stats.capped_photons;
      break;
    }
  }
  hits.flush();
}

}  // namespace hmcrad
