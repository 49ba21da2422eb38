// The framing of a recording file (LevelDB's log format): 32 KiB blocks of
// physical records, each a 7-byte header — masked CRC-32C of type and
// payload (4 bytes, little-endian), payload length (2 bytes,
// little-endian), type (1 byte) — and its payload. A logical record is a
// FULL physical record or a FIRST, MIDDLE…, LAST run. See
// proto/umwelt/v1/recording.proto and docs/recordings.md.
#ifndef UMWELT_SERVER_RECORD_LOG_FORMAT_H_
#define UMWELT_SERVER_RECORD_LOG_FORMAT_H_

#include <cstddef>

namespace umwelt::record::log {

enum RecordType : unsigned char {
  kZeroType = 0,  // never written; seen only in damaged files
  kFullType = 1,
  kFirstType = 2,
  kMiddleType = 3,
  kLastType = 4,
};
inline constexpr unsigned char kMaxRecordType = kLastType;

inline constexpr size_t kBlockSize = 32768;
// checksum (4), length (2), type (1)
inline constexpr size_t kHeaderSize = 4 + 2 + 1;

}  // namespace umwelt::record::log

#endif  // UMWELT_SERVER_RECORD_LOG_FORMAT_H_
