// The server's recorder: one file per session in a record directory,
// written on the recorder's own thread so that recording never slows a
// session.
//
// A session hands its SessionRecorder each event under its own lock; the
// SessionRecorder only appends to a bounded queue. The writer thread
// drains the queues of all sessions into their files and flushes after
// each batch (the bytes then survive the process being killed), and, as
// RecorderOptions::sync_every_ticks says, asks for them to be put on the
// disk (fdatasync: they then survive a power loss). When a
// session's queue is full, or all the queues together are — the disk does
// not keep up — its recording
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
  // Entries all the sessions' queues may hold together: past it, the
  // recording of the session that would add one stops the same way, so
  // that many sessions on a disk (or a writer thread short of CPU) that
  // does not keep up cannot make the server's memory grow without bound.
  uint32_t total_queue_entries = 262144;
  // When the writer calls fdatasync on a file (--record-sync): 0 never
  // (the operating system writes the bytes back when it likes, within
  // about 30 s on Linux's defaults); N: once N ticks or more were written
  // since the last sync, and when the recording ends. 1 is every batch
  // that holds a tick. The sessions never wait for it either way.
  uint32_t sync_every_ticks = kDefaultSyncEveryTicks;
  static constexpr uint32_t kDefaultSyncEveryTicks = 0;
  // Creates a file; default: record::CreateSinkFile. Tests pass slow or
  // failing files.
  std::function<absl::StatusOr<std::unique_ptr<record::Sink>>(
      const std::string& path)>
      create_file;
};

// Parses --record-sync: "none" (0), "tick" (1) or a number of ticks
// (1 … 1000000000). INVALID_ARGUMENT naming the value otherwise.
absl::StatusOr<uint32_t> ParseRecordSync(const std::string& text);
// The policy as --record-sync spells it.
std::string RecordSyncName(uint32_t sync_every_ticks);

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
