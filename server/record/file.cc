#include "server/record/file.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "absl/strings/str_cat.h"

namespace umwelt::record {
namespace {

absl::Status ErrnoError(int err, absl::string_view what,
                        const std::string& path) {
  const std::string message =
      absl::StrCat("cannot ", what, " ", path, ": ", std::strerror(err));
  switch (err) {
    case ENOENT:
      return absl::NotFoundError(message);
    case EACCES:
    case EPERM:
      return absl::PermissionDeniedError(message);
    case EEXIST:
      return absl::AlreadyExistsError(message);
    case ENOSPC:
    case EDQUOT:
      return absl::ResourceExhaustedError(message);
    default:
      return absl::UnavailableError(message);
  }
}

class PosixSource final : public Source {
 public:
  PosixSource(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}
  ~PosixSource() override { close(fd_); }
  absl::StatusOr<absl::string_view> Read(size_t n, char* scratch) override {
    size_t got = 0;
    while (got < n) {
      const ssize_t r = read(fd_, scratch + got, n - got);
      if (r < 0) {
        if (errno == EINTR) continue;
        return ErrnoError(errno, "read", path_);
      }
      if (r == 0) break;
      got += static_cast<size_t>(r);
    }
    return absl::string_view(scratch, got);
  }

 private:
  const int fd_;
  const std::string path_;
};

class PosixSink final : public Sink {
 public:
  PosixSink(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}
  ~PosixSink() override {
    (void)Flush();
    close(fd_);
  }
  absl::Status Append(absl::string_view data) override {
    buffer_.append(data.data(), data.size());
    if (buffer_.size() >= (1 << 16)) return Flush();
    return absl::OkStatus();
  }
  absl::Status Flush() override {
    size_t done = 0;
    while (done < buffer_.size()) {
      const ssize_t w =
          write(fd_, buffer_.data() + done, buffer_.size() - done);
      if (w < 0) {
        if (errno == EINTR) continue;
        const int err = errno;
        buffer_.erase(0, done);
        return ErrnoError(err, "write", path_);
      }
      done += static_cast<size_t>(w);
    }
    buffer_.clear();
    return absl::OkStatus();
  }
  absl::Status Sync() override {
    if (auto s = Flush(); !s.ok()) return s;
    while (fdatasync(fd_) != 0) {
      if (errno != EINTR) return ErrnoError(errno, "fdatasync", path_);
    }
    return absl::OkStatus();
  }

 private:
  const int fd_;
  const std::string path_;
  std::string buffer_;
};

}  // namespace

absl::StatusOr<absl::string_view> StringSource::Read(size_t n, char*) {
  const size_t k = std::min(n, data_.size());
  absl::string_view out = data_.substr(0, k);
  data_.remove_prefix(k);
  return out;
}

absl::StatusOr<std::unique_ptr<Source>> OpenSourceFile(
    const std::string& path) {
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return ErrnoError(errno, "open", path);
  return std::make_unique<PosixSource>(fd, path);
}

absl::StatusOr<std::unique_ptr<Sink>> CreateSinkFile(const std::string& path) {
  const int fd =
      open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) return ErrnoError(errno, "create", path);
  return std::make_unique<PosixSink>(fd, path);
}

}  // namespace umwelt::record
