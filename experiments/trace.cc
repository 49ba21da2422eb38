// Trace rows: from ticks, from recordings, and as CSV. The picture is
// trace_plot.cc's.
#include "experiments/trace.h"

#include <algorithm>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "experiments/spec.h"
#include "server/record/recording.h"
#include "wire/convert.h"

namespace umwelt::experiments {
namespace {

// A CSV field as RFC 4180 has it: quoted when it holds a comma, a quote or
// a line break, its quotes doubled.
std::string CsvField(const std::string& v) {
  if (v.find_first_of(",\"\r\n") == std::string::npos) return v;
  std::string out = "\"";
  for (char c : v) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

// The annotation value names of `rows`, in the order they first appear.
std::vector<std::string> ValueNames(absl::Span<const TraceRow> rows) {
  std::vector<std::string> names;
  std::set<std::string> seen;
  for (const TraceRow& r : rows) {
    for (const v1::AnnotationValue& v : r.annotation.values()) {
      if (seen.insert(v.name()).second) names.push_back(v.name());
    }
  }
  return names;
}

const char* const kFixedColumns[] = {"tick",    "agent",   "experiment",
                                     "success", "valence", "text"};

std::string ColumnOf(const std::string& name) {
  for (const char* fixed : kFixedColumns) {
    if (name == fixed) return absl::StrCat("annotation.", name);
  }
  return name;
}

std::string CsvLine(const TraceRow& r, const std::vector<std::string>& names) {
  std::vector<std::string> fields = {
      absl::StrCat(r.tick),
      CsvField(r.agent),
      r.experiment ? world::ExperimentName(*r.experiment) : "idle",
      r.experiment ? (r.success ? "1" : "0") : "",
      r.valence ? FormatNumber(*r.valence) : "",
      CsvField(r.annotation.text())};
  for (const std::string& name : names) {
    std::string cell;
    for (const v1::AnnotationValue& v : r.annotation.values()) {
      if (v.name() == name) cell = FormatNumber(v.value());
    }
    fields.push_back(cell);
  }
  return absl::StrCat(absl::StrJoin(fields, ","), "\n");
}

// What a recording holds besides its rows: its agents and ticks.
struct Held {
  std::vector<std::string> agents;
  std::optional<uint64_t> first_tick;
  uint64_t last_tick = 0;

  void Agent(const std::string& id) {
    if (std::find(agents.begin(), agents.end(), id) == agents.end()) {
      agents.push_back(id);
    }
  }
};

// Why `selection` kept no row of what `held` holds.
absl::Status NothingKept(const std::string& file, const Held& held,
                         const TraceSelection& selection) {
  if (!selection.agent.empty() &&
      std::find(held.agents.begin(), held.agents.end(), selection.agent) ==
          held.agents.end()) {
    return absl::InvalidArgumentError(absl::StrCat(
        file, " has no agent '", selection.agent, "' (its agents: ",
        held.agents.empty() ? "none" : absl::StrJoin(held.agents, ", "), ")"));
  }
  if (!held.first_tick) {
    return absl::InvalidArgumentError(
        absl::StrCat(file, " holds no tick: nothing to trace"));
  }
  return absl::InvalidArgumentError(absl::StrCat(
      file, " holds ticks ", *held.first_tick, " to ", held.last_tick,
      selection.agent.empty() ? ""
                              : absl::StrCat(" (", selection.agent,
                                             "'s: none "
                                             "in the range)"),
      "; the range asked for (--from-tick ",
      selection.from_tick ? absl::StrCat(*selection.from_tick) : "unset",
      ", --to-tick ",
      selection.to_tick ? absl::StrCat(*selection.to_tick) : "unset",
      ") holds none of them"));
}

}  // namespace

bool TraceSelection::Keeps(uint64_t tick, const std::string& agent_id) const {
  if (from_tick && tick < *from_tick) return false;
  if (to_tick && tick > *to_tick) return false;
  return agent.empty() || agent == agent_id;
}

void AddTraceRows(const v1::Tick& tick, const TraceSelection& selection,
                  const el::Valences& valences, std::vector<TraceRow>* rows) {
  for (const v1::AgentEvent& e : tick.events()) {
    if (!selection.Keeps(tick.tick(), e.agent_id())) continue;
    TraceRow& r = rows->emplace_back();
    r.tick = tick.tick();
    r.agent = e.agent_id();
    auto experiment = wire::FromProto(e.experiment());
    if (!e.idle() && experiment.ok()) {
      r.experiment = *experiment;
      r.success = e.success();
      r.valence = valences.Of(*experiment, e.success());
    }
    r.annotation = e.annotation();
  }
}

absl::StatusOr<std::vector<TraceRow>> ReadRecordingTrace(
    const std::string& file, const TraceSelection& selection,
    const el::Valences& valences) {
  auto reader = record::RecordingReader::OpenFile(file);
  if (!reader.ok()) {
    std::string message(reader.status().message());
    if (message.rfind(file, 0) != 0)
      message = absl::StrCat(file, ": ", message);
    return absl::InvalidArgumentError(message);
  }
  Held held;
  for (const v1::RecordedAgent& a : (*reader)->header().agents()) {
    held.Agent(a.agent_id());
  }
  std::vector<TraceRow> rows;
  v1::RecordingEntry entry;
  while ((*reader)->Next(&entry)) {
    if (entry.has_joined()) held.Agent(entry.joined().agent().agent_id());
    if (!entry.has_tick()) continue;
    const v1::Tick& tick = entry.tick();
    if (!held.first_tick) held.first_tick = tick.tick();
    held.last_tick = tick.tick();
    AddTraceRows(tick, selection, valences, &rows);
  }
  if (!(*reader)->status().ok()) {
    return absl::DataLossError(
        absl::StrCat(file, ": ", (*reader)->status().message()));
  }
  if (rows.empty()) return NothingKept(file, held, selection);
  return rows;
}

std::string TraceCsv(absl::Span<const TraceRow> rows) {
  const std::vector<std::string> names = ValueNames(rows);
  std::vector<std::string> header(std::begin(kFixedColumns),
                                  std::end(kFixedColumns));
  for (const std::string& name : names) {
    header.push_back(CsvField(ColumnOf(name)));
  }
  std::string out = absl::StrCat(absl::StrJoin(header, ","), "\n");
  for (const TraceRow& r : rows) absl::StrAppend(&out, CsvLine(r, names));
  return out;
}

}  // namespace umwelt::experiments
