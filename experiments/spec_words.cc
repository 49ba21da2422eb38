#include "experiments/spec_words.h"

#include <cmath>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace umwelt::experiments {
namespace {

// Whether every value is the one before it plus `step` (or, with
// `powers`, times 2), for three or more values.
bool Runs(const std::vector<double>& v, bool powers) {
  if (v.size() < 3) return false;
  for (size_t i = 1; i < v.size(); ++i) {
    const double expected = powers ? v[i - 1] * 2 : v[i - 1] + 1;
    if (v[i] != expected) return false;
  }
  return powers ? std::exp2(std::round(std::log2(v[0]))) == v[0]
                : std::round(v[0]) == v[0];
}

}  // namespace

const sweep::v1::SweepArm* ArmNamed(const sweep::v1::SweepSpec& spec,
                                    absl::string_view label) {
  for (const auto& arm : spec.arms()) {
    if (arm.label() == label) return &arm;
  }
  return nullptr;
}

std::string ValueSet(const sweep::v1::ParameterValues& values) {
  const std::vector<double> v(values.values().begin(), values.values().end());
  if (Runs(v, /*powers=*/false)) {
    return absl::StrCat("{", FormatNumber(v.front()), " … ",
                        FormatNumber(v.back()), "}");
  }
  if (Runs(v, /*powers=*/true) && v.front() >= 1) {
    return absl::StrCat("{2^", std::lround(std::log2(v.front())), " … 2^",
                        std::lround(std::log2(v.back())), "}");
  }
  std::vector<std::string> words;
  for (double x : v) words.push_back(FormatNumber(x));
  return absl::StrCat("{", absl::StrJoin(words, ", "), "}");
}

std::string FirstValue(const sweep::v1::ParameterValues& values) {
  return values.values().empty() ? "" : FormatNumber(values.values(0));
}

std::string Signed(double value) {
  if (value > 0) return absl::StrCat("+", FormatNumber(value));
  if (value < 0) return absl::StrCat("−", FormatNumber(-value));
  return "0";
}

}  // namespace umwelt::experiments
