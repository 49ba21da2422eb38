#include "world/rng.h"

namespace umwelt::world {
namespace {

__extension__ typedef unsigned __int128 Uint128;

constexpr uint64_t kGoldenGamma = 0x9e3779b97f4a7c15ULL;
constexpr uint64_t kStreamMultiplier = 0xd1b54a32d192ed03ULL;

inline uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

}  // namespace

uint64_t SplitMix64(uint64_t& state) {
  state += kGoldenGamma;
  uint64_t z = state;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

uint64_t DeriveSeed(uint64_t base, uint64_t stream) {
  uint64_t s = base ^ (stream * kStreamMultiplier);
  s = SplitMix64(s);
  return SplitMix64(s);
}

Rng::Rng(uint64_t seed) {
  uint64_t s = seed;
  for (uint64_t& word : s_) word = SplitMix64(s);
}

Rng Rng::FromState(const State& state) {
  if (state == State{}) return Rng(0);
  Rng rng;
  rng.s_ = state;
  return rng;
}

uint64_t Rng::Next() {
  const uint64_t result = Rotl(s_[1] * 5, 7) * 9;
  const uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = Rotl(s_[3], 45);
  return result;
}

uint64_t Rng::Uniform(uint64_t n) {
  if (n == 0) return 0;
  Uint128 m = static_cast<Uint128>(Next()) * n;
  uint64_t low = static_cast<uint64_t>(m);
  if (low < n) {
    // (2^64 - n) mod n, computed in 64 bits as (-n) mod n.
    const uint64_t threshold = (0 - n) % n;
    while (low < threshold) {
      m = static_cast<Uint128>(Next()) * n;
      low = static_cast<uint64_t>(m);
    }
  }
  return static_cast<uint64_t>(m >> 64);
}

double Rng::UniformReal() {
  return static_cast<double>(Next() >> 11) * 0x1.0p-53;
}

bool Rng::Bernoulli(double p) { return UniformReal() < p; }

}  // namespace umwelt::world
