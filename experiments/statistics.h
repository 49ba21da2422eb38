// The statistics the reports are made of: a sample's mean, median and
// spread, the ratio of two paired samples' spreads with a bootstrap
// interval, a least-squares slope, and "a beats b" by two standard errors.
// Pure functions.
#ifndef UMWELT_EXPERIMENTS_STATISTICS_H_
#define UMWELT_EXPERIMENTS_STATISTICS_H_

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace umwelt::experiments {

// Mean and spread of a sample.
struct SampleStats {
  uint64_t n = 0;
  double mean = 0;
  double sd = 0;  // sample standard deviation (n − 1); 0 when n < 2
  double min = 0;
  double max = 0;
  double se() const;  // sd / √n
};
SampleStats Summarize(const std::vector<double>& values);
// The middle value (the mean of the two middle ones for an even count);
// 0 for an empty sample.
double Median(std::vector<double> values);

// "12.3 ± 4.5": mean ± sd, one decimal each.
std::string MeanSd(const SampleStats& s);
// 2 standard errors of the difference of two means.
double TwoSe(const SampleStats& a, const SampleStats& b);
// "a beats b": a's mean is above b's by more than 2 SE of the difference.
bool Beats(const SampleStats& a, const SampleStats& b);

// The ratio sd(last) / sd(first) of paired samples (run i gave first[i]
// and last[i]) and its 95 % percentile bootstrap interval: `resamples`
// resamplings of the runs, drawn from a world::Rng seeded with `seed`.
struct Ratio {
  double value = 0;
  double low = 0;
  double high = 0;
};
Ratio SdRatio(const std::vector<double>& first, const std::vector<double>& last,
              int resamples = 2000, uint64_t seed = 1);

// The least-squares slope of y against x over `points` and its standard
// error (0 for fewer than 3 points or no spread in x).
std::pair<double, double> Slope(
    const std::vector<std::pair<double, double>>& points);

}  // namespace umwelt::experiments

#endif  // UMWELT_EXPERIMENTS_STATISTICS_H_
