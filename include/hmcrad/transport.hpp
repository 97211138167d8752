#pragma once
// One photon's path (particle tracing): emission from the lights by power, uniform over area and
// cosine-distributed; at each diffuse hit the incoming weight is recorded, then the weight is scaled by
// the reflectance (absorption suppressed, as the paper does) and the photon reflected cosine-distributed,
// with Russian roulette below a weight threshold; glass spheres are smooth dielectrics (Fresnel choice
// of reflection or refraction, total internal reflection). Pattanaik's reflect-or-absorb is an option.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <new>
#include <optional>
#include <type_traits>
#include <vector>

#include "hmcrad/geometry.hpp"
#include "hmcrad/hit.hpp"
#include "hmcrad/random.hpp"
#include "hmcrad/scene.hpp"
#include "hmcrad/trace_stats.hpp"

namespace hmcrad {

// Dielectric interface physics, named as in the literature (exposed for tests).
double fresnel_dielectric(double cos_i, double eta_i, double eta_t);  // unpolarised reflectance
// Refract unit direction d about unit normal n facing the incoming side; false on total internal reflection.
bool refract(const Vec3& d, const Vec3& n, double eta_ratio, Vec3& out);
Vec3 reflect(const Vec3& d, const Vec3& n);

class Tracer {
 public:
  Tracer(const Scene& scene, const Geometry& geometry);

  // Trace photon `index` of the run: its random numbers come from (seed, index) only. Templated on
  // the sink, so that a known sink's record() (or two-step prepare/commit, see HitBuffer) is inlined
  // into the path; a HitSink& argument goes through the virtual call.
  template <class Sink>
  void trace(std::uint64_t index, Sink& sink, TraceStats& stats) const;

  // Photons [first, last), kInFlight at a time in this one thread, round-robin: each takes one ray a
  // turn, so the cache misses of one photon's tally (its lookup entry, its node, its row) are loaded
  // while the others trace, instead of stalling its own path. Each photon's path and hits are those of
  // trace(i) (its random numbers come from (seed, i) only); its stats are added to `stats` when it ends.
  // The next photon to start is constructed a photon ahead (its random stream's first fill off the path).
  // The sink sees each photon's hits in order, but photons interleave: sinks that sum exactly (TallySink,
  // integer tallies) get the same result as from trace() photon by photon.
  static constexpr int kInFlight = 1;  // measured fastest here (docs/performance.md, "Photons in flight")
  template <int K = kInFlight, class Sink>
  void trace_range(std::uint64_t first, std::uint64_t last, Sink& sink, ExactStats& stats) const;

  // Watts carried by one unit of relative weight when summed over N photons and divided by N:
  // irradiance = sum(weights) * watts_per_weight() / (N * area).
  double watts_per_weight() const { return watts_per_weight_; }

 private:
  const Scene& scene_;
  const Geometry& geometry_;
  std::uint64_t seed_;
  double watts_per_weight_ = 1;
  std::vector<double> light_cdf_;     // light choice by power summed over channels
  std::vector<Rgb> emission_weight_;  // relative weight a photon of each light starts with
  struct PatchData {
    Frame frame;  // about the front normal, for cosine sampling; frame.n is the unit normal
    Parallelogram shape;
    Rgb reflectance;
    double mean_reflectance;
  };
  std::vector<PatchData> patch_data_;
  std::vector<Frame> light_frame_;  // about each front normal, for cosine sampling

