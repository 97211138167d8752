// The photon random stream: the tracer's StreamRng (AVX2 path, and the scalar path a CPU without AVX2
// takes) gives exactly PhotonRng's numbers (Random123's Philox4x32-10), for any seed and photon, over
// more numbers than a long path draws (the ring refills every 16).
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstring>

#include "hmcrad/random.hpp"

namespace hmcrad {
namespace {

// Bitwise equality of the next n numbers of two generators.
template <class A, class B>
::testing::AssertionResult same_stream(A a, B b, int n) {
  for (int j = 0; j < n; ++j) {
    const double x = a.uniform(), y = b.uniform();
    if (std::memcmp(&x, &y, sizeof x) != 0)
      return ::testing::AssertionFailure() << "number " << j << ": " << x << " vs " << y;
  }
  return ::testing::AssertionSuccess();
}

constexpr std::uint64_t kSeeds[] = {0, 1, 1000001, 0xFFFFFFFFull, 0x123456789ABCDEFull, ~0ull};
constexpr std::uint64_t kPhotons[] = {0, 1, 7, 999999, 0xFFFFFFFFull, 0x100000000ull, ~0ull};

TEST(StreamRng, ScalarPathEqualsPhotonRng) {
  for (std::uint64_t seed : kSeeds)
    for (std::uint64_t photon : kPhotons)
      EXPECT_TRUE(same_stream(StreamRng(seed, photon, false), PhotonRng(seed, photon), 1000))
          << "seed " << seed << " photon " << photon;
}

// The path this CPU takes by default: AVX2 where it has it (the machines CI runs on do).
TEST(StreamRng, DefaultPathEqualsPhotonRng) {
  std::printf("  this CPU's default StreamRng path: %s\n", StreamRng::have_avx2() ? "AVX2" : "scalar");
  for (std::uint64_t seed : kSeeds)
    for (std::uint64_t photon : kPhotons)
      EXPECT_TRUE(same_stream(StreamRng(seed, photon), PhotonRng(seed, photon), 1000))
          << "seed " << seed << " photon " << photon;
}

// The comparison itself can fail: neighbouring photons' streams differ.
TEST(StreamRng, TheComparisonSeesADifferentStream) {
  EXPECT_FALSE(same_stream(StreamRng(1, 2, false), PhotonRng(1, 3), 1000));
  EXPECT_FALSE(same_stream(PhotonRng(1, 2), PhotonRng(2, 2), 1000));
}

}  // namespace
}  // namespace hmcrad
