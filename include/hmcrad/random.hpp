#pragma once
// Per-photon random numbers from a counter-based generator (Random123 Philox4x32-10).
// Photon i's stream is keyed by (seed, i) alone, so its path never depends on which rank traced it,
// and a restarted run needs no generator state.
#include <cstdint>

#include <Random123/philox.h>

namespace hmcrad {

class PhotonRng {
 public:
  PhotonRng(std::uint64_t seed, std::uint64_t photon) {
    key_ = {{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32)}};
    ctr_ = {{static_cast<std::uint32_t>(photon), static_cast<std::uint32_t>(photon >> 32), 0u, 0u}};
  }

  // Uniform in the open interval (0, 1), with 32 bits of resolution.
  double uniform() {
    if (used_ == 4) refill();
    return (static_cast<double>(block_.v[used_++]) + 0.5) * 0x1p-32;
  }

 private:
  void refill() {
    block_ = r123::Philox4x32()(ctr_, key_);
    ++ctr_.v[2];
    used_ = 0;
  }

  r123::Philox4x32::key_type key_;
  r123::Philox4x32::ctr_type ctr_;
  r123::Philox4x32::ctr_type block_{};
  int used_ = 4;
};

// Photon i's random numbers: exactly PhotonRng's stream (Philox4x32-10 keyed by the seed, counter
// (i, block, 0), number j = word j % 4 of block j / 4, mapped to (u + 0.5) 2^-32), but computed sixteen
// blocks at a time with AVX2 and ahead of need: when 8 computed numbers are left, the next 64 are made.
// The scalar generator ran 10 dependent multiply rounds per 4 numbers when a number was needed
// (2.65 ns a number, and the rejection sampler's branch waited for it); here the rounds of sixteen
// blocks' words share vector instructions, eight independent chains. A photon of scene1 uses about 23
// numbers, so most photons need only the fill made when the generator is constructed, which
// Tracer::trace_range does a photon ahead; batches of 16 numbers needed three fills a photon, each
// ten dependent rounds long, on its path (docs/performance.md, "The wavefront's ceiling").
class StreamRng {
 public:
  // `vector` picks the AVX2 path (the default where the CPU has AVX2) or the scalar one; both give
  // the same numbers (tests/test_random.cpp).
  StreamRng(std::uint64_t seed, std::uint64_t photon, bool vector = have_avx2())
      : vector_(vector), key0_(static_cast<std::uint32_t>(seed)), key1_(static_cast<std::uint32_t>(seed >> 32)),
        ctr0_(static_cast<std::uint32_t>(photon)), ctr1_(static_cast<std::uint32_t>(photon >> 32)) {
    fill();
  }

  double uniform() {
    if (used_ + kAhead == made_) fill();
    return buffer_[used_++ & (kRing - 1)];
  }

  static bool have_avx2();  // this CPU's (checked once)

 private:
  static constexpr std::uint32_t kRing = 128, kBatch = 64, kAhead = 8;  // numbers; kBatch = 16 blocks
  // A fill writes kBatch numbers without wrapping, over none still unread, and happens at the call
  // that finds exactly kAhead left (the first after construction or a fill finds more).
  static_assert(kBatch % 8 == 0 && kRing % kBatch == 0 && kRing >= kBatch + kAhead && kAhead < kBatch);

  void fill() {
    double* out = buffer_ + (made_ & (kRing - 1));
    const std::uint32_t block = made_ / 4;
    if (vector_) {
      philox_avx2(block, out);
    } else {
      for (std::uint32_t b = 0; b < kBatch / 4; ++b) {
        const r123::Philox4x32::ctr_type ctr = {{ctr0_, ctr1_, block + b, 0u}};
        const r123::Philox4x32::key_type key = {{key0_, key1_}};
        const r123::Philox4x32::ctr_type r = r123::Philox4x32()(ctr, key);
        for (int w = 0; w < 4; ++w) out[4 * b + w] = (static_cast<double>(r.v[w]) + 0.5) * 0x1p-32;
      }
    }
    made_ += kBatch;
  }

  __attribute__((target("avx2"))) void philox_avx2(std::uint32_t block, double* out) const;

  bool vector_;
  std::uint32_t key0_, key1_, ctr0_, ctr1_;
  std::uint32_t used_ = 0, made_ = 0;
  alignas(64) double buffer_[kRing];
};


}  // namespace hmcrad