  // One photon between its rays.
  struct Photon {
    Photon(std::uint64_t seed, std::uint64_t index, TraceStats& s) : rng(seed, index), stats(&s) {}
    StreamRng rng;
    TraceStats* stats;
    Vec3 origin, dir;
    Rgb w;
    int bounces = 0;
    bool pending = false;  // `hit` is still to be handed to the sink (at the photon's next turn)
    Hit hit;
  };
  template <class Sink>
  void emit(Photon& photon, Sink& sink) const;
  // The photon's next ray and what it does there; false when its path has ended. The photon's
  // previous hit goes to `hits` first (see Photon::pending).
  template <class Buffer>
  bool step(Photon& photon, Buffer& hits) const;
  template <class Buffer>
  void finish(Photon& photon, Buffer& hits) const;
};

// ---- the photon path (templated on the sink) ------------------------------------------------------

// ---- sampling ---------------------------------------------------------------------------------------

namespace detail {

// Cosine-weighted direction about a frame's normal (Malley's method): a uniform point (x, y) on the unit disc,
// lifted to the hemisphere as (x, y, sqrt(1 - x^2 - y^2)). The disc point comes from rejection on the
// square (on average 4/pi pairs of numbers) rather than from sqrt(u1) and (cos, sin)(2 pi u2): the
// sincos call alone was ~15% of the tracer's time.
template <class Rng>
inline Vec3 sample_cosine(const Frame& frame, Rng& rng) {
  double x, y, r2;
  do {
    x = 2.0 * rng.uniform() - 1.0;
    y = 2.0 * rng.uniform() - 1.0;
    r2 = x * x + y * y;
  } while (r2 >= 1.0);
  return frame.to_world(Vec3(x, y, std::sqrt(1.0 - r2)));
}

}  // namespace detail

// ---- handing hits to the sink ---------------------------------------------------------------------------

namespace detail {

// What a two-step sink's prepare() returns (see HitBuffer); int for the others (unused).
template <class Sink>
struct PendingKey {
  using type = int;
};
template <class Sink>
  requires requires(Sink& k, const Hit& h) { k.commit(k.prepare(h), h); }
struct PendingKey<Sink> {
  using type = decltype(std::declval<Sink&>().prepare(std::declval<const Hit&>()));
};

// A sink's optional first stage: starts loading what prepare() will read first (Forest's lookup entry).
template <class Sink>
inline void prefetch_hit(Sink& sink, const Hit& hit) {
  if constexpr (requires { sink.prefetch(hit); }) sink.prefetch(hit);
}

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
      new (&slot(n_)) Slot{sink_.prepare(hit), hit};
    } else {
      new (&slot(n_)) Slot{hit};
    }
    if (++n_ == kSize) flush();
  }

  void flush() {
    for (int k = 0; k < n_; ++k) {
      if constexpr (kTwoStep) {
        sink_.commit(slot(k).key, slot(k).hit);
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
  static constexpr bool kTwoStep = requires(Sink& k, const Hit& h) { k.commit(k.prepare(h), h); };
  struct KeyedSlot {
    typename PendingKey<Sink>::type key;
    Hit hit;
  };
  struct HitSlot {
    Hit hit;
  };
  using Slot = std::conditional_t<kTwoStep, KeyedSlot, HitSlot>;
  static_assert(std::is_trivially_destructible_v<Slot>);
  Slot& slot(int k) { return reinterpret_cast<Slot*>(storage_)[k]; }

  Sink& sink_;
  int n_ = 0;

 public:
  Sink& sink() { return sink_; }

 private:
  alignas(Slot) unsigned char storage_[kSize * sizeof(Slot)];  // uninitialised: no stores per photon
};

}  // namespace detail

template <class Sink>
void Tracer::emit(Photon& photon, Sink&) const {
  StreamRng& rng = photon.rng;
  TraceStats& stats = *photon.stats;
  ++stats.photons;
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
  photon.dir = detail::sample_cosine(light_frame_[light], rng);
  photon.origin = emitter.point(s0, t0) + n_light * geometry_.ray_offset();
  photon.w = emission_weight_[light];
  stats.emitted += photon.w;
}

template <class Buffer>
bool Tracer::step(Photon& photon, Buffer& hits) const {
  const RunSettings& settings = scene_.settings;
  const double offset = geometry_.ray_offset();
  StreamRng& rng = photon.rng;
  TraceStats& stats = *photon.stats;
  Vec3& origin = photon.origin;
  Vec3& dir = photon.dir;
  Rgb& w = photon.w;

  const NearestHit hit = geometry_.nearest(origin, dir);
  ++stats.rays;
  // The previous hit's lookup entry was requested a turn ago: find its node now, and start loading its
  // row (the commit comes after the path).
  if (photon.pending) {
    hits.add(photon.hit);
    photon.pending = false;
  }

  if (hit.kind == SurfaceKind::patch) {
    const PatchData& patch = patch_data_[hit.index];
    const Vec3& normal = patch.frame.n;
    // A patch's back side is never seen from inside a closed room; an open scene's photon arriving
    // there is absorbed and not tallied (patches tally their front side only).
    if (dot(dir, normal) >= 0) {
      stats.absorbed_surfaces += w;
      return false;
    }
    // (s, t) were recomputed in double from the ray and the patch's plane (Geometry::nearest), and the
    // point comes from them, so it lies on the patch exactly (clamped into it).
    double s = hit.s, t = hit.t;
    patch.shape.clamp(s, t);
    photon.hit = Hit{hit.index, s, t, w};
    photon.pending = true;
    detail::prefetch_hit(hits.sink(), photon.hit);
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
        return false;
      }
      w = w * patch.reflectance / p;
    } else {
      // Suppressed absorption: the photon always survives carrying the reflected fraction.
      const Rgb reflected = w * patch.reflectance;
      stats.absorbed_surfaces += w - reflected;
      w = reflected;
    }
    dir = detail::sample_cosine(patch.frame, rng);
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
    return false;
  } else {
    stats.escaped += w;
    ++stats.escaped_photons;
    return false;
  }

  if (settings.roulette) {
    const double m = w.max();
    if (m < settings.roulette_weight) {
      const double q = m / settings.roulette_weight;  // survival probability
      if (!(rng.uniform() < q)) {
        ++stats.roulette_kills;  // its weight goes nowhere: survivors' w / q carry it in expectation
        return false;
      }
      w = w / q;
    }
  }
  if (++photon.bounces >= settings.max_path_length) {
    stats.capped += w;
    ++stats.capped_photons;
    return false;
  }
  return true;
}

