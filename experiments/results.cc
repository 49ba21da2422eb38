#include "experiments/results.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "client/config_file.h"
#include "experiments/spec.h"
#include "wire/convert.h"

namespace umwelt::experiments {
namespace {

std::string Path(const std::string& dir, absl::string_view name) {
  return absl::StrCat(dir, "/", name);
}

absl::Status MakeDirs(const std::string& dir) {
  std::string prefix;
  for (absl::string_view part : absl::StrSplit(dir, '/')) {
    absl::StrAppend(&prefix, part, "/");
    if (part.empty() || part == ".") continue;
    if (mkdir(prefix.c_str(), 0755) != 0 && errno != EEXIST) {
      return absl::InvalidArgumentError(absl::StrCat(
          "cannot create the directory ", prefix, ": ", std::strerror(errno)));
    }
  }
  struct stat st;
  if (stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    return absl::InvalidArgumentError(absl::StrCat(dir, " is not a directory"));
  }
  return absl::OkStatus();
}

bool Exists(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0;
}

std::string Optional(const std::optional<double>& v) {
  return v ? FormatNumber(*v) : std::string();
}

// Sums of valences such as -0.3 carry rounding noise in their last bits;
// ten significant digits drop it.
std::string CountFields(const Counts& c) {
  return absl::StrCat(c.food, ",", c.bumps, ",", c.negative_valence, ",",
                      absl::StrFormat("%.10g", c.valence));
}

// The row without its wall_s field, to compare two runs of one trial.
std::string WithoutColumn(const std::vector<std::string>& row, int column) {
  std::vector<std::string> rest;
  for (int i = 0; i < static_cast<int>(row.size()); ++i) {
    if (i != column) rest.push_back(row[i]);
  }
  return absl::StrJoin(rest, ",");
}

uint64_t TrialOf(const std::vector<std::string>& row) {
  uint64_t trial = 0;
  (void)absl::SimpleAtoi(row[0], &trial);
  return trial;
}

absl::Status CheckTrialNumbers(const Table& table, const std::string& path);

// Appends to `text` the rows of `path` (if it exists) of the trials in
// `done`, read with `header`.
absl::Status KeepDoneRows(const std::string& path, absl::string_view header,
                          const absl::flat_hash_set<uint64_t>& done,
                          std::string* text) {
  if (!Exists(path)) return absl::OkStatus();
  auto table = ReadTable(path, header);
  if (!table.ok()) return table.status();
  if (absl::Status s = CheckTrialNumbers(*table, path); !s.ok()) return s;
  for (const auto& row : table->rows) {
    if (done.contains(TrialOf(row))) {
      absl::StrAppend(text, absl::StrJoin(row, ","), "\n");
    }
  }
  return absl::OkStatus();
}

absl::Status CheckTrialNumbers(const Table& table, const std::string& path) {
  for (size_t i = 0; i < table.rows.size(); ++i) {
    uint64_t trial = 0;
    if (!absl::SimpleAtoi(table.rows[i][0], &trial)) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, " line ", i + 2, ": trial '", table.rows[i][0],
                       "' is not a number"));
    }
  }
  return absl::OkStatus();
}

}  // namespace

char EnactionLetter(world::Experiment experiment, bool success) {
  switch (experiment) {
    case world::Experiment::kStep:
      return success ? 'S' : 'b';
    case world::Experiment::kTurnLeft:
      return success ? 'L' : 'l';
    case world::Experiment::kTurnRight:
      return success ? 'R' : 'r';
  }
  return '?';
}

Meter::Meter(const sweep::v1::Valences& v, uint32_t window,
             bool record_enactions)
    : valences_(ElValences(v)),
      window_(window),
      record_enactions_(record_enactions) {}

void Meter::Note(uint64_t tick, char letter) {
  if (!record_enactions_) return;
  std::string& e = result_.enactions;
  if (e.size() <= tick) e.resize(tick + 1, 'i');
  e[tick] = letter;
}

std::array<Counts*, 2> Meter::CountsAt(uint64_t tick) {
  const size_t w = tick / window_;
  if (result_.windows.size() <= w) result_.windows.resize(w + 1);
  return {&result_.total, &result_.windows[w]};
}

void Meter::Add(uint64_t tick, const v1::AgentEvent& event) {
  if (event.idle()) {
    Idled(tick);
    return;
  }
  auto experiment = wire::FromProto(event.experiment());
  if (!experiment.ok()) return;  // the server sends only known experiments
  Enacted(tick, *experiment, event.success(), event.ate_food());
}

