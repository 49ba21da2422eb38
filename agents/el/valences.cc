#include "agents/el/valences.h"

#include <array>
#include <charconv>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace umwelt::el {
namespace {

constexpr std::array<absl::string_view, 4> kNames = {"step_ok", "step_fail",
                                                     "turn_left", "turn_right"};

// The fields of Valences in kNames order.
std::array<double*, 4> Fields(Valences& v) {
  return {&v.step_ok, &v.step_fail, &v.turn_left, &v.turn_right};
}

std::string Shortest(double x) {
  std::array<char, 64> buffer;
  auto [end, ec] =
      std::to_chars(buffer.data(), buffer.data() + buffer.size(), x);
  if (ec != std::errc()) return absl::StrCat(x);  // cannot happen at 64 chars
  return std::string(buffer.data(), end);
}

}  // namespace

double Valences::Of(world::Experiment experiment, bool success) const {
  switch (experiment) {
    case world::Experiment::kStep:
      return success ? step_ok : step_fail;
    case world::Experiment::kTurnLeft:
      return turn_left;
    case world::Experiment::kTurnRight:
      return turn_right;
  }
  return 0.0;  // unreachable for a valid Experiment
}

absl::StatusOr<Valences> ParseValences(std::string_view text_view,
                                       std::string_view source_view) {
  // This abseil's string_view is its own type, not std::string_view.
  const absl::string_view text(text_view.data(), text_view.size());
  const absl::string_view source(source_view.data(), source_view.size());
  Valences valences;
  std::array<int, kNames.size()> seen_on_line{};  // 0 = not seen
  int line_number = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_number;
    if (size_t hash = line.find('#'); hash != absl::string_view::npos) {
      line = line.substr(0, hash);
    }
    std::vector<absl::string_view> fields =
        absl::StrSplit(line, absl::ByAnyChar(" \t\r\f\v"), absl::SkipEmpty());
    if (fields.empty()) continue;
    auto where = [&] { return absl::StrCat(source, " line ", line_number); };
    if (fields.size() != 2) {
      return absl::InvalidArgumentError(
          absl::StrCat(where(), ": expected 'NAME VALUE', got ", fields.size(),
                       " field(s)"));
    }
    std::optional<size_t> index;
    for (size_t i = 0; i < kNames.size(); ++i) {
      if (fields[0] == kNames[i]) index = i;
    }
    if (!index) {
      return absl::InvalidArgumentError(absl::StrCat(
          where(), ": unknown name '", fields[0],
          "' (expected one of step_ok, step_fail, turn_left, turn_right)"));
    }
    const absl::string_view name = kNames[*index];
    if (seen_on_line[*index] != 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(where(), ": ", name, " is given twice (first on line ",
                       seen_on_line[*index], ")"));
    }
    double value = 0.0;
    if (!absl::SimpleAtod(fields[1], &value)) {
      return absl::InvalidArgumentError(absl::StrCat(
          where(), ": '", fields[1], "' is not a number (", name, ")"));
    }
    if (!std::isfinite(value)) {
      return absl::InvalidArgumentError(absl::StrCat(
          where(), ": ", name, " must be finite, got '", fields[1], "'"));
    }
    *Fields(valences)[*index] = value;
    seen_on_line[*index] = line_number;
  }
  for (size_t i = 0; i < kNames.size(); ++i) {
    if (seen_on_line[i] == 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(source, ": ", kNames[i], " is missing"));
    }
  }
  return valences;
}

std::string FormatValences(const Valences& valences) {
  Valences copy = valences;
  const std::array<double*, 4> fields = Fields(copy);
  std::string out;
  for (size_t i = 0; i < kNames.size(); ++i) {
    absl::StrAppend(&out, kNames[i], " ", Shortest(*fields[i]), "\n");
  }
  return out;
}

}  // namespace umwelt::el
