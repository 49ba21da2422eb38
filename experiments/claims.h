// The paper's claims (Hadfi, §5) and the criteria, fixed here in advance,
// by which a seed set's results hold or do not hold each; then each claim
// over several independent seed sets. The table of claims is in
// claims.cc (kClaims): a new claim is one entry there.
#ifndef UMWELT_EXPERIMENTS_CLAIMS_H_
#define UMWELT_EXPERIMENTS_CLAIMS_H_

#include <string>
#include <vector>

#include "experiments/paper_data.h"

namespace umwelt::experiments {

struct Claim {
  std::string claim;      // the paper's words, shortened
  std::string criterion;  // what was tested
  std::string measured;   // the figures
  bool held = false;
};
// The claims, in the paper's order. A claim whose data is missing (a run
// with other arms) is reported not held, saying so.
std::vector<Claim> EvaluateClaims(const PaperData& data);

// One claim over the seed sets.
struct Verdict {
  std::vector<Claim> per_set;  // seed set 1 first
  int held_in() const;
  // Held in more than half of the seed sets.
  bool held() const { return 2 * held_in() > static_cast<int>(per_set.size()); }
  const Claim& first() const { return per_set.front(); }
};
// EvaluateClaims on each seed set, gathered claim by claim. `sets` must
// not be empty.
std::vector<Verdict> EvaluateSeedSets(const std::vector<PaperData>& sets);

// "held: held in k of n" ("held" or "not held" for one seed set).
std::string HeldIn(const Verdict& v);
// How many of `claims` hold.
int HeldCount(const std::vector<Verdict>& claims);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_CLAIMS_H_
