#include "experiments/statistics.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_format.h"
#include "world/rng.h"

namespace umwelt::experiments {

double SampleStats::se() const {
  return n == 0 ? 0 : sd / std::sqrt(static_cast<double>(n));
}

double Median(std::vector<double> values) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const size_t m = values.size() / 2;
  return values.size() % 2 == 1 ? values[m] : (values[m - 1] + values[m]) / 2;
}

SampleStats Summarize(const std::vector<double>& values) {
  SampleStats s;
  s.n = values.size();
  if (values.empty()) return s;
  s.min = s.max = values[0];
  double sum = 0;
  for (double v : values) {
    sum += v;
    s.min = std::min(s.min, v);
    s.max = std::max(s.max, v);
  }
  s.mean = sum / static_cast<double>(s.n);
  if (s.n > 1) {
    double sq = 0;
    for (double v : values) sq += (v - s.mean) * (v - s.mean);
    s.sd = std::sqrt(sq / static_cast<double>(s.n - 1));
  }
  return s;
}

std::string MeanSd(const SampleStats& s) {
  return absl::StrFormat("%.1f ± %.1f", s.mean, s.sd);
}

double TwoSe(const SampleStats& a, const SampleStats& b) {
  return 2 * std::sqrt(a.se() * a.se() + b.se() * b.se());
}

bool Beats(const SampleStats& a, const SampleStats& b) {
  return a.mean - b.mean > TwoSe(a, b);
}

Ratio SdRatio(const std::vector<double>& first, const std::vector<double>& last,
              int resamples, uint64_t seed) {
  auto ratio = [](const std::vector<double>& a, const std::vector<double>& b) {
    const double sa = Summarize(a).sd;
    return sa > 0 ? Summarize(b).sd / sa : 0.0;
  };
  Ratio r;
  r.value = ratio(first, last);
  const size_t n = std::min(first.size(), last.size());
  if (n < 2 || resamples < 1) return r;
  world::Rng rng(seed);
  std::vector<double> ratios, a(n), b(n);
  ratios.reserve(static_cast<size_t>(resamples));
  for (int i = 0; i < resamples; ++i) {
    for (size_t j = 0; j < n; ++j) {
      const size_t k = static_cast<size_t>(rng.Uniform(n));
      a[j] = first[k];
      b[j] = last[k];
    }
    ratios.push_back(ratio(a, b));
  }
  std::sort(ratios.begin(), ratios.end());
  const auto at = [&](double q) {
    return ratios[static_cast<size_t>(q * static_cast<double>(resamples - 1))];
  };
  r.low = at(0.025);
  r.high = at(0.975);
  return r;
}

std::pair<double, double> Slope(
    const std::vector<std::pair<double, double>>& points) {
  double mx = 0, my = 0;
  for (auto [x, y] : points) {
    mx += x;
    my += y;
  }
  const double n = static_cast<double>(points.size());
  mx /= n;
  my /= n;
  double sxx = 0, sxy = 0;
  for (auto [x, y] : points) {
    sxx += (x - mx) * (x - mx);
    sxy += (x - mx) * (y - my);
  }
  const double slope = sxx > 0 ? sxy / sxx : 0;
  double sse = 0;
  for (auto [x, y] : points) {
    const double r = y - (my + slope * (x - mx));
    sse += r * r;
  }
  const double se = sxx > 0 && n > 2 ? std::sqrt(sse / (n - 2) / sxx) : 0;
  return {slope, se};
}

}  // namespace umwelt::experiments
