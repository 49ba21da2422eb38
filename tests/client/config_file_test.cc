#include "client/config_file.h"

#include <string>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/client/test_support.h"

namespace umwelt::client {
namespace {

using ::testing::HasSubstr;

TEST(ConfigFile, FormatForPathUsesTheExtension) {
  EXPECT_EQ(FormatForPath("a/b.json"), ConfigFormat::kJson);
  EXPECT_EQ(FormatForPath("B.JSON"), ConfigFormat::kJson);
  EXPECT_EQ(FormatForPath("s.txtpb"), ConfigFormat::kText);
  EXPECT_EQ(FormatForPath("s.textproto"), ConfigFormat::kText);
  EXPECT_EQ(FormatForPath("s.pbtxt"), ConfigFormat::kText);
  EXPECT_EQ(FormatForPath("s.cfg"), ConfigFormat::kText);
  EXPECT_EQ(FormatForPath("session"), ConfigFormat::kAuto);
  EXPECT_EQ(FormatForPath("json.txt"), ConfigFormat::kAuto);
}

TEST(ConfigFile, ParsesTextFormat) {
  auto config = ParseSessionConfig(R"(
    # the paper's trial, shorter
    name: "short"
    maze { builtin: "open-8x10" }
    seed: 7
    tick_limit: 50
    clock { mode: CLOCK_MODE_REALTIME period_ms: 20 }
    food { initial: 3 batch: 2 period: 10 }
    agents: 2
  )",
                                   "s.txtpb", ConfigFormat::kText);
  ASSERT_TRUE(config.ok()) << config.status();
  EXPECT_EQ(config->name(), "short");
  EXPECT_EQ(config->maze().builtin(), "open-8x10");
  EXPECT_EQ(config->seed(), 7u);
  EXPECT_EQ(config->tick_limit(), 50u);
  EXPECT_EQ(config->clock().mode(), v1::CLOCK_MODE_REALTIME);
  EXPECT_EQ(config->clock().period_ms(), 20u);
  EXPECT_FALSE(config->clock().has_deadline_ms());
  EXPECT_EQ(config->food().initial(), 3u);
  EXPECT_EQ(config->agents(), 2u);
  EXPECT_FALSE(config->has_keyframe_interval());
}

TEST(ConfigFile, ParsesJsonWithProtoOrJsonNames) {
  auto config = ParseSessionConfig(R"({
    "name": "short",
    "maze": {"generated": {"width": 16, "height": 12, "seed": "3"}},
    "tick_limit": 60,
    "clock": {"mode": "CLOCK_MODE_LOCKSTEP", "deadlineMs": 250},
    "rewards": {"food": 1.5}
  })",
                                   "s.json", ConfigFormat::kJson);
  ASSERT_TRUE(config.ok()) << config.status();
  EXPECT_EQ(config->name(), "short");
  EXPECT_EQ(config->maze().generated().width(), 16u);
  EXPECT_EQ(config->maze().generated().seed(), 3u);
  EXPECT_EQ(config->tick_limit(), 60u);
  EXPECT_EQ(config->clock().deadline_ms(), 250u);
  EXPECT_DOUBLE_EQ(config->rewards().food(), 1.5);
  EXPECT_FALSE(config->has_seed());
}

TEST(ConfigFile, AutoDetectsJsonByItsFirstCharacter) {
  auto json =
      ParseSessionConfig("  \n {\"seed\": 9}", "x", ConfigFormat::kAuto);
  ASSERT_TRUE(json.ok()) << json.status();
  EXPECT_EQ(json->seed(), 9u);
  auto text = ParseSessionConfig("seed: 9", "x", ConfigFormat::kAuto);
  ASSERT_TRUE(text.ok()) << text.status();
  EXPECT_EQ(text->seed(), 9u);
  auto empty = ParseSessionConfig("", "x", ConfigFormat::kAuto);
  ASSERT_TRUE(empty.ok()) << empty.status();
  EXPECT_FALSE(empty->has_seed());
}

TEST(ConfigFile, TextErrorNamesSourceLineAndColumn) {
  auto config = ParseSessionConfig("name: \"x\"\nseed: 7\ntick_limit: ten\n",
                                   "bad.txtpb", ConfigFormat::kText);
  ASSERT_EQ(config.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(config.status().message()),
              HasSubstr("bad.txtpb:3:13: "));
  EXPECT_THAT(std::string(config.status().message()), HasSubstr("ten"));
}

