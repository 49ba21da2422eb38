// Golden values for the project's RNG. Every number here was computed by
// tests/world/rng_golden.py, an independent big-integer implementation of
// docs/determinism.md (it checks itself against the published SplitMix64
// and xoshiro256** outputs) — not by printing what the C++ code produces.
#include "world/rng.h"

#include <cmath>
#include <cstdint>
#include <numeric>
#include <vector>

#include "gtest/gtest.h"

namespace umwelt::world {
namespace {

TEST(SplitMix64, GoldenFromZero) {
  uint64_t state = 0;
  const uint64_t expected[] = {0xe220a8397b1dcdafULL, 0x6e789e6aa1b965f4ULL,
                               0x06c45d188009454fULL, 0xf88bb8a8724c81ecULL,
                               0x1b39896a51a8749bULL};
  for (uint64_t e : expected) EXPECT_EQ(SplitMix64(state), e);
  EXPECT_EQ(state, 5 * 0x9e3779b97f4a7c15ULL);
}

TEST(SplitMix64, PublishedReferenceSeed) {
  // Vigna's splitmix64.c seeded with 1234567.
  uint64_t state = 1234567;
  EXPECT_EQ(SplitMix64(state), 6457827717110365317ULL);
  EXPECT_EQ(SplitMix64(state), 3203168211198807973ULL);
  EXPECT_EQ(SplitMix64(state), 9817491932198370423ULL);
}

TEST(DeriveSeed, Golden) {
  struct Case {
    uint64_t base, stream, seed;
  };
  const Case cases[] = {
      {0x0000000000000000ULL, 0x0000000000000000ULL, 0xa706dd2f4d197e6fULL},
      {0x0000000000000000ULL, 0x0000000000000001ULL, 0x98bc9b3a9f64da94ULL},
      {0x0000000000000001ULL, 0x0000000000000000ULL, 0x5e41ab087439611eULL},
      {0x000000000000002aULL, 0x0000000000000007ULL, 0xcfd2ca0822b3cd42ULL},
      {0x00000000deadbeefULL, 0x00000000000003e8ULL, 0x2506d7b56bf4f6caULL},
      {0xffffffffffffffffULL, 0xffffffffffffffffULL, 0x92e5b929d9a8e421ULL},
  };
  for (const Case& c : cases) {
    EXPECT_EQ(DeriveSeed(c.base, c.stream), c.seed)
        << "base " << c.base << " stream " << c.stream;
  }
}

TEST(Rng, XoshiroPublishedReferenceState) {
  // xoshiro256** from the state {1, 2, 3, 4}.
  Rng rng = Rng::FromState({1, 2, 3, 4});
  const uint64_t expected[] = {11520,
                               0,
                               1509978240,
                               1215971899390074240ULL,
                               1216172134540287360ULL,
                               607988272756665600ULL};
  for (uint64_t e : expected) EXPECT_EQ(rng.Next(), e);
}

TEST(Rng, SeedingAndNextGolden) {
  struct Case {
    uint64_t seed;
    Rng::State state;
    uint64_t next[6];
  };
  const Case cases[] = {
      {0,
       {0xe220a8397b1dcdafULL, 0x6e789e6aa1b965f4ULL, 0x06c45d188009454fULL,
        0xf88bb8a8724c81ecULL},
       {0x99ec5f36cb75f2b4ULL, 0xbf6e1f784956452aULL, 0x1a5f849d4933e6e0ULL,
        0x6aa594f1262d2d2cULL, 0xbba5ad4a1f842e59ULL, 0xffef8375d9ebcacaULL}},
      {1,
       {0x910a2dec89025cc1ULL, 0xbeeb8da1658eec67ULL, 0xf893a2eefb32555eULL,
        0x71c18690ee42c90bULL},
       {0xb3f2af6d0fc710c5ULL, 0x853b559647364ceaULL, 0x92f89756082a4514ULL,
        0x642e1c7bc266a3a7ULL, 0xb27a48e29a233673ULL, 0x24c123126ffda722ULL}},
      {42,
       {0xbdd732262feb6e95ULL, 0x28efe333b266f103ULL, 0x47526757130f9f52ULL,
        0x581ce1ff0e4ae394ULL},
       {0x15780b2e0c2ec716ULL, 0x6104d9866d113a7eULL, 0xae17533239e499a1ULL,
        0xecb8ad4703b360a1ULL, 0xfde6dc7fe2ec5e64ULL, 0xc50da53101795238ULL}},
      {0xdeadbeef,
       {0x4adfb90f68c9eb9bULL, 0xde586a3141a10922ULL, 0x021fbc2f8e1cfc1dULL,
        0x7466ce737be16790ULL},
       {0xc5555444a74d7e83ULL, 0x65c30d37b4b16e38ULL, 0x54f773200a4efa23ULL,
        0x429aed75fb958af7ULL, 0xfb0e1dd69c255b2eULL, 0x9d6d02ec58814a27ULL}},
  };
  for (const Case& c : cases) {
    Rng rng(c.seed);
    EXPECT_EQ(rng.state(), c.state) << "seed " << c.seed;
    for (uint64_t e : c.next) EXPECT_EQ(rng.Next(), e) << "seed " << c.seed;
  }
}

TEST(Rng, UniformGolden) {
  struct Case {
    uint64_t n, value;
  };
  const Case cases[] = {
      {0x0000000000000001ULL, 0x0000000000000000ULL},
      {0x0000000000000002ULL, 0x0000000000000000ULL},
      {0x0000000000000003ULL, 0x0000000000000002ULL},
      {0x0000000000000006ULL, 0x0000000000000005ULL},
      {0x000000000000000aULL, 0x0000000000000009ULL},
      {0x0000000000000064ULL, 0x0000000000000057ULL},
      {0x0000000100000001ULL, 0x000000000f8d72c2ULL},
      {0xc000000000000000ULL, 0x1d2610b8012a810aULL},
      {0xffffffffffffffffULL, 0x8a971122d61f6196ULL},
      {0x0000000000000003ULL, 0x0000000000000002ULL},
      {0x000000003b9aca07ULL, 0x0000000037f77a65ULL},
  };
  Rng rng(7);
  for (const Case& c : cases) EXPECT_EQ(rng.Uniform(c.n), c.value) << c.n;
  // Pins how many numbers the draws consumed, rejections included.
  const Rng::State after = {0x6bccec5ad1d76f61ULL, 0xd94899932d7241faULL,
                            0x23924622087e21c5ULL, 0xb98da1077ab095e4ULL};
  EXPECT_EQ(rng.state(), after);
}

TEST(Rng, UniformRejectsAndRedraws) {
  // With n = 3 * 2^62 the first draw of seed 0 falls in the rejected zone.
  Rng rng(0);
  EXPECT_EQ(rng.Uniform(0xc000000000000000ULL), 0x8f92979a3700b3dfULL);
  Rng two_draws(0);
  two_draws.Next();
  two_draws.Next();
  EXPECT_EQ(rng, two_draws);
}

TEST(Rng, UniformZeroDrawsNothingAndOneDrawsOnce) {
  Rng rng(5);
  const Rng before = rng;
  EXPECT_EQ(rng.Uniform(0), 0u);
  EXPECT_EQ(rng, before);
  EXPECT_EQ(rng.Uniform(1), 0u);
  Rng once = before;
  once.Next();
  EXPECT_EQ(rng, once);
}

TEST(Rng, UniformRealGolden) {
  Rng rng(42);
  EXPECT_EQ(rng.UniformReal(), 0x1.5780b2e0c2ec0p-4);
  EXPECT_EQ(rng.UniformReal(), 0x1.84136619b444ep-2);
  EXPECT_EQ(rng.UniformReal(), 0x1.5c2ea66473c93p-1);
  EXPECT_EQ(rng.UniformReal(), 0x1.d9715a8e0766cp-1);
}

TEST(Rng, UniformRealIsTopBitsScaled) {
  // All-ones raw bits give the largest value below 1.
  Rng a(9), b(9);
  for (int i = 0; i < 1000; ++i) {
    const uint64_t bits = a.Next();
    const double r = b.UniformReal();
    EXPECT_EQ(r, std::ldexp(static_cast<double>(bits >> 11), -53));
    EXPECT_GE(r, 0.0);
    EXPECT_LT(r, 1.0);
  }
}

TEST(Rng, BernoulliAlwaysDrawsOne) {
  Rng rng(3);
  Rng reference(3);
  EXPECT_FALSE(rng.Bernoulli(0.0));
  reference.Next();
  EXPECT_EQ(rng, reference);
  EXPECT_TRUE(rng.Bernoulli(1.0));
  reference.Next();
  EXPECT_EQ(rng, reference);
  Rng same(3);
  Rng other(3);
  for (int i = 0; i < 100; ++i) {
    EXPECT_EQ(same.Bernoulli(0.3), other.UniformReal() < 0.3);
  }
}

TEST(Rng, ShuffleGolden) {
  struct Case {
    uint64_t seed;
    std::vector<int> expected;
  };
  const Case cases[] = {
      {0, {7, 8, 3, 1, 5, 4, 2, 0, 9, 6}},
      {1, {3, 6, 1, 5, 0, 9, 2, 8, 4, 7}},
      {2024, {2, 3, 8, 5, 6, 4, 1, 9, 7, 0}},
  };
  for (const Case& c : cases) {
    std::vector<int> v(10);
    std::iota(v.begin(), v.end(), 0);
    Rng rng(c.seed);
    rng.Shuffle(v);
    EXPECT_EQ(v, c.expected) << "seed " << c.seed;
  }
  const int first_of_two[] = {0, 0, 1, 0, 1, 1, 0, 0, 0, 1, 0, 1, 1, 1, 0, 0};
  for (uint64_t seed = 0; seed < 16; ++seed) {
    std::vector<int> v = {0, 1};
    Rng rng(seed);
    rng.Shuffle(v);
    EXPECT_EQ(v[0], first_of_two[seed]) << "seed " << seed;
  }
}

TEST(Rng, ShuffleOfZeroOrOneDrawsNothing) {
  Rng rng(11);
  const Rng before = rng;
  std::vector<int> empty;
  std::vector<int> one = {4};
  rng.Shuffle(empty);
  rng.Shuffle(one);
  EXPECT_EQ(rng, before);
  EXPECT_EQ(one, std::vector<int>{4});
}

TEST(Rng, FromStateRoundTripAndAllZero) {
  Rng rng(77);
  rng.Next();
  Rng copy = Rng::FromState(rng.state());
  for (int i = 0; i < 10; ++i) EXPECT_EQ(copy.Next(), rng.Next());
  EXPECT_EQ(Rng::FromState(Rng::State{}), Rng(0));
}

// Upper 0.1% quantiles of the chi-square distribution by degrees of freedom.
double ChiSquare999(int df) {
  switch (df) {
    case 1:
      return 10.83;
    case 2:
      return 13.82;
    case 4:
      return 18.47;
    case 6:
      return 22.46;
    case 9:
      return 27.88;
  }
  return 0;
}

TEST(Rng, UniformIsUnbiasedOverSmallRanges) {
  Rng rng(2718281828);
  for (uint64_t n : {2, 3, 5, 7, 10}) {
    const int per_bucket = 5000;
    std::vector<int> counts(n, 0);
    for (uint64_t i = 0; i < n * per_bucket; ++i) {
      const uint64_t v = rng.Uniform(n);
      ASSERT_LT(v, n);
      ++counts[v];
    }
    double chi2 = 0;
    for (int c : counts) {
      const double d = c - per_bucket;
      chi2 += d * d / per_bucket;
    }
    EXPECT_LT(chi2, ChiSquare999(static_cast<int>(n) - 1)) << "n = " << n;
  }
}

TEST(Rng, UniformIsUnbiasedForLargeRanges) {
  // n = 3 * 2^62: taking Next() % n would give [0, 2^62) half of the draws
  // instead of a third.
  Rng rng(31415);
  const uint64_t n = 0xc000000000000000ULL;
  const int draws = 30000;
  int low = 0;
  for (int i = 0; i < draws; ++i) {
    const uint64_t v = rng.Uniform(n);
    ASSERT_LT(v, n);
    if (v < (uint64_t{1} << 62)) ++low;
  }
  EXPECT_NEAR(static_cast<double>(low) / draws, 1.0 / 3.0, 0.015);
}

}  // namespace
}  // namespace umwelt::world