void Meter::Enacted(uint64_t tick, world::Experiment experiment, bool success,
                    bool ate_food) {
  const bool step = experiment == world::Experiment::kStep;
  const double valence = valences_.Of(experiment, success);
  for (Counts* c : CountsAt(tick)) {
    ++c->ticks;
    c->food += ate_food ? 1 : 0;
    c->bumps += step && !success ? 1 : 0;
    c->steps += step && success ? 1 : 0;
    c->turns += step ? 0 : 1;
    c->negative_valence += valence < 0 ? 1 : 0;
    c->valence += valence;
  }
  Note(tick, EnactionLetter(experiment, success));
}

void Meter::Idled(uint64_t tick) {
  for (Counts* c : CountsAt(tick)) ++c->idles;
  Note(tick, 'i');
}

void Meter::AddFood(uint64_t tick, uint64_t food) {
  for (Counts* c : CountsAt(tick)) c->food += food;
}

std::string TrialRow(const Sweep& sweep, const Trial& trial,
                     const TrialResult& r) {
  const auto& t = r.total;
  return absl::StrCat(
      trial.number, ",", sweep.spec.arms(trial.arm).label(), ",",
      FormatNumber(trial.alpha), ",",
      trial.depth ? absl::StrCat(*trial.depth) : std::string(), ",",
      Optional(trial.scope), ",", trial.rep, ",", trial.seed, ",", t.ticks, ",",
      CountFields(t), ",", r.memory ? absl::StrCat(*r.memory) : std::string(),
      ",", absl::StrFormat("%.3f", r.wall_s), ",", t.steps, ",", t.turns, ",",
      t.idles, ",",
      r.food_placed ? absl::StrCat(*r.food_placed) : std::string(), "\n");
}

std::string WindowRows(const Sweep& sweep, const Trial& trial,
                       const TrialResult& r) {
  const uint64_t ticks = sweep.spec.ticks();
  const uint64_t window = sweep.spec.window();
  std::string out;
  for (uint64_t k = 0; k * window < ticks; ++k) {
    const Counts c = k < r.windows.size() ? r.windows[k] : Counts();
    absl::StrAppend(&out, trial.number, ",", k, ",", k * window, ",",
                    std::min(ticks, (k + 1) * window), ",", CountFields(c), ",",
                    c.steps, ",", c.turns, "\n");
  }
  return out;
}

std::string EnactionsRow(const Sweep& sweep, const Trial& trial,
                         const TrialResult& r) {
  if (!sweep.spec.arms(trial.arm).record_enactions()) return "";
  std::string letters = r.enactions;
  letters.resize(sweep.spec.ticks(), 'i');
  return absl::StrCat(trial.number, ",", letters, "\n");
}

bool RecordsEnactions(const sweep::v1::SweepSpec& spec) {
  for (const auto& arm : spec.arms()) {
    if (arm.record_enactions()) return true;
  }
  return false;
}

int Table::Column(absl::string_view name) const {
  for (size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == name) return static_cast<int>(i);
  }
  return -1;
}

absl::StatusOr<Table> ReadTable(const std::string& path,
                                absl::string_view expected_header) {
  auto text = client::ReadTextFile(path);
  if (!text.ok()) return text.status();
  Table table;
  std::vector<absl::string_view> lines = absl::StrSplit(*text, '\n');
  // The element after the last '\n' is empty, or a torn line.
  lines.pop_back();
  if (lines.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": no header line"));
  }
  if (!expected_header.empty() && lines[0] != expected_header) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, " line 1: the header is '", lines[0],
                     "'; expected '", expected_header, "'"));
  }
  table.columns = absl::StrSplit(lines[0], ',');
  for (size_t i = 1; i < lines.size(); ++i) {
    std::vector<std::string> fields = absl::StrSplit(lines[i], ',');
    if (fields.size() != table.columns.size()) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, " line ", i + 1, ": ", fields.size(),
                       " fields; the header has ", table.columns.size()));
    }
    table.rows.push_back(std::move(fields));
  }
  return table;
}

