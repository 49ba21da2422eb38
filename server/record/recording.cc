#include "server/record/recording.h"

#include <algorithm>
#include <cstring>

#include "absl/strings/ascii.h"
#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "google/protobuf/descriptor.h"
#include "google/protobuf/descriptor.pb.h"

namespace umwelt::record {
namespace {

void AddFile(const google::protobuf::FileDescriptor* file,
             google::protobuf::FileDescriptorSet* set,
             std::vector<std::string>* seen) {
  for (const auto& name : *seen) {
    if (name == file->name()) return;
  }
  for (int i = 0; i < file->dependency_count(); ++i) {
    AddFile(file->dependency(i), set, seen);
  }
  seen->push_back(file->name());
  file->CopyTo(set->add_file());
}

// Keeps the first bytes read, to tell "not a recording" from "a damaged
// recording" when the first record cannot be read.
class FirstBytesSource final : public Source {
 public:
  explicit FirstBytesSource(std::unique_ptr<Source> inner)
      : inner_(std::move(inner)) {}
  absl::StatusOr<absl::string_view> Read(size_t n, char* scratch) override {
    auto r = inner_->Read(n, scratch);
    if (r.ok() && first_.size() < kFirst) {
      first_.append(r->data(), std::min(r->size(), kFirst - first_.size()));
    }
    return r;
  }
  // Whether the file starts as a recording does: a record header, then
  // the magic.
  bool LooksLikeARecording() const {
    return first_.size() == kFirst &&
           std::memcmp(first_.data() + log::kHeaderSize, kMagic, kMagicSize) ==
               0;
  }

