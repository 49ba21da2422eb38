// The bounds of an experiment's annotation (wire/annotation.h): what the
// server refuses, and how it says so.
#include "wire/annotation.h"

#include <cmath>
#include <limits>
#include <string>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"

namespace umwelt::wire {
namespace {

v1::Annotation WithValues(int n) {
  v1::Annotation a;
  a.set_text("<step_ok <turn_left step_ok>>");
  for (int i = 0; i < n; ++i) {
    auto* v = a.add_values();
    v->set_name(absl::StrCat("v", i));
    v->set_value(i * 0.5);
  }
  return a;
}

std::string Message(const absl::Status& s) { return std::string(s.message()); }

TEST(Annotation, WithinTheBoundsIsAccepted) {
  EXPECT_TRUE(ValidateAnnotation(v1::Annotation(), 512).ok());
  EXPECT_TRUE(ValidateAnnotation(WithValues(kMaxAnnotationValues), 512).ok());
  v1::Annotation a = WithValues(1);
  a.mutable_values(0)->set_name("A.b-c_9");
  EXPECT_TRUE(ValidateAnnotation(a, 512).ok());
  a.mutable_values(0)->set_name(std::string(kMaxAnnotationNameLength, 'n'));
  EXPECT_TRUE(ValidateAnnotation(a, 512).ok());
}

TEST(Annotation, TooManyValuesBadNamesAndNonFiniteNumbersAreInvalid) {
  absl::Status s =
      ValidateAnnotation(WithValues(kMaxAnnotationValues + 1), 4096);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(Message(s),
            "experiment.annotation.values has 17 entries; at most 16");
  for (const std::string& bad :
       {std::string(), std::string("9lives"), std::string("two words"),
        std::string("_x"), std::string(kMaxAnnotationNameLength + 1, 'n'),
        std::string("caf\xc3\xa9")}) {
    v1::Annotation a = WithValues(2);
    a.mutable_values(1)->set_name(bad);
    s = ValidateAnnotation(a, 4096);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << bad;
    EXPECT_NE(Message(s).find("experiment.annotation.values[1].name"),
              std::string::npos)
        << s;
  }
  v1::Annotation twice = WithValues(3);
  twice.mutable_values(2)->set_name("v0");
  s = ValidateAnnotation(twice, 4096);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(Message(s).find("values[2].name 'v0' is given twice"),
            std::string::npos)
      << s;
  for (double v : {std::nan(""), std::numeric_limits<double>::infinity(),
                   -std::numeric_limits<double>::infinity()}) {
    v1::Annotation a = WithValues(2);
    a.mutable_values(0)->set_value(v);
    s = ValidateAnnotation(a, 4096, "x.annotation");
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(Message(s).find("x.annotation.values[0].value is"),
              std::string::npos)
        << s;
  }
}

TEST(Annotation, OverTheSizeLimitIsResourceExhaustedNamingIt) {
  v1::Annotation a;
  a.set_text(std::string(100, 'x'));
  const size_t bytes = a.ByteSizeLong();
  EXPECT_TRUE(ValidateAnnotation(a, static_cast<uint32_t>(bytes)).ok());
  absl::Status s = ValidateAnnotation(a, static_cast<uint32_t>(bytes - 1));
  EXPECT_EQ(s.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(Message(s), absl::StrCat("experiment.annotation takes ", bytes,
                                     " bytes, over the server limit "
                                     "max_annotation_bytes=",
                                     bytes - 1));
  s = ValidateAnnotation(a, 0);
  EXPECT_EQ(s.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(Message(s).find("accepts no annotations"), std::string::npos);
}

// What an agent recognizes as the refusal of its annotation: every status
// ValidateAnnotation refuses with, and no other.
TEST(Annotation, ARefusalIsRecognizedAsOne) {
  v1::Annotation big;
  big.set_text(std::string(100, 'x'));
  EXPECT_TRUE(RefusesAnnotation(ValidateAnnotation(big, 10)));
  EXPECT_TRUE(RefusesAnnotation(
      ValidateAnnotation(WithValues(kMaxAnnotationValues + 1), 4096)));
  EXPECT_FALSE(RefusesAnnotation(ValidateAnnotation(big, 4096)));
  EXPECT_FALSE(RefusesAnnotation(
      absl::ResourceExhaustedError("max_experiments_per_second=100")));
  EXPECT_FALSE(RefusesAnnotation(
      absl::FailedPreconditionError("experiment.annotation: tick 3 has "
                                    "already resolved")));
}

}  // namespace
}  // namespace umwelt::wire
