// Annotations end to end: `umwelt-el --annotate` against a real server
// that records, and every reader after it — a live watcher, a late one
// served from the tick history, the recording file, StreamRecording,
// `umwelt replay --export jsonl` and `umwelt verify`; and a session that
// plays the same with and without them.
#include <stdlib.h>

#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "google/protobuf/util/json_util.h"
#include "grpcpp/create_channel.h"
#include "gtest/gtest.h"
#include "server/record/recording.h"
#include "tests/client/test_support.h"
#include "tests/paths.h"
#include "umwelt/v1/recording.grpc.pb.h"

namespace umwelt::record {
namespace {

using client::testing::RunCli;
using client::testing::RunResult;
using client::testing::Subprocess;
using client::testing::TestServer;

std::string TempDir() {
  std::string tmpl =
      absl::StrCat(::testing::TempDir(), "/annotation_test_XXXXXX");
  EXPECT_NE(mkdtemp(tmpl.data()), nullptr);
  return tmpl;
}

v1::SessionConfig Config(uint64_t ticks) {
  v1::SessionConfig c;
  c.set_seed(7);
  c.set_tick_limit(ticks);
  c.set_keyframe_interval(50);
  return c;
}

// Every tick of a StreamTicks call made before the session starts (no
// from_tick: a live watcher), read on a thread of its own to the end.
class LiveWatcher {
 public:
  LiveWatcher(const std::string& address, const std::string& session_id) {
    auto channel =
        grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
    stub_ = v1::SessionService::NewStub(channel);
    ctx_.set_deadline(std::chrono::system_clock::now() +
                      std::chrono::seconds(60));
    v1::StreamTicksRequest req;
    req.set_session_id(session_id);
    reader_ = stub_->StreamTicks(&ctx_, req);
    v1::StreamTicksResponse first;  // the keyframe: the watcher is in
    EXPECT_TRUE(reader_->Read(&first));
    thread_ = std::thread([this] {
      v1::StreamTicksResponse msg;
      while (reader_->Read(&msg)) {
        if (msg.has_tick()) ticks_.push_back(msg.tick());
      }
      EXPECT_TRUE(reader_->Finish().ok());
    });
  }
  // Waits for the stream's end.
  const std::vector<v1::Tick>& ticks() {
    if (thread_.joinable()) thread_.join();
    return ticks_;
  }

