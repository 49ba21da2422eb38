#include "agents/harness/metrics.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace umwelt::harness {
namespace {

// Ten significant digits: enough for sums over long runs, and short values
// such as -0.3 stay short.
std::string Number(double v) { return absl::StrFormat("%.10g", v); }

std::string Optional(const std::optional<double>& v) {
  return v.has_value() ? Number(*v) : std::string();
}

}  // namespace

void Totals::Add(const TickRecord& r) {
  ++ticks;
  successes += r.success ? 1 : 0;
  negatives += r.negative ? 1 : 0;
  bumps += r.bump ? 1 : 0;
  steps += r.step ? 1 : 0;
  if (r.valence.has_value()) {
    value += *r.valence;
  } else if (r.reward.has_value()) {
    value += *r.reward;
  }
  food_known += r.ate_food.value_or(false) ? 1 : 0;
}

absl::StatusOr<std::unique_ptr<MetricsCsv>> MetricsCsv::Open(
    const std::string& path) {
  std::ofstream out(path, std::ios::out | std::ios::trunc);
  if (!out) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot open the metrics file '", path,
                     "' for writing (does its directory exist?)"));
  }
  out << Header();
  return std::unique_ptr<MetricsCsv>(new MetricsCsv(path, std::move(out)));
}

std::string MetricsCsv::Header() {
  return "kind,tick,seq,experiment,success,valence,reward,negative,bump,step,"
         "food,memory,intention_length,idle\n";
}

std::string MetricsCsv::TickRow(const TickRecord& r) {
  const absl::string_view food =
      !r.ate_food.has_value() ? "" : (*r.ate_food ? "1" : "0");
  std::string intention;
  if (r.intention_length.has_value()) {
    intention = absl::StrCat(*r.intention_length);
  }
  return absl::StrCat(
      "tick,", r.tick, ",", r.seq, ",", world::ExperimentName(r.experiment),
      ",", r.success ? 1 : 0, ",", Optional(r.valence), ",", Optional(r.reward),
      ",", r.negative ? 1 : 0, ",", r.bump ? 1 : 0, ",", r.step ? 1 : 0, ",",
      food, ",", r.memory, ",", intention, ",0\n");
}

std::string MetricsCsv::SummaryRow(const Report& report) {
  const Totals& t = report.totals;
  const bool valence = report.value_kind == ValueKind::kValence;
  std::string intention;
  if (report.policy.longest_intention.has_value()) {
    intention = absl::StrCat(*report.policy.longest_intention);
  }
  return absl::StrCat(
      "summary,", t.ticks, ",", report.last_seq, ",,", t.successes, ",",
      valence ? Number(t.value) : std::string(), ",",
      valence ? std::string() : Number(t.value), ",", t.negatives, ",", t.bumps,
      ",", t.steps, ",", report.score.food(), ",", report.policy.memory, ",",
      intention, ",", report.score.idles(), "\n");
}

void MetricsCsv::WriteTick(const TickRecord& record) {
  out_ << TickRow(record);
}

absl::Status MetricsCsv::WriteSummary(const Report& report) {
  out_ << SummaryRow(report);
  out_.close();
  if (!out_) {
    return absl::InternalError(
        absl::StrCat("writing the metrics file '", path_, "' failed"));
  }
  return absl::OkStatus();
}

}  // namespace umwelt::harness
