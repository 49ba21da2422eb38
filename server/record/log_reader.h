// Reads the logical records of the recording framing (log_format.h) from
// a Source, in order, checking every checksum.
//
// The end of the data:
//   - A file that ends inside a physical record, or after a FIRST without
//     its LAST, is a torn tail (a writer killed mid-record): reading stops
//     at the last whole record and torn_tail() says where, as a warning.
//   - Anything wrong before the end (a checksum mismatch, a length running
//     past its block, an unknown type, a fragment out of order) is
//     corruption. kStrict stops there with a DATA_LOSS status naming the
//     byte offset; kSalvage notes it in skipped() and resumes at the next
//     physical record whose checksum holds and that starts a record.
//
// Not thread-safe; the source must outlive the reader.
#ifndef UMWELT_SERVER_RECORD_LOG_READER_H_
#define UMWELT_SERVER_RECORD_LOG_READER_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "server/record/file.h"
#include "server/record/log_format.h"

namespace umwelt::record::log {

class Reader {
 public:
  enum class Mode { kStrict, kSalvage };

  // Where a torn tail begins and how many bytes follow the last whole
  // record.
  struct TornTail {
    uint64_t offset = 0;
    uint64_t bytes = 0;
  };
  // A damaged range that kSalvage skipped.
  struct Skipped {
    uint64_t offset = 0;
    uint64_t bytes = 0;
    std::string reason;
  };

  Reader(Source* source, Mode mode);
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  // Reads the next logical record into `*record` and its byte offset (of
  // its first header) into `*offset`. False at the end of the data, and
  // in kStrict at the first corruption or read error: see status().
  bool ReadRecord(std::string* record, uint64_t* offset);

  // OK, or why reading stopped early: DATA_LOSS "byte offset N: …" for
  // corruption (kStrict), or the source's error.
  const absl::Status& status() const { return status_; }
  const std::optional<TornTail>& torn_tail() const { return torn_tail_; }
  const std::vector<Skipped>& skipped() const { return skipped_; }
  // The offset just past the last record read.
  uint64_t end_of_last_record() const { return last_end_; }

 private:
  enum Physical { kRecord, kEof, kTorn, kBad };
  // Reads the next physical record at pos_; kBad (corruption) sets
  // bad_reason_, kTorn is an incomplete record at the end of the data.
  Physical ReadPhysical(unsigned char* type, absl::string_view* fragment,
                        uint64_t* offset);
  // Refills the block buffer; false at the end of the data.
  bool NextBlock();
  // kSalvage: moves pos_ to the next plausible physical record that starts
  // a logical one, recording what was skipped from `from`.
  void Resync(uint64_t from, const std::string& reason);
  bool HeaderPlausible(size_t pos) const;

  // The parts of ReadRecord. A logical record being put together from its
  // fragments: open from its FIRST until its LAST.
  struct Partial {
    bool open = false;
    uint64_t offset = 0;  // of its FIRST
  };
  // What ReadRecord does after a physical record: read the next one, or
  // return true (a record was read) or false (see status()).
  enum Next { kReadOn, kRecordRead, kStop };
  // kStrict's end: DATA_LOSS at byte offset `at`.
  Next Fail(uint64_t at, const std::string& reason);
  // At the end of the data (kEof or kTorn at `at`): notes a torn tail, an
  // open record's or a torn physical one's.
  void EndOfData(Physical p, const Partial& partial, uint64_t at);
  // A corrupt physical record at `at`: kStrict fails; kSalvage resyncs and
  // drops the open record, counting it as skipped.
  Next SkipBad(uint64_t at, Partial* partial, std::string* record);
  // A FULL (the whole record) or a FIRST (opens one); an open record
  // before it lacks its LAST.
  Next StartRecord(unsigned char type, absl::string_view fragment, uint64_t at,
                   Partial* partial, std::string* record, uint64_t* offset);
  // A MIDDLE or a LAST (closes the open record); without an open record
  // it is out of order.
  Next ContinueRecord(unsigned char type, absl::string_view fragment,
                      uint64_t at, const Partial& partial, std::string* record,
                      uint64_t* offset);

  Source* const source_;
  const Mode mode_;
  std::unique_ptr<char[]> scratch_;
  absl::string_view block_;   // the current block's bytes
  uint64_t block_start_ = 0;  // file offset of block_
  size_t pos_ = 0;            // position in block_
  bool eof_ = false;          // the current block is the last
  bool started_ = false;
  std::string bad_reason_;
  absl::Status status_;
  std::optional<TornTail> torn_tail_;
  std::vector<Skipped> skipped_;
  uint64_t last_end_ = 0;
};

}  // namespace umwelt::record::log

#endif  // UMWELT_SERVER_RECORD_LOG_READER_H_