 private:
  std::unique_ptr<v1::SessionService::Stub> stub_;
  grpc::ClientContext ctx_;
  std::unique_ptr<grpc::ClientReader<v1::StreamTicksResponse>> reader_;
  std::vector<v1::Tick> ticks_;
  std::thread thread_;
};

// Plays `umwelt-el --seed 7 [--annotate]` in the session to its end (with
// the world's seed 7 it soon intends composites; with 3 it turns forever).
void PlayEl(const std::string& address, const std::string& session_id,
            bool annotate) {
  std::vector<std::string> args = {
      UMWELT_EL_PATH, "--server", address, "--session",
      session_id,     "--seed",   "7"};
  if (annotate) args.push_back("--annotate");
  RunResult r = Subprocess::Start(args)->Wait(absl::Seconds(60));
  ASSERT_EQ(r.exit_code, 0) << r.err;
}

std::vector<v1::Tick> TicksOf(const std::vector<v1::StreamTicksResponse>& ms) {
  std::vector<v1::Tick> out;
  for (const auto& m : ms) {
    if (m.has_tick()) out.push_back(m.tick());
  }
  return out;
}

// The recording's ticks, once it is complete.
std::vector<v1::Tick> RecordedTicks(TestServer& server, const std::string& dir,
                                    const std::string& session_id) {
  auto session = *server.server().registry().Get(session_id);
  const absl::Time deadline = absl::Now() + absl::Seconds(20);
  while (session->Info().recording().state() !=
             v1::RecordingStatus::STATE_COMPLETE &&
         absl::Now() < deadline) {
    absl::SleepFor(absl::Milliseconds(5));
  }
  auto reader = RecordingReader::OpenFile(
      absl::StrCat(dir, "/", session_id, kFileSuffix));
  EXPECT_TRUE(reader.ok()) << reader.status();
  std::vector<v1::Tick> ticks;
  if (!reader.ok()) return ticks;
  v1::RecordingEntry entry;
  while ((*reader)->Next(&entry)) {
    if (entry.has_tick()) ticks.push_back(entry.tick());
  }
  return ticks;
}

std::vector<v1::Tick> StreamedRecording(const std::string& address,
                                        const std::string& name) {
  auto stub = v1::RecordingService::NewStub(
      grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
  v1::StreamRecordingRequest req;
  req.set_name(name);
  auto reader = stub->StreamRecording(&ctx, req);
  std::vector<v1::Tick> ticks;
  v1::StreamRecordingResponse msg;
  while (reader->Read(&msg)) {
    if (msg.has_tick()) ticks.push_back(msg.tick());
  }
  EXPECT_TRUE(reader->Finish().ok());
  return ticks;
}

void ExpectSameTicks(const std::vector<v1::Tick>& want,
                     const std::vector<v1::Tick>& got, const char* what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(got[i].SerializeAsString(), want[i].SerializeAsString())
        << what << ", tick " << want[i].tick();
  }
}

double ValueOf(const v1::Annotation& a, const std::string& name) {
  for (const auto& v : a.values()) {
    if (v.name() == name) return v.value();
  }
  ADD_FAILURE() << "no value " << name << " in " << a.ShortDebugString();
  return -1;
}

TEST(AnnotationTrip, FromTheAgentToTheWatchersTheRecordingAndTheTools) {
  const std::string dir = TempDir();
  service::ServerConfig config;
  config.record.dir = dir;
  TestServer server(config);
  const std::string id = server.Create(Config(150)).session_id();
  LiveWatcher live(server.address(), id);
  PlayEl(server.address(), id, /*annotate=*/true);

  // Live: the agent's intention with every tick.
  const std::vector<v1::Tick> seen = live.ticks();
  ASSERT_EQ(seen.size(), 150u);
  int composites = 0;
  for (const v1::Tick& t : seen) {
    ASSERT_EQ(t.events_size(), 1);
    const v1::AgentEvent& e = t.events(0);
    ASSERT_TRUE(e.has_annotation()) << "tick " << t.tick();
    const v1::Annotation& a = e.annotation();
    EXPECT_FALSE(a.text().empty());
    const double step = ValueOf(a, "step"), length = ValueOf(a, "length");
    EXPECT_GE(step, 0);
    EXPECT_LT(step, length);
    composites += length > 1 ? 1 : 0;
    if (a.text().front() == '<') {
      EXPECT_GT(length, 1) << a.text();
    }
  }
  EXPECT_GT(composites, 0) << "the agent never intended a composite";

  // Late, from the tick history; the file; the RecordingService.
  ExpectSameTicks(seen, TicksOf(server.StreamAll(id, 0)), "late watcher");
  ExpectSameTicks(seen, RecordedTicks(server, dir, id), "recording");
  const std::string file = absl::StrCat(dir, "/", id, kFileSuffix);
  ExpectSameTicks(seen, StreamedRecording(server.address(), id + kFileSuffix),
                  "StreamRecording");

  RunResult r = RunCli({"replay", "--export", "jsonl", "--to-tick", "9", file});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto lines = client::testing::Lines(r.out);
  ASSERT_EQ(lines.size(), 10u);
  for (size_t i = 0; i < lines.size(); ++i) {
    EXPECT_NE(lines[i].find("\"annotation\":{\"text\":\""), std::string::npos)
        << lines[i];
    v1::Tick tick;
    ASSERT_TRUE(
        google::protobuf::util::JsonStringToMessage(lines[i], &tick).ok());
    EXPECT_EQ(tick.events(0).annotation().SerializeAsString(),
              seen[i].events(0).annotation().SerializeAsString());
  }
  r = RunCli({"verify", file});
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

// Two sessions of the same config and seeds, one annotated: the same
// ticks, hash by hash, once the annotations are set aside.
TEST(AnnotationTrip, ASessionPlaysTheSameWithAndWithoutAnnotations) {
  const std::string dir = TempDir();
  service::ServerConfig config;
  config.record.dir = dir;
  TestServer server(config);
  std::vector<std::vector<v1::Tick>> runs;
  for (bool annotate : {false, true}) {
    const std::string id = server.Create(Config(400)).session_id();
    PlayEl(server.address(), id, annotate);
    runs.push_back(RecordedTicks(server, dir, id));
    EXPECT_EQ(
        RunCli({"verify", absl::StrCat(dir, "/", id, kFileSuffix)}).exit_code,
        0);
  }
  ASSERT_EQ(runs[0].size(), 400u);
  ASSERT_EQ(runs[1].size(), 400u);
  for (size_t i = 0; i < 400; ++i) {
    v1::Tick plain = runs[0][i], annotated = runs[1][i];
    EXPECT_EQ(plain.state_hash(), annotated.state_hash()) << "tick " << i;
    EXPECT_FALSE(plain.events(0).has_annotation());
    EXPECT_TRUE(annotated.events(0).has_annotation());
    annotated.mutable_events(0)->clear_annotation();
    plain.clear_session_id();
    annotated.clear_session_id();
    EXPECT_EQ(plain.SerializeAsString(), annotated.SerializeAsString())
        << "tick " << i;
  }
}

}  // namespace
}  // namespace umwelt::record
