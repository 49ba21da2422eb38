#include "server/record/log_writer.h"

#include <algorithm>

#include "server/record/crc32c.h"

namespace umwelt::record::log {

Writer::Writer(Sink* dest, uint64_t dest_length)
    : dest_(dest),
      block_offset_(dest_length % kBlockSize),
      offset_(dest_length) {}

void Writer::EmitPhysical(RecordType type, absl::string_view fragment) {
  const char type_byte = static_cast<char>(type);
  uint32_t crc = crc32c::Extend(0, absl::string_view(&type_byte, 1));
  crc = crc32c::Mask(crc32c::Extend(crc, fragment));
  char header[kHeaderSize];
  for (int i = 0; i < 4; ++i) header[i] = static_cast<char>(crc >> (8 * i));
  header[4] = static_cast<char>(fragment.size() & 0xff);
  header[5] = static_cast<char>(fragment.size() >> 8);
  header[6] = type_byte;
  pending_.append(header, kHeaderSize);
  pending_.append(fragment.data(), fragment.size());
  block_offset_ += kHeaderSize + fragment.size();
}

absl::Status Writer::AddRecord(absl::string_view payload) {
  pending_.clear();
  bool begin = true;
  // An empty payload still makes one (empty) FULL record.
  do {
    const size_t left = kBlockSize - block_offset_;
    if (left < kHeaderSize) {
      // Too small for a header: zero-fill and start the next block.
      pending_.append(left, '\0');
      block_offset_ = 0;
    }
    const size_t avail = kBlockSize - block_offset_ - kHeaderSize;
    const size_t n = std::min(avail, payload.size());
    const bool end = n == payload.size();
    const RecordType type = begin && end ? kFullType
                            : begin      ? kFirstType
                            : end        ? kLastType
                                         : kMiddleType;
    EmitPhysical(type, payload.substr(0, n));
    payload.remove_prefix(n);
    begin = false;
    if (block_offset_ == kBlockSize) block_offset_ = 0;
  } while (!payload.empty());
  if (auto s = dest_->Append(pending_); !s.ok()) return s;
  offset_ += pending_.size();
  return absl::OkStatus();
}

}  // namespace umwelt::record::log