TEST(ConfigFile, TextUnknownFieldPointsAtItsName) {
  auto config = ParseSessionConfig(
      "seed: 7\nclock {\n  mode: CLOCK_MODE_LOCKSTEP\n  dedline_ms: 5\n}\n",
      "bad.txtpb", ConfigFormat::kText);
  ASSERT_EQ(config.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(config.status().message(),
            "bad.txtpb:4:3: Message type \"umwelt.v1.Clock\" has no field "
            "named \"dedline_ms\".");
}

TEST(ConfigFile, JsonSyntaxErrorNamesLineAndColumn) {
  auto config =
      ParseSessionConfig("{\n  \"name\": \"x\",\n  \"seed\": oops\n}\n",
                         "bad.json", ConfigFormat::kJson);
  ASSERT_EQ(config.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(config.status().message(), "bad.json:3:11: Unexpected token.");
}

TEST(ConfigFile, JsonMissingBraceIsAtTheEnd) {
  auto config = ParseSessionConfig("{\n  \"name\": \"x\"\n", "bad.json",
                                   ConfigFormat::kJson);
  ASSERT_EQ(config.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(config.status().message()),
              HasSubstr("bad.json:3:1: Unexpected end of string"));
}

TEST(ConfigFile, JsonUnknownFieldNamesTypeLineAndColumn) {
  auto top = ParseSessionConfig("{\n  \"seed\": 1,\n    \"tick_limt\": 5\n}",
                                "bad.json", ConfigFormat::kJson);
  ASSERT_EQ(top.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(top.status().message(),
            "bad.json:3:5: Message type \"umwelt.v1.SessionConfig\" has no "
            "field named \"tick_limt\".");

  auto nested = ParseSessionConfig(
      "{\"seed\": 1,\n \"clock\": {\"mode\": \"CLOCK_MODE_LOCKSTEP\",\n"
      "            \"period\": 5}}",
      "bad.json", ConfigFormat::kJson);
  ASSERT_EQ(nested.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(nested.status().message(),
            "bad.json:3:13: Message type \"umwelt.v1.Clock\" has no field "
            "named \"period\".");
}

TEST(ConfigFile, JsonBadValueNamesFieldAndEnumValues) {
  auto config =
      ParseSessionConfig("{\n  \"clock\": {\n    \"mode\": \"FAST\"\n  }\n}",
                         "bad.json", ConfigFormat::kJson);
  ASSERT_EQ(config.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(config.status().message(),
            "bad.json:3:13: clock.mode: invalid value \"FAST\" for type "
            "umwelt.v1.ClockMode (one of CLOCK_MODE_UNSPECIFIED, "
            "CLOCK_MODE_LOCKSTEP, CLOCK_MODE_REALTIME)");

  auto negative = ParseSessionConfig("{\"seed\": 1,\n\"tickLimit\": -5}",
                                     "bad.json", ConfigFormat::kJson);
  ASSERT_EQ(negative.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(negative.status().message()),
              HasSubstr("bad.json:2:14: tick_limit: invalid value -5"));
}

TEST(ConfigFile, JsonTwoMazeSourcesPointAtTheSecond) {
  auto config = ParseSessionConfig(
      "{\"maze\": {\n  \"builtin\": \"paper-8x10\",\n  \"text\": \"S.\"}}",
      "bad.json", ConfigFormat::kJson);
  ASSERT_EQ(config.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(config.status().message()),
              HasSubstr("bad.json:3:3: maze: "));
  EXPECT_THAT(std::string(config.status().message()),
              HasSubstr("Cannot set 'text'"));
}

TEST(ConfigFile, JsonFieldGivenTwicePointsAtTheSecond) {
  auto config = ParseSessionConfig(
      "{\"tickLimit\": 5,\n \"seed\": 1,\n   \"tick_limit\": 6}", "twice.json",
      ConfigFormat::kJson);
  ASSERT_EQ(config.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(config.status().message()),
              HasSubstr("twice.json:3:4: "));
  EXPECT_THAT(std::string(config.status().message()),
              HasSubstr("Cannot set 'tick_limit'"));
}

TEST(ConfigFile, LoadsFilesByExtensionOrContent) {
  const std::string text = testing::WriteTempFile(".txtpb", "seed: 11\n");
  auto a = LoadSessionConfig(text);
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->seed(), 11u);

  const std::string json = testing::WriteTempFile(".json", "{\"seed\": 12}");
  auto b = LoadSessionConfig(json);
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(b->seed(), 12u);

  const std::string sniffed =
      testing::WriteTempFile(".conf", "\n  {\"seed\": 13}\n");
  auto c = LoadSessionConfig(sniffed);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->seed(), 13u);

  // A .json file is parsed as JSON even when it does not look like it.
  const std::string wrong = testing::WriteTempFile(".json", "seed: 14\n");
  auto d = LoadSessionConfig(wrong);
  EXPECT_EQ(d.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(d.status().message()), HasSubstr(wrong + ":1:"));
}

TEST(ConfigFile, MissingFileIsNotFoundNamingIt) {
  auto config = LoadSessionConfig("/nonexistent/dir/s.txtpb");
  EXPECT_EQ(config.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(config.status().message()),
              HasSubstr("/nonexistent/dir/s.txtpb"));
  auto dir = LoadSessionConfig(::testing::TempDir());
  EXPECT_EQ(dir.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(dir.status().message()), HasSubstr("directory"));
}

}  // namespace
}  // namespace umwelt::client
