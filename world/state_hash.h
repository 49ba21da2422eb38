// The canonical state hash (World::StateHash) fed piece by piece, for code
// that holds a state in another form: a session's tick history works out
// the hash of each tick it holds only when a late watcher asks for it.
//
// Feed, in this order: the constructor's maze fingerprint, tick and number
// of bodies; AddBody for each body, by index; AddFoodCount and then
// AddFood for each food cell's index, ascending (or AddFood of a bitset);
// Finish with the RNG's state. The result equals World::StateHash of that
// state.
#ifndef UMWELT_WORLD_STATE_HASH_H_
#define UMWELT_WORLD_STATE_HASH_H_

#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "absl/types/span.h"
#include "world/rng.h"
#include "world/world.h"

namespace umwelt::world {

class StateHasher {
 public:
  StateHasher(uint64_t maze_fingerprint, uint64_t tick, uint64_t bodies) {
    U64(maze_fingerprint);
    U64(tick);
    U64(bodies);
  }
  void AddBody(const Body& body) {
    U8(body.active ? 1 : 0);
    Bytes(static_cast<uint32_t>(body.cell.x), 4);
    Bytes(static_cast<uint32_t>(body.cell.y), 4);
    U8(static_cast<uint8_t>(body.heading));
    U64(body.score.food);
    U64(body.score.bumps);
    U64(body.score.steps);
    U64(body.score.idles);
    uint64_t bits;
    std::memcpy(&bits, &body.score.reward, sizeof bits);
    U64(bits);
  }
  void AddFoodCount(uint64_t n) { U64(n); }
  void AddFood(int64_t index) { U64(static_cast<uint64_t>(index)); }
  // AddFoodCount and AddFood for food held as a bit per cell index (bit i
  // of word w is index 64 w + i) with `count` bits set.
  void AddFood(absl::Span<const uint64_t> bits, uint64_t count) {
    AddFoodCount(count);
    for (size_t w = 0; w < bits.size(); ++w) {
      for (uint64_t word = bits[w]; word != 0; word &= word - 1) {
        AddFood(static_cast<int64_t>(w * 64 + std::countr_zero(word)));
      }
    }
  }
  uint64_t Finish(const Rng::State& rng) {
    for (uint64_t word : rng) U64(word);
    return h_;
  }

 private:
  // FNV-1a 64, fed little-endian integers without building a buffer.
  //
  // FNV-1a's step is h = (h ^ byte) * prime, one serial multiply per byte.
  // A zero byte leaves the xor a no-op, so the zero high bytes of a small
  // value (counters, coordinates, cell indices) fold into one multiply by
  // a power of the prime: the same hash for a fraction of the work.
  static constexpr uint64_t kPrime = 0x100000001b3ULL;
  // kPowers[k] = kPrime^k mod 2^64.
  static constexpr std::array<uint64_t, 9> kPowers = [] {
    std::array<uint64_t, 9> powers{};
    powers[0] = 1;
    for (size_t k = 1; k < powers.size(); ++k) {
      powers[k] = powers[k - 1] * kPrime;
    }
    return powers;
  }();

  void U8(uint8_t b) {
    h_ ^= b;
    h_ *= kPrime;
  }
  void U64(uint64_t v) { Bytes(v, 8); }
  // The `width` low bytes of `v`, least significant first.
  void Bytes(uint64_t v, int width) {
    if (v == 0) {
      h_ *= kPowers[static_cast<size_t>(width)];
      return;
    }
    const int used = (std::bit_width(v) + 7) / 8;  // bytes up to the last 1
    for (int i = 0; i + 1 < used; ++i) {
      h_ ^= (v >> (8 * i)) & 0xff;
      h_ *= kPrime;
    }
    h_ ^= (v >> (8 * (used - 1))) & 0xff;
    h_ *= kPowers[static_cast<size_t>(width - used + 1)];
  }

  uint64_t h_ = 0xcbf29ce484222325ULL;
};

}  // namespace umwelt::world

#endif  // UMWELT_WORLD_STATE_HASH_H_
