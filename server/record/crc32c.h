// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), the checksum of
// the recording format, and LevelDB's masking of stored checksums. Pure
// functions; safe from any thread.
#ifndef UMWELT_SERVER_RECORD_CRC32C_H_
#define UMWELT_SERVER_RECORD_CRC32C_H_

#include <cstddef>
#include <cstdint>

#include "absl/strings/string_view.h"

namespace umwelt::record::crc32c {

// The CRC-32C of `data` continued from `crc` (the CRC of what came
// before; 0 to start). Extend(0, "123456789") == 0xE3069283. Uses the
// CPU's CRC-32C instruction where it has one (SSE4.2 on x86-64).
uint32_t Extend(uint32_t crc, absl::string_view data);
// The same from a table, a byte at a time: what Extend falls back to.
uint32_t ExtendPortable(uint32_t crc, absl::string_view data);
// Whether Extend uses the CPU's instruction.
bool Accelerated();
inline uint32_t Value(absl::string_view data) { return Extend(0, data); }

// A CRC stored next to the data it covers is masked, so that the CRC of a
// string holding CRCs is not trivially related to them.
inline constexpr uint32_t kMaskDelta = 0xa282ead8u;
inline uint32_t Mask(uint32_t crc) {
  return ((crc >> 15) | (crc << 17)) + kMaskDelta;
}
inline uint32_t Unmask(uint32_t masked) {
  const uint32_t rot = masked - kMaskDelta;
  return (rot >> 17) | (rot << 15);
}

}  // namespace umwelt::record::crc32c

#endif  // UMWELT_SERVER_RECORD_CRC32C_H_
