#include "server/record/log_reader.h"

#include "absl/strings/str_cat.h"
#include "server/record/crc32c.h"

namespace umwelt::record::log {
namespace {

uint32_t DecodeFixed32(const char* p) {
  const auto* u = reinterpret_cast<const unsigned char*>(p);
  return uint32_t{u[0]} | (uint32_t{u[1]} << 8) | (uint32_t{u[2]} << 16) |
         (uint32_t{u[3]} << 24);
}

const char* TypeName(unsigned char type) {
  switch (type) {
    case kFullType:
      return "FULL";
    case kFirstType:
      return "FIRST";
    case kMiddleType:
      return "MIDDLE";
    case kLastType:
      return "LAST";
    default:
      return "unknown";
  }
}

}  // namespace

Reader::Reader(Source* source, Mode mode)
    : source_(source), mode_(mode), scratch_(new char[kBlockSize]) {}

bool Reader::NextBlock() {
  if (started_ && eof_) return false;
  block_start_ += block_.size();
  pos_ = 0;
  started_ = true;
  auto read = source_->Read(kBlockSize, scratch_.get());
  if (!read.ok()) {
    status_ = read.status();
    block_ = {};
    eof_ = true;
    return false;
  }
  block_ = absl::string_view(read->data(), read->size());
  eof_ = block_.size() < kBlockSize;
  return !block_.empty();
}

bool Reader::HeaderPlausible(size_t p) const {
  if (p + kHeaderSize > block_.size()) return false;
  const char* h = block_.data() + p;
  const size_t length =
      static_cast<unsigned char>(h[4]) |
      (static_cast<size_t>(static_cast<unsigned char>(h[5])) << 8);
  const unsigned char type = static_cast<unsigned char>(h[6]);
  if (type != kFullType && type != kFirstType) return false;
  if (p + kHeaderSize + length > block_.size()) return false;
  const uint32_t expected = crc32c::Unmask(DecodeFixed32(h));
  return crc32c::Value(absl::string_view(h + 6, 1 + length)) == expected;
}

Reader::Physical Reader::ReadPhysical(unsigned char* type,
                                      absl::string_view* fragment,
                                      uint64_t* offset) {
  while (true) {
    if (!started_ && !NextBlock()) return kEof;
    const size_t left = block_.size() - pos_;
    if (left < kHeaderSize) {
      if (eof_) {
        *offset = block_start_ + pos_;
        return left == 0 ? kEof : kTorn;
      }
      if (!NextBlock()) return kEof;
      continue;
    }
    const char* h = block_.data() + pos_;
    *offset = block_start_ + pos_;
    const size_t length =
        static_cast<unsigned char>(h[4]) |
        (static_cast<size_t>(static_cast<unsigned char>(h[5])) << 8);
    *type = static_cast<unsigned char>(h[6]);
    if (kHeaderSize + length > left) {
      if (eof_) return kTorn;  // the file ends inside this record
      bad_reason_ = absl::StrCat("record length ", length,
                                 " runs past the end of its block (",
                                 left - kHeaderSize, " bytes left)");
      return kBad;
    }
    if (*type == kZeroType || *type > kMaxRecordType) {
      bad_reason_ = absl::StrCat("unknown record type ", int{*type});
      return kBad;
    }
    const uint32_t expected = crc32c::Unmask(DecodeFixed32(h));
    if (crc32c::Value(absl::string_view(h + 6, 1 + length)) != expected) {
      bad_reason_ = "checksum mismatch";
      return kBad;
    }
    *fragment = absl::string_view(h + kHeaderSize, length);
    pos_ += kHeaderSize + length;
    return kRecord;
  }
}

void Reader::Resync(uint64_t from, const std::string& reason) {
  size_t p = pos_ + 1;
  while (true) {
    for (; p + kHeaderSize <= block_.size(); ++p) {
      if (HeaderPlausible(p)) {
        skipped_.push_back({from, block_start_ + p - from, reason});
        pos_ = p;
        return;
      }
    }
    if (!NextBlock()) {
      const uint64_t end = block_start_ + block_.size();
      pos_ = block_.size();
      skipped_.push_back({from, end - from, reason});
      return;
    }
    p = 0;
  }
}

bool Reader::ReadRecord(std::string* record, uint64_t* offset) {
  record->clear();
  if (!status_.ok()) return false;
  Partial partial;
  while (true) {
    unsigned char type = 0;
    absl::string_view fragment;
    uint64_t at = 0;
    const Physical p = ReadPhysical(&type, &fragment, &at);
    if (!status_.ok()) return false;  // a read error
    if (p == kEof || p == kTorn) {
      EndOfData(p, partial, at);
      return false;
    }
    Next next = kReadOn;
    if (p == kBad) {
      next = SkipBad(at, &partial, record);
    } else {
      switch (type) {
        case kFullType:
        case kFirstType:
          next = StartRecord(type, fragment, at, &partial, record, offset);
          break;
        case kMiddleType:
        case kLastType:
          next = ContinueRecord(type, fragment, at, partial, record, offset);
          break;
      }
    }
    if (next != kReadOn) return next == kRecordRead;
  }
}

Reader::Next Reader::Fail(uint64_t at, const std::string& reason) {
  status_ = absl::DataLossError(absl::StrCat(
      "byte offset ", at, ": ", reason,
      " (the file is damaged here; --salvage skips to the next good "
      "record)"));
  return kStop;
}

void Reader::EndOfData(Physical p, const Partial& partial, uint64_t at) {
  const uint64_t end = block_start_ + block_.size();
  if (partial.open || p == kTorn) {
    const uint64_t start = partial.open ? partial.offset : at;
    torn_tail_ = TornTail{start, end - start};
  }
  pos_ = block_.size();
}

Reader::Next Reader::SkipBad(uint64_t at, Partial* partial,
                             std::string* record) {
  const uint64_t from = partial->open ? partial->offset : at;
  std::string reason = bad_reason_;
  if (partial->open) {
    reason = absl::StrCat(reason, " at byte offset ", at,
                          ", inside the record starting here");
  }
  if (mode_ == Mode::kStrict) return Fail(from, reason);
  Resync(at, bad_reason_);
  if (partial->open) {
    skipped_.back().bytes += skipped_.back().offset - from;
    skipped_.back().offset = from;
  }
  partial->open = false;
  record->clear();
  return kReadOn;
}

Reader::Next Reader::StartRecord(unsigned char type, absl::string_view fragment,
                                 uint64_t at, Partial* partial,
                                 std::string* record, uint64_t* offset) {
  if (partial->open) {
    const std::string reason = absl::StrCat(
        "the record starting here has no LAST fragment (a ", TypeName(type),
        " fragment follows at byte offset ", at, ")");
    if (mode_ == Mode::kStrict) return Fail(partial->offset, reason);
    skipped_.push_back({partial->offset, at - partial->offset, reason});
  }
  if (type == kFullType) {
    record->assign(fragment.data(), fragment.size());
    *offset = at;
    last_end_ = block_start_ + pos_;
    return kRecordRead;
  }
  partial->open = true;
  partial->offset = at;
  record->assign(fragment.data(), fragment.size());
  return kReadOn;
}

Reader::Next Reader::ContinueRecord(unsigned char type,
                                    absl::string_view fragment, uint64_t at,
                                    const Partial& partial, std::string* record,
                                    uint64_t* offset) {
  if (!partial.open) {
    const std::string reason = absl::StrCat(
        "a ", TypeName(type), " fragment without a FIRST before it");
    if (mode_ == Mode::kStrict) return Fail(at, reason);
    skipped_.push_back({at, kHeaderSize + fragment.size(), reason});
    return kReadOn;
  }
  record->append(fragment.data(), fragment.size());
  if (type == kLastType) {
    *offset = partial.offset;
    last_end_ = block_start_ + pos_;
    return kRecordRead;
  }
  return kReadOn;
}

}  // namespace umwelt::record::log
