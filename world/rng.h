// The project's own random number generator and distributions.
//
// Standard library distributions differ between implementations, so every
// random draw in Umwelt goes through this file: xoshiro256** (Blackman and
// Vigna) seeded through SplitMix64, and distributions specified here bit for
// bit. The same seed gives the same numbers with every compiler and on every
// machine; golden-value tests pin them (tests/world/rng_test.cc).
//
// Not thread-safe: one Rng per owner.
#ifndef UMWELT_WORLD_RNG_H_
#define UMWELT_WORLD_RNG_H_

#include <array>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace umwelt::world {

// SplitMix64: advances `state` by the golden gamma 0x9e3779b97f4a7c15 and
// returns the mixed value. Used to expand seeds.
uint64_t SplitMix64(uint64_t& state);

// The seed of stream `stream` derived from `base`: SplitMix64 applied to
// base ^ (stream * 0xd1b54a32d192ed03), twice. Used for per-agent and
// per-trial seeds, so that streams of nearby numbers are unrelated.
// "Twice" composes: with x = base ^ (stream * 0xd1b54a32d192ed03 mod 2^64),
// s = x, y = SplitMix64(s), s = y, and the result is SplitMix64(s).
// (docs/determinism.md spells out every step.)
uint64_t DeriveSeed(uint64_t base, uint64_t stream);

class Rng {
 public:
  using State = std::array<uint64_t, 4>;

  // The four state words are four successive SplitMix64 outputs of `seed`.
  explicit Rng(uint64_t seed);
  // Restores a state saved with state(). An all-zero state is invalid for
  // xoshiro; it is replaced by the state of Rng(0).
  static Rng FromState(const State& state);

  // The next 64 raw bits (xoshiro256**).
  uint64_t Next();

  // Uniform integer in [0, n), n ≥ 1, without bias: Lemire's multiply-shift
  // with rejection. With m = Next() * n as a 128-bit product and
  // l = low 64 bits of m: if l < n, let t = (2^64 - n) mod n and draw again
  // while l < t. Returns the high 64 bits of m. n == 0 returns 0 and draws
  // nothing.
  uint64_t Uniform(uint64_t n);

  // Uniform real in [0, 1): (Next() >> 11) * 2^-53.
  double UniformReal();

  // True with probability p: UniformReal() < p. Always draws one number,
  // so the stream does not depend on p.
  bool Bernoulli(double p);

  // Fisher–Yates: for i = size-1 down to 1, swap element i with element
  // Uniform(i + 1).
  template <typename T>
  void Shuffle(std::vector<T>& v) {
    for (std::size_t i = v.size(); i > 1; --i) {
      std::size_t j = static_cast<std::size_t>(Uniform(i));
      std::swap(v[i - 1], v[j]);
    }
  }

  const State& state() const { return s_; }

  friend bool operator==(const Rng& a, const Rng& b) { return a.s_ == b.s_; }

 private:
  Rng() = default;
  State s_;
};

}  // namespace umwelt::world

#endif  // UMWELT_WORLD_RNG_H_
