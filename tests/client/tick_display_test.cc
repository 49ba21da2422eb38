#include "client/tick_display.h"

#include <sstream>
#include <string>

#include "absl/strings/match.h"
#include "absl/strings/str_split.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/client/test_support.h"

namespace umwelt::client {
namespace {

using testing::AddBody;
using testing::AddEvent;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using testing::Lines;
using testing::MakeKeyframe;
using testing::MakeTick;

constexpr char kMaze[] = "S....\n";

// An output another thread may read while the display's thread writes.
class SharedOutput : public std::streambuf {
 public:
  std::string str() const {
    absl::MutexLock lock(&mu_);
    return data_;
  }

 protected:
  int_type overflow(int_type c) override {
    if (c != traits_type::eof()) {
      absl::MutexLock lock(&mu_);
      data_.push_back(static_cast<char>(c));
    }
    return c;
  }
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    absl::MutexLock lock(&mu_);
    data_.append(s, static_cast<size_t>(n));
    return n;
  }

 private:
  mutable absl::Mutex mu_;
  std::string data_;
};

v1::StreamTicksResponse Keyframe(
    uint64_t tick, int x,
    v1::EpisodeStatus status = v1::EPISODE_STATUS_RUNNING) {
  v1::StreamTicksResponse m;
  *m.mutable_keyframe() = MakeKeyframe(kMaze, tick, {{4, 0}});
  m.mutable_keyframe()->set_status(status);
  AddBody(m.mutable_keyframe(), "agent-1", x, 0, v1::HEADING_EAST);
  m.mutable_keyframe()->mutable_bodies(0)->mutable_score()->set_steps(
      static_cast<uint64_t>(x));
  return m;
}

// Tick t: agent-1 steps from (t,0) to (t+1,0).
v1::StreamTicksResponse Step(uint64_t t) {
  v1::StreamTicksResponse m;
  *m.mutable_tick() = MakeTick(t);
  AddEvent(m.mutable_tick(), "agent-1", v1::EXPERIMENT_TYPE_STEP, true,
           static_cast<int>(t) + 1, 0, v1::HEADING_EAST, 0, 0, t + 1);
  return m;
}

v1::StreamTicksResponse End(v1::StreamEnd::Reason reason,
                            const std::string& message) {
  v1::StreamTicksResponse m;
  m.mutable_end()->set_reason(reason);
  m.mutable_end()->set_message(message);
  return m;
}

TEST(TickDisplay, LinesAreAKeyframeOneLinePerTickAndTheEnd) {
  std::ostringstream out, err;
  TickDisplay display({}, &out, &err);
  ASSERT_TRUE(display.Take(Keyframe(0, 0)).ok());
  ASSERT_TRUE(display.Take(Step(0)).ok());
  ASSERT_TRUE(display.Take(Step(1)).ok());
  // A keyframe that is the state the ticks led to gets no line.
  ASSERT_TRUE(display.Take(Keyframe(2, 2)).ok());
  v1::StreamTicksResponse last = Step(2);
  last.mutable_tick()->set_status(v1::EPISODE_STATUS_TRUNCATED);
  ASSERT_TRUE(display.Take(last).ok());
  ASSERT_TRUE(display
                  .Take(End(v1::StreamEnd::REASON_SESSION_ENDED,
                            "session s-test ended (TRUNCATED at tick 3)"))
                  .ok());
  EXPECT_THAT(
      Lines(out.str()),
      ElementsAre(
          "keyframe 0 RUNNING 5x1 food=1 agents=1",
          "tick 0 agent-1 step ok (1,0) E food=0 bumps=0 steps=1 idles=0",
          "tick 1 agent-1 step ok (2,0) E food=0 bumps=0 steps=2 idles=0",
          "tick 2 agent-1 step ok (3,0) E food=0 bumps=0 steps=3 idles=0 "
          "TRUNCATED",
          "session s-test ended (TRUNCATED at tick 3)"));
  EXPECT_EQ(err.str(), "");
  EXPECT_EQ(display.warnings(), 0);
  ASSERT_TRUE(display.end().has_value());
  EXPECT_EQ(display.view().tick(), 3u);
}

TEST(TickDisplay, MissingAndRepeatedTicksAreWarnedAbout) {
  std::ostringstream out, err;
  TickDisplay display({}, &out, &err);
  ASSERT_TRUE(display.Take(Keyframe(0, 0)).ok());
  ASSERT_TRUE(display.Take(Step(0)).ok());
  ASSERT_TRUE(display.Take(Step(2)).ok());  // tick 1 is missing
  ASSERT_TRUE(display.Take(Step(2)).ok());  // a repeat: ignored
  EXPECT_EQ(display.warnings(), 2);
  const auto warnings = Lines(err.str());
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_THAT(warnings[0],
              HasSubstr("umwelt: warning: tick 2 arrived when tick 1 was "
                        "expected: 1 tick(s) missing"));
  EXPECT_THAT(warnings[1], HasSubstr("tick 2 arrived after tick 2"));
  const auto lines = Lines(out.str());
  ASSERT_EQ(lines.size(), 3u);  // the keyframe, tick 0, tick 2 once
  EXPECT_THAT(lines[2], HasSubstr("tick 2 "));
}

TEST(TickDisplay, KeyframeThatDisagreesWithTheTicksIsWarnedAboutAndShown) {
  std::ostringstream out, err;
  TickDisplay display({}, &out, &err);
  ASSERT_TRUE(display.Take(Keyframe(0, 0)).ok());
  ASSERT_TRUE(display.Take(Step(0)).ok());
  ASSERT_TRUE(display.Take(Keyframe(1, 3)).ok());  // the ticks said (1,0)
  EXPECT_EQ(display.warnings(), 1);
  EXPECT_THAT(err.str(), HasSubstr("the keyframe of tick 1 disagrees with the "
                                   "ticks before it: agent-1: the keyframe "
                                   "has (3,0) E, the view (1,0) E; agent-1: "
                                   "the keyframe's score"));
  EXPECT_EQ(Lines(out.str()).back(), "keyframe 1 RUNNING 5x1 food=1 agents=1");
  EXPECT_EQ(display.view().bodies()[0].cell, (world::Cell{3, 0}));
}

TEST(TickDisplay, SessionStartIsShownAsANewKeyframe) {
  std::ostringstream out, err;
  TickDisplay display({}, &out, &err);
  ASSERT_TRUE(display.Take(Keyframe(0, 0, v1::EPISODE_STATUS_WAITING)).ok());
  ASSERT_TRUE(display.Take(Keyframe(0, 0)).ok());
  EXPECT_THAT(Lines(out.str()),
              ElementsAre("keyframe 0 WAITING 5x1 food=1 agents=1",
                          "keyframe 0 RUNNING 5x1 food=1 agents=1"));
  EXPECT_EQ(display.warnings(), 0);
}

TEST(TickDisplay, OtherEndsAreLeftToTheCaller) {
  std::ostringstream out, err;
  TickDisplay display({}, &out, &err);
  ASSERT_TRUE(display.Take(Keyframe(0, 0)).ok());
  ASSERT_TRUE(
      display.Take(End(v1::StreamEnd::REASON_TOO_SLOW, "fell behind")).ok());
  EXPECT_EQ(Lines(out.str()).size(), 1u);
  ASSERT_TRUE(display.end().has_value());
  EXPECT_EQ(display.end()->reason(), v1::StreamEnd::REASON_TOO_SLOW);
}

TEST(TickDisplay, BadKeyframeIsAnErrorAndKeepsTheView) {
  std::ostringstream out, err;
  TickDisplay display({}, &out, &err);
  ASSERT_TRUE(display.Take(Keyframe(0, 0)).ok());
  v1::StreamTicksResponse bad = Keyframe(1, 1);
  bad.mutable_keyframe()->set_maze_text("");
  EXPECT_EQ(display.Take(bad).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(display.view().tick(), 0u);
}

// Frames: the first clears the screen, each homes the cursor and rewrites
// the lines; a fast stream is drawn at most once per interval, and the
// newest state is always drawn in the end.
TEST(TickDisplay, FramesSkipStatesButShowTheNewest) {
  std::ostringstream out, err;
  TickDisplay::Options options;
  options.style = TickDisplay::Style::kFrames;
  options.min_frame_interval = absl::Seconds(30);
  TickDisplay display(options, &out, &err);
  ASSERT_TRUE(display.Take(Keyframe(0, 0)).ok());
  for (uint64_t t = 0; t < 3; ++t) ASSERT_TRUE(display.Take(Step(t)).ok());
  const absl::Time start = absl::Now();
  display.Close();
  EXPECT_LT(absl::Now() - start, absl::Seconds(5));  // Close does not wait
  EXPECT_GE(display.frames(), 1);
  EXPECT_LE(display.frames(), 2);
  const std::string text = out.str();
  EXPECT_TRUE(absl::StartsWith(text, "\x1b[2J\x1b[H")) << text;
  const size_t last = text.rfind("\x1b[H");
  ASSERT_NE(last, std::string::npos);
  const std::string final_frame = text.substr(last);
  EXPECT_THAT(final_frame,
              HasSubstr("session s-test  tick 3  RUNNING  food 1\x1b[K\n"));
  EXPECT_THAT(final_frame, HasSubstr("#...>*#\x1b[K\n"));
  EXPECT_TRUE(absl::EndsWith(text, "\x1b[J"));
}

TEST(TickDisplay, FramesCatchUpWhenTheStreamPauses) {
  SharedOutput shared;
  std::ostream out(&shared);
  std::ostringstream err;
  TickDisplay::Options options;
  options.style = TickDisplay::Style::kFrames;
  options.min_frame_interval = absl::Milliseconds(20);
  TickDisplay display(options, &out, &err);
  ASSERT_TRUE(display.Take(Keyframe(0, 0)).ok());
  ASSERT_TRUE(display.Take(Step(0)).ok());
  ASSERT_TRUE(display.Take(Step(1)).ok());
  // No more messages (a slow session): the newest state is drawn anyway,
  // without waiting for another message or for Close().
  const absl::Time deadline = absl::Now() + absl::Seconds(10);
  while (absl::Now() < deadline &&
         !absl::StrContains(shared.str(), "tick 2  RUNNING")) {
    absl::SleepFor(absl::Milliseconds(5));
  }
  const std::string text = shared.str();
  EXPECT_THAT(text, HasSubstr("tick 2  RUNNING"));
  EXPECT_THAT(text, HasSubstr("#..>.*#"));
  EXPECT_GE(display.frames(), 1);
  display.Close();
}

}  // namespace
}  // namespace umwelt::client