absl::Status WriteFileAtomically(const std::string& path,
                                 absl::string_view text) {
  const std::string temp = absl::StrCat(path, ".tmp");
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.close();
    if (!out) {
      return absl::InternalError(absl::StrCat("cannot write ", temp));
    }
  }
  if (std::rename(temp.c_str(), path.c_str()) != 0) {
    return absl::InternalError(absl::StrCat("cannot rename ", temp, " to ",
                                            path, ": ", std::strerror(errno)));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<ResultsDir>> ResultsDir::Open(
    const std::string& dir, const Sweep& sweep, const std::string& spec_text,
    Mode mode) {
  if (absl::Status s = MakeDirs(dir); !s.ok()) return s;
  std::unique_ptr<ResultsDir> results(new ResultsDir(dir, sweep));
  const std::string spec_path = Path(dir, "spec.txtpb");
  const std::string trials_path = Path(dir, "trials.csv");
  const std::string windows_path = Path(dir, "windows.csv");
  const std::string enactions_path = Path(dir, "enactions.csv");
  const bool enactions = RecordsEnactions(sweep.spec);

  std::string trials_text = absl::StrCat(kTrialsHeader, "\n");
  std::string windows_text = absl::StrCat(kWindowsHeader, "\n");
  std::string enactions_text = absl::StrCat(kEnactionsHeader, "\n");
  if (Exists(trials_path) && mode != Mode::kOverwrite) {
    auto trials = ReadTable(trials_path, kTrialsHeader);
    if (!trials.ok()) return trials.status();
    if (mode == Mode::kNew && !trials->rows.empty()) {
      return absl::FailedPreconditionError(absl::StrCat(
          dir, " already holds ", trials->rows.size(),
          " trials of a sweep; add --resume to continue it, or choose "
          "another --out"));
    }
    if (mode == Mode::kResume) {
      auto old_spec = client::ReadTextFile(spec_path);
      if (!old_spec.ok() || *old_spec != spec_text) {
        return absl::FailedPreconditionError(absl::StrCat(
            dir, " holds a sweep of another spec (", spec_path,
            " differs); resume with the same spec and --agent-cmd, or choose "
            "another --out"));
      }
      if (absl::Status s = CheckTrialNumbers(*trials, trials_path); !s.ok()) {
        return s;
      }
      for (const auto& row : trials->rows) {
        if (!results->done_.insert(TrialOf(row)).second) {
          return absl::InvalidArgumentError(
              absl::StrCat(trials_path, ": trial ", row[0], " appears twice"));
        }
        absl::StrAppend(&trials_text, absl::StrJoin(row, ","), "\n");
      }
      for (auto [path, header, text] :
           {std::tuple{windows_path, kWindowsHeader, &windows_text},
            std::tuple{enactions_path, kEnactionsHeader, &enactions_text}}) {
        if (absl::Status s = KeepDoneRows(path, header, results->done_, text);
            !s.ok()) {
          return s;
        }
      }
    }
  }
  // Rewritten whole: what is kept of an earlier run, without torn lines or
  // the rows of unfinished trials.
  std::vector<std::pair<std::string, std::string>> files = {
      {spec_path, spec_text},
      {trials_path, trials_text},
      {windows_path, windows_text}};
  if (enactions) files.emplace_back(enactions_path, enactions_text);
  for (const auto& [path, text] : files) {
    if (absl::Status s = WriteFileAtomically(path, text); !s.ok()) return s;
  }
  results->trials_ = std::fopen(trials_path.c_str(), "a");
  results->windows_ = std::fopen(windows_path.c_str(), "a");
  if (enactions) results->enactions_ = std::fopen(enactions_path.c_str(), "a");
  if (results->trials_ == nullptr || results->windows_ == nullptr ||
      (enactions && results->enactions_ == nullptr)) {
    return absl::InternalError(
        absl::StrCat("cannot open the CSV files in ", dir,
                     " for appending: ", std::strerror(errno)));
  }
  return results;
}

ResultsDir::~ResultsDir() {
  absl::MutexLock lock(&mu_);
  for (FILE* f : {trials_, windows_, enactions_}) {
    if (f != nullptr) std::fclose(f);
  }
}

bool ResultsDir::Done(uint64_t trial) const {
  absl::MutexLock lock(&mu_);
  return done_.contains(trial);
}

uint64_t ResultsDir::done_count() const {
  absl::MutexLock lock(&mu_);
  return done_.size();
}

absl::Status ResultsDir::Append(const Trial& trial, const TrialResult& result) {
  const std::string windows = WindowRows(sweep_, trial, result);
  const std::string enactions = EnactionsRow(sweep_, trial, result);
  const std::string row = TrialRow(sweep_, trial, result);
  absl::MutexLock lock(&mu_);
  for (auto [file, text, name] :
       {std::tuple{windows_, &windows, "windows.csv"},
        std::tuple{enactions_, &enactions, "enactions.csv"},
        std::tuple{trials_, &row, "trials.csv"}}) {
    if (text->empty()) continue;
    if (std::fwrite(text->data(), 1, text->size(), file) != text->size() ||
        std::fflush(file) != 0) {
      return absl::InternalError(absl::StrCat("cannot write ", Path(dir_, name),
                                              ": ", std::strerror(errno)));
    }
  }
  done_.insert(trial.number);
  return absl::OkStatus();
}

std::vector<uint64_t> TrialNumbers(const sweep::v1::SweepSpec& spec) {
  std::vector<uint64_t> numbers;
  uint64_t first = 0;
  for (const auto& arm : spec.arms()) {
    const uint64_t n = static_cast<uint64_t>(arm.alpha().values_size()) *
                       std::max(1, arm.depth().values_size()) *
                       std::max(1, arm.scope().values_size()) *
                       spec.repetitions();
    for (uint64_t k = 0; !arm.skipped() && k < n; ++k) {
      numbers.push_back(first + k);
    }
    first += n;
  }
  return numbers;
}

namespace {

// The rows of the directories merged so far.
struct MergedRows {
  std::string spec_text;  // the first directory's spec.txtpb
  // trial -> its row; (trial, window) -> its row.
  std::map<uint64_t, std::vector<std::string>> trials;
  std::map<std::pair<uint64_t, uint64_t>, std::vector<std::string>> windows;
  bool has_enactions = false;  // the spec records enactions
  std::map<uint64_t, std::vector<std::string>> enactions;
};

// Adds `dir`'s trial rows to `merged` (and their numbers to `done`); a
// trial already there must have the same results, but for its wall time.
absl::Status MergeTrialRows(const std::string& dir, const Table& table,
                            MergedRows* merged,
                            absl::flat_hash_set<uint64_t>* done) {
  const int wall_column = table.Column("wall_s");
  for (const auto& row : table.rows) {
    const uint64_t trial = TrialOf(row);
    done->insert(trial);
    auto [it, inserted] = merged->trials.emplace(trial, row);
    if (!inserted && WithoutColumn(it->second, wall_column) !=
                         WithoutColumn(row, wall_column)) {
      return absl::FailedPreconditionError(
          absl::StrCat("trial ", trial, " has different results in ", dir,
                       " than in an earlier directory"));
    }
  }
  return absl::OkStatus();
}

// Adds `dir`'s window rows of the trials it finished (`done`) to `merged`;
// a window already there must be the same.
absl::Status MergeWindowRows(const std::string& dir, const Table& table,
                             const absl::flat_hash_set<uint64_t>& done,
                             MergedRows* merged) {
  for (const auto& row : table.rows) {
    const uint64_t trial = TrialOf(row);
    if (!done.contains(trial)) continue;  // unfinished there
    uint64_t window = 0;
    (void)absl::SimpleAtoi(row[1], &window);
    auto [it, inserted] =
        merged->windows.emplace(std::pair{trial, window}, row);
    if (!inserted && it->second != row) {
      return absl::FailedPreconditionError(absl::StrCat(
          "trial ", trial, " window ", window, " has different results in ",
          dir, " than in an earlier directory"));
    }
  }
  return absl::OkStatus();
}

// Adds `dir`'s enactions.csv rows of the trials it finished (`done`) to
// `merged`, when the spec records enactions; a row already there must be
// the same.
absl::Status MergeEnactionRows(const std::string& dir,
                               const absl::flat_hash_set<uint64_t>& done,
                               MergedRows* merged) {
  auto parsed = ParseSweepSpec(merged->spec_text, Path(dir, "spec.txtpb"));
  if (!parsed.ok()) return parsed.status();
  merged->has_enactions = RecordsEnactions(*parsed);
  if (!merged->has_enactions) return absl::OkStatus();
  const std::string path = Path(dir, "enactions.csv");
  auto table = ReadTable(path, kEnactionsHeader);
  if (!table.ok()) return table.status();
  if (absl::Status s = CheckTrialNumbers(*table, path); !s.ok()) return s;
  for (const auto& row : table->rows) {
    const uint64_t trial = TrialOf(row);
    if (!done.contains(trial)) continue;
    auto [it, inserted] = merged->enactions.emplace(trial, row);
    if (!inserted && it->second != row) {
      return absl::FailedPreconditionError(
          absl::StrCat("trial ", trial, " has different enactions in ", dir,
                       " than in an earlier directory"));
    }
  }
  return absl::OkStatus();
}

// Adds the results directory `dir` to `merged`. The first directory's
// spec is the merge's (`first`); every other one must hold the same as
// `first_dir`.
absl::Status MergeDir(const std::string& dir, bool first,
                      const std::string& first_dir, MergedRows* merged) {
  auto text = client::ReadTextFile(Path(dir, "spec.txtpb"));
  if (!text.ok()) return text.status();
  if (first) {
    merged->spec_text = *text;
  } else if (*text != merged->spec_text) {
    return absl::FailedPreconditionError(
        absl::StrCat(Path(dir, "spec.txtpb"), " differs from ",
                     Path(first_dir, "spec.txtpb"),
                     ": only runs of one spec can be merged"));
  }
  auto t = ReadTable(Path(dir, "trials.csv"), kTrialsHeader);
  if (!t.ok()) return t.status();
  auto w = ReadTable(Path(dir, "windows.csv"), kWindowsHeader);
  if (!w.ok()) return w.status();
  for (const auto* table : {&*t, &*w}) {
    if (absl::Status s = CheckTrialNumbers(
            *table, Path(dir, table == &*t ? "trials.csv" : "windows.csv"));
        !s.ok()) {
      return s;
    }
  }
  absl::flat_hash_set<uint64_t> done;
  if (absl::Status s = MergeTrialRows(dir, *t, merged, &done); !s.ok()) {
    return s;
  }
  if (absl::Status s = MergeWindowRows(dir, *w, done, merged); !s.ok()) {
    return s;
  }
  return MergeEnactionRows(dir, done, merged);
}

// The trials of the spec that no directory holds, into `missing`;
// FAILED_PRECONDITION for a row of a trial the spec does not have.
absl::Status FindMissing(const MergedRows& merged, const std::string& spec_path,
                         std::vector<uint64_t>* missing) {
  auto parsed = ParseSweepSpec(merged.spec_text, spec_path);
  if (!parsed.ok()) return parsed.status();
  missing->clear();
  const std::vector<uint64_t> numbers = TrialNumbers(*parsed);
  const absl::flat_hash_set<uint64_t> expected(numbers.begin(), numbers.end());
  for (uint64_t k : numbers) {
    if (!merged.trials.contains(k)) missing->push_back(k);
  }
  for (const auto& [trial, row] : merged.trials) {
    if (!expected.contains(trial)) {
      return absl::FailedPreconditionError(
          absl::StrCat("trial ", trial, " is not a trial of the spec (it runs ",
                       numbers.size(), ")"));
    }
  }
  return absl::OkStatus();
}

// Writes the spec and the merged rows, ordered by trial, into `out`.
absl::Status WriteMerged(const MergedRows& merged, const std::string& out) {
  if (absl::Status s = MakeDirs(out); !s.ok()) return s;
  std::string trials_text = absl::StrCat(kTrialsHeader, "\n");
  for (const auto& [trial, row] : merged.trials) {
    absl::StrAppend(&trials_text, absl::StrJoin(row, ","), "\n");
  }
  std::string windows_text = absl::StrCat(kWindowsHeader, "\n");
  for (const auto& [key, row] : merged.windows) {
    absl::StrAppend(&windows_text, absl::StrJoin(row, ","), "\n");
  }
  std::string enactions_text = absl::StrCat(kEnactionsHeader, "\n");
  for (const auto& [trial, row] : merged.enactions) {
    absl::StrAppend(&enactions_text, absl::StrJoin(row, ","), "\n");
  }
  std::vector<std::pair<const char*, const std::string*>> files = {
      {"spec.txtpb", &merged.spec_text},
      {"trials.csv", &trials_text},
      {"windows.csv", &windows_text}};
  if (merged.has_enactions)
    files.emplace_back("enactions.csv", &enactions_text);
  for (const auto& [name, text] : files) {
    if (absl::Status s = WriteFileAtomically(Path(out, name), *text); !s.ok()) {
      return s;
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status Merge(const std::vector<std::string>& dirs, const std::string& out,
                   std::vector<uint64_t>* missing) {
  if (dirs.empty()) {
    return absl::InvalidArgumentError("merge needs at least one directory");
  }
  MergedRows merged;
  for (size_t i = 0; i < dirs.size(); ++i) {
    if (absl::Status s = MergeDir(dirs[i], i == 0, dirs.front(), &merged);
        !s.ok()) {
      return s;
    }
  }
  if (absl::Status s =
          FindMissing(merged, Path(dirs.front(), "spec.txtpb"), missing);
      !s.ok()) {
    return s;
  }
  return WriteMerged(merged, out);
}

}  // namespace umwelt::experiments
