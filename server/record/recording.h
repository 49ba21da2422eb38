// Recording files: the preamble (magic, format version, the schema), the
// RecordingHeader, then RecordingEntry messages, in the framing of
// log_format.h. proto/umwelt/v1/recording.proto documents the format.
//
//   auto reader = RecordingReader::OpenFile(path);
//   if (!reader.ok()) return reader.status();   // unreadable: exit 2
//   v1::RecordingEntry entry;
//   while ((*reader)->Next(&entry)) { … }
//   if (!(*reader)->status().ok()) …              // corruption mid-file
//   if ((*reader)->warning()) …                   // torn tail
//
// Writers and readers are used by one thread at a time.
#ifndef UMWELT_SERVER_RECORD_RECORDING_H_
#define UMWELT_SERVER_RECORD_RECORDING_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "server/record/file.h"
#include "server/record/log_reader.h"
#include "server/record/log_writer.h"
#include "umwelt/v1/recording.pb.h"

namespace umwelt::record {

inline constexpr char kMagic[] = "UMWELTRC";  // 8 bytes in the file
inline constexpr size_t kMagicSize = 8;
inline constexpr uint32_t kFormatVersion = 1;
inline constexpr char kFileSuffix[] = ".umwrec";

// The serialized google.protobuf.FileDescriptorSet of recording.proto and
// every file it imports (dependencies first), as the preamble holds it.
const std::string& SchemaBytes();

// The preamble's bytes for `format_version` (tests write newer ones).
std::string Preamble(uint32_t format_version = kFormatVersion);

// Whether `name` may name a recording file in a record directory: letters,
// digits, '-', '_', '.', not starting with '.', ending in ".umwrec", at
// most 200 characters. INVALID_ARGUMENT saying what is wrong otherwise.
absl::Status ValidateRecordingName(absl::string_view name);

class RecordingWriter {
 public:
  // Writes the preamble and `header` (magic and format_version filled in).
  static absl::StatusOr<std::unique_ptr<RecordingWriter>> Create(
      std::unique_ptr<Sink> sink, v1::RecordingHeader header);

  absl::Status Append(const v1::RecordingEntry& entry);
  // Appends the entry holding just `tick` (or `keyframe`), as Append would,
  // without copying the message into an entry first.
  absl::Status AppendTick(const v1::Tick& tick) {
    return AppendAsEntry(v1::RecordingEntry::kTickFieldNumber, tick);
  }
  absl::Status AppendKeyframe(const v1::Keyframe& keyframe) {
    return AppendAsEntry(v1::RecordingEntry::kKeyframeFieldNumber, keyframe);
  }
  // Hands buffered bytes to the operating system.
  absl::Status Flush() { return sink_->Flush(); }
  // Flush, and on the disk (Sink::Sync).
  absl::Status Sync() { return sink_->Sync(); }
  uint64_t bytes_written() const { return log_.offset(); }

 private:
  explicit RecordingWriter(std::unique_ptr<Sink> sink)
      : sink_(std::move(sink)), log_(sink_.get()) {}
  absl::Status AppendMessage(const google::protobuf::Message& message);
  absl::Status AppendAsEntry(int field_number,
                             const google::protobuf::Message& message);

  std::unique_ptr<Sink> sink_;
  log::Writer log_;
  std::string scratch_;
};

struct ReadOptions {
  // Skip damaged ranges instead of stopping at the first.
  bool salvage = false;
};

class RecordingReader {
 public:
  // Reads the preamble and the header. Errors: INVALID_ARGUMENT "not an
  // Umwelt recording" (no records, or another magic), FAILED_PRECONDITION
  // for a newer format version (naming both versions), DATA_LOSS naming
  // the byte offset for a damaged preamble or header, and the source's
  // errors.
  static absl::StatusOr<std::unique_ptr<RecordingReader>> Open(
      std::unique_ptr<Source> source, ReadOptions options = {});
  static absl::StatusOr<std::unique_ptr<RecordingReader>> OpenFile(
      const std::string& path, ReadOptions options = {});

  const v1::RecordingHeader& header() const { return header_; }
  uint32_t format_version() const { return format_version_; }
  // The serialized FileDescriptorSet from the preamble.
  const std::string& schema() const { return schema_; }

  // The next entry and its byte offset. False at the end, or at an error
  // (status()): corruption mid-file, or an entry that does not parse
  // (DATA_LOSS naming its offset; skipped when salvaging).
  bool Next(v1::RecordingEntry* entry, uint64_t* offset = nullptr);
  const absl::Status& status() const { return status_; }
  // Set once the end is reached if the file ended in the middle of a
  // record: "the file ends inside a record at byte offset N (M bytes after
  // the last whole record, probably a writer killed mid-write); read up to
  // there".
  std::optional<std::string> warning() const;
  // Salvage: what was skipped, one sentence per range.
  std::vector<std::string> skipped() const;

 private:
  RecordingReader(std::unique_ptr<Source> source, ReadOptions options);

  std::unique_ptr<Source> source_;
  const ReadOptions options_;
  log::Reader log_;
  v1::RecordingHeader header_;
  uint32_t format_version_ = 0;
  std::string schema_;
  std::string record_;
  absl::Status status_;
  std::vector<std::string> bad_entries_;
};

}  // namespace umwelt::record

#endif  // UMWELT_SERVER_RECORD_RECORDING_H_