template <class Buffer>
void Tracer::finish(Photon& photon, Buffer& hits) const {
  if (photon.pending) hits.add(photon.hit);
  photon.pending = false;
  hits.flush();
}

template <class Sink>
void Tracer::trace(std::uint64_t index, Sink& sink, TraceStats& stats) const {
  // The photon's hits go to the sink after its path (in order; see HitBuffer).
  detail::HitBuffer<Sink> hits(sink);
  Photon photon(seed_, index, stats);
  emit(photon, sink);
  while (step(photon, hits)) {
  }
  finish(photon, hits);
}

template <int K, class Sink>
void Tracer::trace_range(std::uint64_t first, std::uint64_t last, Sink& sink, ExactStats& stats) const {
  static_assert(K >= 1);
  using Slot = std::optional<Photon>;
  struct Lane {
    explicit Lane(Sink& sink) : hits(sink) {}
    detail::HitBuffer<Sink> hits;
    TraceStats stats;
    Slot* photon = nullptr;  // nullptr once the lane has no more photons
  };
  // K + 1 photons: the spare one is the next to start, made a photon ahead, so that the first numbers
  // of its random stream (ten dependent Philox rounds, which its emission would wait for) are computed
  // while the photons before it trace. Its stats point at its lane's when it starts.
  TraceStats unused;
  Slot pool[K + 1];
  Slot* spare = nullptr;       // photon `next`, or nullptr when none is left
  std::uint64_t next = first;
  const auto make_spare = [&](Slot* slot) {
    spare = nullptr;
    if (next < last) {
      slot->emplace(seed_, next, unused);
      spare = slot;
    }
  };
  std::optional<Lane> lanes[K];
  int live = 0;
  const auto start = [&](Lane& lane, Slot* freed) {
    lane.stats = TraceStats{};
    lane.photon = spare;
    Photon& photon = **lane.photon;
    photon.stats = &lane.stats;
    ++next;
    make_spare(freed);
    emit(photon, sink);
  };
  make_spare(&pool[K]);
  for (int k = 0; k < K && spare; ++k, ++live) start(lanes[k].emplace(sink), &pool[k]);
  while (live > 0) {
    for (int k = 0; k < K; ++k) {
      if (!lanes[k] || !lanes[k]->photon) continue;
      Lane& lane = *lanes[k];
      Photon& photon = **lane.photon;
      if (step(photon, lane.hits)) continue;
      finish(photon, lane.hits);
      stats.add(lane.stats);
      if (spare) {
        start(lane, lane.photon);  // the ended photon's slot takes the photon after the spare
      } else {
        lane.photon = nullptr;
        --live;
      }
    }
  }
}

}  // namespace hmcrad
