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

}  // namespace hmcrad
