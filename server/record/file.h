// Where recordings are read from and written to: a byte Source and a byte
// Sink, with implementations over POSIX files and in-memory strings (for
// tests and fuzzing). An object is used by one thread at a time.
#ifndef UMWELT_SERVER_RECORD_FILE_H_
#define UMWELT_SERVER_RECORD_FILE_H_

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace umwelt::record {

// Bytes read in order.
class Source {
 public:
  virtual ~Source() = default;
  // Reads up to `n` bytes into `scratch`; fewer only at the end of the
  // data. The result points into `scratch` (or the source's own memory)
  // and stays valid until the next call.
  virtual absl::StatusOr<absl::string_view> Read(size_t n, char* scratch) = 0;
};

// Bytes appended in order.
class Sink {
 public:
  virtual ~Sink() = default;
  // Appends; the bytes may be held in memory until Flush().
  virtual absl::Status Append(absl::string_view data) = 0;
  // Hands what is held to the operating system (which keeps it if the
  // process is killed; no fsync).
  virtual absl::Status Flush() = 0;
  // Flushes, then asks the operating system to put the bytes on the disk
  // (fdatasync for files: they then survive a power loss). The default is
  // Flush(): in-memory sinks have no disk.
  virtual absl::Status Sync() { return Flush(); }
};

// A file opened for reading: NOT_FOUND, PERMISSION_DENIED or another code
// naming the path.
absl::StatusOr<std::unique_ptr<Source>> OpenSourceFile(const std::string& path);
// A new file, created exclusively: ALREADY_EXISTS when it exists.
absl::StatusOr<std::unique_ptr<Sink>> CreateSinkFile(const std::string& path);

// Reads a string (which must outlive the source).
class StringSource final : public Source {
 public:
  explicit StringSource(absl::string_view data) : data_(data) {}
  absl::StatusOr<absl::string_view> Read(size_t n, char* scratch) override;

 private:
  absl::string_view data_;
};

// Appends to a string (which must outlive the sink).
class StringSink final : public Sink {
 public:
  explicit StringSink(std::string* out) : out_(out) {}
  absl::Status Append(absl::string_view data) override {
    out_->append(data.data(), data.size());
    return absl::OkStatus();
  }
  absl::Status Flush() override { return absl::OkStatus(); }

 private:
  std::string* out_;
};

}  // namespace umwelt::record

#endif  // UMWELT_SERVER_RECORD_FILE_H_
