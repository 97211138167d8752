// StreamRng's AVX2 path (random.hpp): Philox4x32-10 for kBatch / 4 blocks at once.
#include "hmcrad/random.hpp"

#include <immintrin.h>

namespace hmcrad {

bool StreamRng::have_avx2() {
  static const bool have = [] {
    __builtin_cpu_init();  // may run before the library's other constructors
    return __builtin_cpu_supports("avx2") != 0;
  }();
  return have;
}

// Blocks block..block + kBatch / 4 - 1. A 256-bit register holds two blocks' words (w0 w1 w2 w3 | w0 w1 w2 w3); one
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
  constexpr int kChains = kBatch / 8;  // two blocks a register
  __m256i x[kChains];
  for (int k = 0; k < kChains; ++k) x[k] = _mm256_setr_epi32(c0, c1, b + 2 * k, 0, c0, c1, b + 2 * k + 1, 0);
  for (int round = 0; round < 10; ++round) {
    if (round > 0) key = _mm256_add_epi32(key, bump);
    for (int k = 0; k < kChains; ++k) {
      const __m256i p = _mm256_shuffle_epi32(_mm256_mul_epu32(x[k], mult), 0x1B);
      x[k] = _mm256_xor_si256(p, _mm256_xor_si256(_mm256_srli_epi64(x[k], 32), key));
    }
  }
  // (u + 0.5) 2^-32 exactly: the bits 0x43300000'00000000 | u are the double 2^52 + u.
  const __m256d magic = _mm256_set1_pd(0x1p52), half = _mm256_set1_pd(0.5), scale = _mm256_set1_pd(0x1p-32);
  const __m256i exponent = _mm256_set1_epi64x(0x4330000000000000LL);
  for (int k = 0; k < 2 * kChains; ++k) {
    const __m128i words = k % 2 ? _mm256_extracti128_si256(x[k / 2], 1) : _mm256_castsi256_si128(x[k / 2]);
    const __m256d big = _mm256_castsi256_pd(_mm256_or_si256(_mm256_cvtepu32_epi64(words), exponent));
    _mm256_storeu_pd(out + 4 * k, _mm256_mul_pd(_mm256_add_pd(_mm256_sub_pd(big, magic), half), scale));
  }
}

}  // namespace hmcrad
