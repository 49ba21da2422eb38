// A resolved sweep spec in words, for the reports: the report's prose
// says what the spec it ran says, so that no number of the paper's set-up
// is written twice.
#ifndef UMWELT_EXPERIMENTS_SPEC_WORDS_H_
#define UMWELT_EXPERIMENTS_SPEC_WORDS_H_

#include <string>

#include "absl/strings/string_view.h"
#include "experiments/spec.h"

namespace umwelt::experiments {

// The arm labelled `label`; null when the spec has none.
const sweep::v1::SweepArm* ArmNamed(const sweep::v1::SweepSpec& spec,
                                    absl::string_view label);

// A resolved parameter's values as a set: "{0, 0.5}"; "{2 … 20}" for
// three or more consecutive integers; "{2^1 … 2^11}" for three or more
// consecutive powers of two; "{}" for none.
std::string ValueSet(const sweep::v1::ParameterValues& values);
// The first of a resolved parameter's values, as FormatNumber writes it
// ("" for none).
std::string FirstValue(const sweep::v1::ParameterValues& values);
// A number with its sign, as the paper writes valences and rewards: "+10",
// "−0.3" (a minus sign, U+2212), "0".
std::string Signed(double value);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_SPEC_WORDS_H_
