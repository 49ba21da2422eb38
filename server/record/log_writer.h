// Appends logical records to a Sink in the recording framing
// (log_format.h). Each AddRecord hands the sink one contiguous piece, so a
// process killed between two calls leaves whole records behind.
//
// Not thread-safe; the sink must outlive the writer.
#ifndef UMWELT_SERVER_RECORD_LOG_WRITER_H_
#define UMWELT_SERVER_RECORD_LOG_WRITER_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "server/record/file.h"
#include "server/record/log_format.h"

namespace umwelt::record::log {

class Writer {
 public:
  // `dest` holds `dest_length` bytes already (0 for a new file).
  explicit Writer(Sink* dest, uint64_t dest_length = 0);
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // Appends one logical record (any length, empty included).
  absl::Status AddRecord(absl::string_view payload);
  // Bytes in the file after the last record.
  uint64_t offset() const { return offset_; }

 private:
  void EmitPhysical(RecordType type, absl::string_view fragment);

  Sink* const dest_;
  size_t block_offset_;  // position in the current block
  uint64_t offset_;
  std::string pending_;  // the record being framed
};

}  // namespace umwelt::record::log

#endif  // UMWELT_SERVER_RECORD_LOG_WRITER_H_
