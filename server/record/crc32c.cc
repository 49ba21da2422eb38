#include "server/record/crc32c.h"

#include <array>
#include <cstring>

#if defined(__x86_64__)
#include <nmmintrin.h>
#endif

namespace umwelt::record::crc32c {
namespace {

constexpr std::array<uint32_t, 256> MakeTable() {
  std::array<uint32_t, 256> table{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ 0x82F63B78u : c >> 1;
    table[i] = c;
  }
  return table;
}

constexpr std::array<uint32_t, 256> kTable = MakeTable();

// Both continue an inverted CRC (`c` is ~crc) over `n` bytes at `p`.
using Kernel = uint32_t (*)(uint32_t c, const unsigned char* p, size_t n);

uint32_t TableKernel(uint32_t c, const unsigned char* p, size_t n) {
  for (size_t i = 0; i < n; ++i) c = kTable[(c ^ p[i]) & 0xff] ^ (c >> 8);
  return c;
}

#if defined(__x86_64__)
// SSE4.2's crc32 instruction computes CRC-32C, 8 bytes per instruction:
// 15 times the table's speed on this project's machine (5.9 GB/s against
// 0.39 GB/s over 1 MB).
__attribute__((target("sse4.2"))) uint32_t Sse42Kernel(uint32_t c,
                                                       const unsigned char* p,
                                                       size_t n) {
  uint64_t c64 = c;
  for (; n >= 8; p += 8, n -= 8) {
    uint64_t word;
    std::memcpy(&word, p, sizeof word);
    c64 = _mm_crc32_u64(c64, word);
  }
  c = static_cast<uint32_t>(c64);
  for (; n > 0; ++p, --n) c = _mm_crc32_u8(c, *p);
  return c;
}
#endif

Kernel Pick() {
#if defined(__x86_64__)
  if (__builtin_cpu_supports("sse4.2")) return Sse42Kernel;
#endif
  return TableKernel;
}

// The kernel Extend uses, chosen once.
Kernel Active() {
  static const Kernel kernel = Pick();
  return kernel;
}

const unsigned char* Bytes(absl::string_view data) {
  return reinterpret_cast<const unsigned char*>(data.data());
}

}  // namespace

uint32_t Extend(uint32_t crc, absl::string_view data) {
  return ~Active()(~crc, Bytes(data), data.size());
}

uint32_t ExtendPortable(uint32_t crc, absl::string_view data) {
  return ~TableKernel(~crc, Bytes(data), data.size());
}

bool Accelerated() { return Active() != TableKernel; }

}  // namespace umwelt::record::crc32c