 private:
  static constexpr size_t kFirst = log::kHeaderSize + kMagicSize;
  std::unique_ptr<Source> inner_;
  std::string first_;
};

}  // namespace

const std::string& SchemaBytes() {
  static const std::string* bytes = [] {
    google::protobuf::FileDescriptorSet set;
    std::vector<std::string> seen;
    AddFile(v1::RecordingEntry::descriptor()->file(), &set, &seen);
    return new std::string(set.SerializeAsString());
  }();
  return *bytes;
}

std::string Preamble(uint32_t format_version) {
  std::string out(kMagic, kMagicSize);
  for (int i = 0; i < 4; ++i) {
    out.push_back(static_cast<char>((format_version >> (8 * i)) & 0xff));
  }
  out += SchemaBytes();
  return out;
}

absl::Status ValidateRecordingName(absl::string_view name) {
  if (name.empty()) {
    return absl::InvalidArgumentError(
        "recording name is empty; ListRecordings lists the names");
  }
  if (name.size() > 200) {
    return absl::InvalidArgumentError(absl::StrCat(
        "recording name has ", name.size(), " characters; at most 200"));
  }
  if (name[0] == '.') {
    return absl::InvalidArgumentError(
        absl::StrCat("recording name '", name,
                     "' starts with '.'; names are plain file "
                     "names in the record directory"));
  }
  for (char c : name) {
    if (!absl::ascii_isalnum(static_cast<unsigned char>(c)) && c != '-' &&
        c != '_' && c != '.') {
      return absl::InvalidArgumentError(absl::StrCat(
          "recording name '", absl::CHexEscape(name),
          "' holds a character other than letters, digits, '-', '_' and "
          "'.'; names are plain file names in the record directory"));
    }
  }
  if (!absl::EndsWith(name, kFileSuffix)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "recording name '", name, "' does not end in ", kFileSuffix));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<RecordingWriter>> RecordingWriter::Create(
    std::unique_ptr<Sink> sink, v1::RecordingHeader header) {
  std::unique_ptr<RecordingWriter> w(new RecordingWriter(std::move(sink)));
  if (auto s = w->log_.AddRecord(Preamble()); !s.ok()) return s;
  header.set_magic(std::string(kMagic, kMagicSize));
  header.set_format_version(kFormatVersion);
  if (auto s = w->AppendMessage(header); !s.ok()) return s;
  return w;
}

absl::Status RecordingWriter::AppendMessage(
    const google::protobuf::Message& message) {
  scratch_.clear();
  if (!message.SerializeToString(&scratch_)) {
    return absl::InternalError("a recording entry could not be serialized");
  }
  return log_.AddRecord(scratch_);
}

absl::Status RecordingWriter::Append(const v1::RecordingEntry& entry) {
  return AppendMessage(entry);
}

absl::Status RecordingWriter::AppendAsEntry(
    int field_number, const google::protobuf::Message& message) {
  // The wire form of an entry with one length-delimited field set: its
  // tag, the message's length (both varints), the message.
  auto varint = [this](uint64_t v) {
    while (v >= 0x80) {
      scratch_.push_back(static_cast<char>((v & 0x7f) | 0x80));
      v >>= 7;
    }
    scratch_.push_back(static_cast<char>(v));
  };
  scratch_.clear();
  varint((static_cast<uint64_t>(field_number) << 3) | 2);
  varint(message.ByteSizeLong());
  if (!message.AppendToString(&scratch_)) {
    return absl::InternalError("a recording entry could not be serialized");
  }
  return log_.AddRecord(scratch_);
}

RecordingReader::RecordingReader(std::unique_ptr<Source> source,
                                 ReadOptions options)
    : source_(std::make_unique<FirstBytesSource>(std::move(source))),
      options_(options),
      log_(source_.get(), options.salvage ? log::Reader::Mode::kSalvage
                                          : log::Reader::Mode::kStrict) {}

absl::StatusOr<std::unique_ptr<RecordingReader>> RecordingReader::OpenFile(
    const std::string& path, ReadOptions options) {
  auto source = OpenSourceFile(path);
  if (!source.ok()) return source.status();
  auto reader = Open(*std::move(source), options);
  if (!reader.ok()) {
    return absl::Status(reader.status().code(),
                        absl::StrCat(path, ": ", reader.status().message()));
  }
  return reader;
}

absl::StatusOr<std::unique_ptr<RecordingReader>> RecordingReader::Open(
    std::unique_ptr<Source> source, ReadOptions options) {
  std::unique_ptr<RecordingReader> r(
      new RecordingReader(std::move(source), options));
  uint64_t offset = 0;
  // The preamble is never salvaged: without it nothing can be trusted.
  if (!r->log_.ReadRecord(&r->record_, &offset) || offset != 0) {
    if (!static_cast<const FirstBytesSource&>(*r->source_)
             .LooksLikeARecording()) {
      return absl::InvalidArgumentError(
          "not an Umwelt recording: it does not start with a record holding "
          "the magic \"UMWELTRC\"");
    }
    if (!r->log_.status().ok()) return r->log_.status();
    if (r->log_.torn_tail()) {
      return absl::DataLossError(
          "the file ends inside its first record (the preamble): nothing "
          "was recorded");
    }
    if (offset != 0 && !r->record_.empty()) {
      return absl::DataLossError(absl::StrCat(
          "byte offset 0: the preamble is damaged (the first good record is "
          "at byte offset ",
          offset, ")"));
    }
    return absl::InvalidArgumentError(
        "not an Umwelt recording: the file holds no records");
  }
  const std::string& pre = r->record_;
  if (pre.size() < kMagicSize + 4 ||
      std::memcmp(pre.data(), kMagic, kMagicSize) != 0) {
    return absl::InvalidArgumentError(
        "not an Umwelt recording: the first record does not start with the "
        "magic \"UMWELTRC\"");
  }
  uint32_t version = 0;
  for (int i = 0; i < 4; ++i) {
    version |= uint32_t{static_cast<unsigned char>(pre[kMagicSize + i])}
               << (8 * i);
  }
  if (version > kFormatVersion) {
    return absl::FailedPreconditionError(
        absl::StrCat("the recording has format version ", version,
                     ", newer than the newest this program reads (",
                     kFormatVersion, "); read it with a newer umwelt"));
  }
  if (version == 0) {
    return absl::InvalidArgumentError(
        "not an Umwelt recording: format version 0");
  }
  r->format_version_ = version;
  r->schema_ = pre.substr(kMagicSize + 4);
  if (!r->log_.ReadRecord(&r->record_, &offset)) {
    if (!r->log_.status().ok()) return r->log_.status();
    return absl::DataLossError(
        absl::StrCat("the file ends before its header (byte offset ",
                     r->log_.end_of_last_record(), ")"));
  }
  if (!r->header_.ParseFromString(r->record_)) {
    return absl::DataLossError(absl::StrCat("byte offset ", offset,
                                            ": the header does not parse as a "
                                            "umwelt.v1.RecordingHeader"));
  }
  if (r->header_.magic() != std::string(kMagic, kMagicSize) ||
      r->header_.format_version() != version) {
    return absl::DataLossError(absl::StrCat(
        "byte offset ", offset,
        ": the header's magic or format version disagrees with the "
        "preamble"));
  }
  return r;
}

bool RecordingReader::Next(v1::RecordingEntry* entry, uint64_t* offset) {
  if (!status_.ok()) return false;
  while (true) {
    uint64_t at = 0;
    if (!log_.ReadRecord(&record_, &at)) {
      status_ = log_.status();
      return false;
    }
    if (entry->ParseFromString(record_) &&
        entry->entry_case() != v1::RecordingEntry::ENTRY_NOT_SET) {
      if (offset != nullptr) *offset = at;
      return true;
    }
    const std::string what = absl::StrCat(
        "byte offset ", at, ": a record of ", record_.size(),
        " bytes with a good checksum is not a umwelt.v1.RecordingEntry");
    if (!options_.salvage) {
      status_ = absl::DataLossError(what);
      return false;
    }
    bad_entries_.push_back(what);
  }
}

std::optional<std::string> RecordingReader::warning() const {
  const auto& torn = log_.torn_tail();
  if (!torn) return std::nullopt;
  return absl::StrCat(
      "the file ends inside a record at byte offset ", torn->offset, " (",
      torn->bytes,
      " bytes after the last whole record, as a writer killed mid-write "
      "leaves it); read up to there");
}

std::vector<std::string> RecordingReader::skipped() const {
  std::vector<std::string> out;
  for (const auto& s : log_.skipped()) {
    out.push_back(absl::StrCat("skipped bytes ", s.offset, " to ",
                               s.offset + s.bytes, ": ", s.reason));
  }
  out.insert(out.end(), bad_entries_.begin(), bad_entries_.end());
  return out;
}

}  // namespace umwelt::record
