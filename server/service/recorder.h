// The server's recorder: one file per session in a record directory,
// written on the recorder's own thread so that recording never slows a
// session.
//
// A session hands its SessionRecorder each event under its own lock; the
// SessionRecorder only appends to a bounded queue. The writer thread
// drains the queues of all sessions into their files and flushes after
// each batch (the bytes then survive the process being killed). When a
// session's queue is full — the disk does not keep up — its recording
// stops there: the file keeps the consistent prefix already queued, ends
// with a RecordingEnd saying so, the status turns FELL_BEHIND and the log
// says so once. A write error turns it FAILED the same way.
//
// Thread-safe. The Recorder must outlive nothing: SessionRecorders keep
// what they need alive, and the destructor writes everything queued
// before it returns.
#ifndef UMWELT_SERVER_SERVICE_RECORDER_H_
#define UMWELT_SERVER_SERVICE_RECORDER_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "absl/status/statusor.h"
#include "server/record/file.h"
#include "server/service/session.h"

namespace umwelt::service {

struct RecorderOptions {
  // The record directory; created (with its parents) if missing.
  std::string dir;
  // Entries a session's queue may hold before its recording stops.
  uint32_t queue_entries = 65536;
  // Creates a file; default: record::CreateSinkFile. Tests pass slow or
  // failing files.
  std::function<absl::StatusOr<std::unique_ptr<record::Sink>>(
      const std::string& path)>
      create_file;
};

class Recorder {
 public:
  // INVALID_ARGUMENT for an empty dir; the error of creating it (naming
  // it) when it cannot be created or is not a directory.
  static absl::StatusOr<std::shared_ptr<Recorder>> Open(
      RecorderOptions options);
  // Writes what is queued, then stops the writer thread.
  ~Recorder();

  // The recorder of one session, writing `<dir>/<session_id>.umwrec`.
  std::unique_ptr<SessionRecorder> ForSession(const std::string& session_id);

  const std::string& dir() const;

  struct State;  // shared with the SessionRecorders

 private:
  explicit Recorder(std::shared_ptr<State> state);
  std::shared_ptr<State> state_;
  std::thread writer_;
};

}  // namespace umwelt::service

#endif  // UMWELT_SERVER_SERVICE_RECORDER_H_
