// The picture of a trace: a gnuplot script of polygons (the glyphs),
// boxes (the valence bars) and arrows (the brackets), one band per agent
// and row of ticks_per_row ticks, top to bottom.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "experiments/gnuplot.h"
#include "experiments/results.h"
#include "experiments/trace.h"

namespace umwelt::experiments {
namespace {

// Pixels: a tick's column, a band, the margins around the plot.
constexpr int kColumnPx = 14;
constexpr int kBandPx = 80;
constexpr int kLeftPx = 150, kRightPx = 30, kTopPx = 50, kBottomPx = 90;
constexpr int kMinWidthPx = 760;
// A band's height in plot units, and where its parts sit in it.
// From the valence baseline up: the bars, the glyphs, the brackets and
// their labels.
constexpr double kBand = 3.4;
constexpr double kBaseline = 0.7;   // of the valence bars, in the band
constexpr double kBarReach = 0.6;   // the largest |valence|'s bar
constexpr double kMinBar = 0.08;    // a valence other than 0, however small
constexpr double kGlyphY = 1.05;    // the glyphs' centre
constexpr double kGlyph = 0.26;     // half a glyph's height
constexpr double kBracketY = 1.65;  // a bracket's line
constexpr double kLabelY = 2.0;     // its label's centre
constexpr double kRaise = 0.32;     // every other label's, above that

const char* const kStepColor = "#1f4e99";
const char* const kLeftColor = "#0f8a7e";
const char* const kRightColor = "#7b3fb5";
const char* const kBracketColor = "#333333";
const char* const kRandomColor = "#d97706";

const char* ColorOf(world::Experiment e) {
  switch (e) {
    case world::Experiment::kStep:
      return kStepColor;
    case world::Experiment::kTurnLeft:
      return kLeftColor;
    case world::Experiment::kTurnRight:
      return kRightColor;
  }
  return kStepColor;
}

// A band: one agent's ticks of one row.
struct BandKey {
  uint64_t row = 0;
  size_t agent = 0;  // in the order agents first appear
  bool operator<(const BandKey& o) const {
    return row != o.row ? row < o.row : agent < o.agent;
  }
};

// The bands of `rows`, top to bottom, and which one each row is in.
struct Layout {
  uint32_t width = 100;  // ticks per band
  std::vector<std::string> agents;
  std::map<BandKey, int> bands;  // band index, 0 at the top
  double valence_scale = 1;      // the largest |valence|

  int BandOf(const TraceRow& r) const {
    return bands.at({r.tick / width, AgentIndex(r.agent)});
  }
  size_t AgentIndex(const std::string& agent) const {
    return static_cast<size_t>(std::find(agents.begin(), agents.end(), agent) -
                               agents.begin());
  }
  int column(uint64_t tick) const { return static_cast<int>(tick % width); }
  // The y of a band's valence baseline (band 0 is at the top).
  double Base(int band) const {
    return (static_cast<double>(bands.size()) - 1 - band) * kBand + kBaseline;
  }
};

Layout LayoutOf(absl::Span<const TraceRow> rows, const TraceOptions& options) {
  Layout l;
  l.width = options.ticks_per_row;
  const el::Valences& v = options.valences;
  l.valence_scale = std::max({std::abs(v.step_ok), std::abs(v.step_fail),
                              std::abs(v.turn_left), std::abs(v.turn_right)});
  for (const TraceRow& r : rows) {
    if (l.AgentIndex(r.agent) == l.agents.size()) l.agents.push_back(r.agent);
    if (r.valence)
      l.valence_scale = std::max(l.valence_scale, std::abs(*r.valence));
    l.bands.emplace(BandKey{r.tick / l.width, l.AgentIndex(r.agent)}, 0);
  }
  if (!(l.valence_scale > 0)) l.valence_scale = 1;
  int index = 0;
  for (auto& [key, band] : l.bands) band = index++;
  return l;
}

// A string as a gnuplot single-quoted literal (a quote doubled; control
// characters as spaces).
std::string Quote(const std::string& text) {
  std::string out = "'";
  for (char c : text) {
    if (c == '\'') out += '\'';
    out += static_cast<unsigned char>(c) < 0x20 ? ' ' : c;
  }
  return out + "'";
}

std::string Num(double v) { return absl::StrFormat("%.4g", v); }

// The corners of an experiment's glyph centred on (x, y), `w` wide and
// `h` high: a triangle that points up for a step and to the side of a
// turn.
struct Triangle {
  double x[3], y[3];
};
Triangle GlyphOf(world::Experiment e, double x, double y, double w, double h) {
  if (e == world::Experiment::kStep) {
    return {{x - w / 2, x + w / 2, x}, {y - h / 2, y - h / 2, y + h / 2}};
  }
  const double d = e == world::Experiment::kTurnLeft ? -1 : 1;
  return {{x - d * w / 2, x - d * w / 2, x + d * w / 2},
          {y - h / 2, y + h / 2, y}};
}

// A gnuplot polygon object's corners; `screen` gives them in screen units.
std::string Polygon(const Triangle& t, bool screen) {
  const char* system = screen ? "screen " : "";
  std::string out = "polygon";
  for (int i = 0; i <= 3; ++i) {
    absl::StrAppend(&out, i == 0 ? " from " : " to ", system,
                    absl::StrFormat("%.4f", t.x[i % 3]), ",", system,
                    absl::StrFormat("%.4f", t.y[i % 3]));
  }
  return out;
}

// The object that draws a glyph.
std::string GlyphObject(int tag, world::Experiment e, bool filled,
                        const Triangle& t, bool screen) {
  return absl::StrCat("set object ", tag, " ", Polygon(t, screen), " front ",
                      filled ? "fs solid 1.0" : "fs empty", " fc rgb '",
                      ColorOf(e), "' lw 1.5\n");
}

// The glyphs as objects, the valence bars as data rows (x y dx dy colour).
void Glyphs(absl::Span<const TraceRow> rows, const Layout& l,
            std::string* script, std::string* data) {
  int object = 1;
  for (const TraceRow& r : rows) {
    const int band = l.BandOf(r);
    const double x = l.column(r.tick);
    const double base = l.Base(band);
    if (!r.experiment) {  // idle: a grey dash
      absl::StrAppend(script, "set arrow from ", Num(x - 0.3), ",",
                      Num(base + kGlyphY), " to ", Num(x + 0.3), ",",
                      Num(base + kGlyphY), " nohead lc rgb '#999999' lw 2\n");
      continue;
    }
    absl::StrAppend(
        script,
        GlyphObject(object++, *r.experiment, r.success,
                    GlyphOf(*r.experiment, x, base + kGlyphY, 0.68, 2 * kGlyph),
                    /*screen=*/false));
    double h = kBarReach * r.valence.value_or(0) / l.valence_scale;
    if (h != 0 && std::abs(h) < kMinBar) h = h < 0 ? -kMinBar : kMinBar;
    absl::StrAppend(data, Num(x), " ", Num(base + h / 2), " 0.36 ",
                    Num(std::abs(h) / 2), " ", h >= 0 ? 0x2ea043 : 0xd1242f,
                    "\n");
  }
}

// One agent's rows, in tick order.
using AgentRows = std::vector<const TraceRow*>;

std::map<std::string, AgentRows> ByAgent(absl::Span<const TraceRow> rows) {
  std::map<std::string, AgentRows> out;
  for (const TraceRow& r : rows) out[r.agent].push_back(&r);
  for (auto& [agent, list] : out) {
    std::stable_sort(
        list.begin(), list.end(),
        [](const TraceRow* a, const TraceRow* b) { return a->tick < b->tick; });
  }
  return out;
}

std::optional<double> ValueOf(const v1::Annotation& a, const char* name) {
  for (const v1::AnnotationValue& v : a.values()) {
    if (v.name() == name) return v.value();
  }
  return std::nullopt;
}

// An intention enacted over consecutive ticks of one agent: rows
// [first, last] of its AgentRows.
struct Intention {
  size_t first = 0, last = 0;
  bool started = false;      // its first step is in the rows
  bool completed = false;    // its last step is, and it got there
  bool as_intended = false;  // and every step's result was the one intended
  bool going = false;        // it was still being enacted at the last row
  bool random = false;
};

// The names Memory::Label (agents/el/memory.h) gives primitives, and the
// letters a short label writes them with.
constexpr std::pair<const char*, char> kPrimitives[] = {
    {"step_ok", 'S'},        {"step_fail", 'B'},  {"turn_left", 'L'},
    {"turn_left_fail", 'l'}, {"turn_right", 'R'}, {"turn_right_fail", 'r'}};

std::optional<char> LetterOf(absl::string_view name) {
  for (const auto& [n, letter] : kPrimitives) {
    if (name == n) return letter;
  }
  return std::nullopt;
}

// The primitives a label of the EL memory names, in enaction order; empty
// when it is not such a label.
std::vector<std::string> PrimitivesOf(const std::string& text) {
  std::vector<std::string> out;
  for (absl::string_view token :
       absl::StrSplit(text, absl::ByAnyChar("<> "), absl::SkipEmpty())) {
    if (!LetterOf(token)) return {};
    out.emplace_back(token);
  }
  return out;
}

// The primitive a row enacted, as the EL memory names it.
std::string EnactedName(const TraceRow& r) {
  if (*r.experiment == world::Experiment::kStep) {
    return r.success ? "step_ok" : "step_fail";
  }
  const std::string turn = world::ExperimentName(*r.experiment);
  return r.success ? turn : turn + "_fail";
}

// Whether a row's result was not the one its intention's label intended
// at its step (false when the label does not say).
bool Unexpected(const TraceRow& r, double step, double length) {
  const std::vector<std::string> plan = PrimitivesOf(r.annotation.text());
  if (plan.size() != length || step < 0 || step >= length) return false;
  return plan[static_cast<size_t>(step)] != EnactedName(r);
}

// An EL label in letters ("<turn_left <step_ok step_ok>>" is "<L<SS>>");
// other texts as they are.
std::string ShortLabel(const std::string& text) {
  if (PrimitivesOf(text).empty()) return text;
  std::string out;
  for (absl::string_view token : absl::StrSplit(text, ' ')) {
    for (size_t i = 0; i < token.size();) {
      const size_t end = token.find_first_of("<>", i);
      if (end == i) {
        out += token[i++];
        continue;
      }
      const absl::string_view name = token.substr(
          i,
          end == absl::string_view::npos ? absl::string_view::npos : end - i);
      out += LetterOf(name).value_or('?');
      i = end == absl::string_view::npos ? token.size() : end;
    }
  }
  return out;
}

// Whether `r` continues the intention whose last row is `prev`: the next
// tick, the same text, the next step.
bool Continues(const TraceRow& prev, const TraceRow& r, double step) {
  const auto prev_step = ValueOf(prev.annotation, "step");
  return step > 0 && prev_step && *prev_step + 1 == step &&
         prev.tick + 1 == r.tick &&
         prev.annotation.text() == r.annotation.text();
}

// The intentions of one agent's rows: runs of rows with the same text
// whose "step" grows by one from tick to tick.
std::vector<Intention> Intentions(const AgentRows& rows) {
  std::vector<Intention> out;
  bool open = false;
  for (size_t i = 0; i < rows.size(); ++i) {
    const TraceRow& r = *rows[i];
    const auto step = ValueOf(r.annotation, "step");
    const auto length = ValueOf(r.annotation, "length");
    if (!step || !length || !r.experiment) {
      open = false;
      continue;
    }
    const bool completed = *step + 1 >= *length;
    const bool expected = !Unexpected(r, *step, *length);
    if (open && Continues(*rows[out.back().last], r, *step)) {
      Intention& in = out.back();
      in.last = i;
      in.completed = completed;
      in.as_intended = in.as_intended && expected && completed;
      continue;
    }
    Intention in;
    in.first = in.last = i;
    in.started = *step == 0;
    in.completed = completed;
    in.as_intended = expected && completed;
    in.random = ValueOf(r.annotation, "random").value_or(0) != 0;
    out.push_back(in);
    open = true;
  }
  // An intention whose steps all went as intended so far is still going
  // at the end of the rows: not a failure.
  if (!out.empty() && out.back().last + 1 == rows.size() &&
      !out.back().completed) {
    const Intention& in = out.back();
    bool expected = true;
    for (size_t i = in.first; i <= in.last; ++i) {
      expected = expected &&
                 !Unexpected(*rows[i], *ValueOf(rows[i]->annotation, "step"),
                             *ValueOf(rows[i]->annotation, "length"));
    }
    out.back().going = expected;
  }
  return out;
}

// The label that fits over `columns` columns.
std::string Fit(const std::string& text, int columns) {
  const size_t room = static_cast<size_t>(columns * kColumnPx / 6);
  if (text.size() <= room) return text;
  if (room < 4) return std::string();
  return text.substr(0, room - 3) + "...";
}

// One bracket's piece within a band, over the rows a to b; its label
// `raised` a little, so that the labels of neighbours do not touch.
void BracketPiece(const Intention& in, const TraceRow& a, const TraceRow& b,
                  bool opens, bool closes, bool raised, const Layout& l,
                  std::string* script) {
  const double y = l.Base(l.BandOf(a)) + kBracketY;
  const double x0 = l.column(a.tick) - 0.42, x1 = l.column(b.tick) + 0.42;
  const std::string style = absl::StrCat(
      " nohead lw 1.5 lc rgb '", in.random ? kRandomColor : kBracketColor, "'",
      in.as_intended || in.going ? "" : " dt 2");
  auto line = [&](double xa, double ya, double xb, double yb) {
    absl::StrAppend(script, "set arrow from ", Num(xa), ",", Num(ya), " to ",
                    Num(xb), ",", Num(yb), style, "\n");
  };
  line(x0, y, x1, y);
  if (opens && in.started) line(x0, y, x0, y - 0.22);
  if (closes && in.completed) line(x1, y, x1, y - 0.22);
  if (!opens) return;
  const std::string label = Fit(ShortLabel(a.annotation.text()),
                                l.column(b.tick) - l.column(a.tick) + 1);
  if (label.empty()) return;
  absl::StrAppend(script, "set label ", Quote(label), " at ",
                  Num((x0 + x1) / 2), ",",
                  Num(y - kBracketY + kLabelY + (raised ? kRaise : 0)),
                  " center front font ',7' tc rgb '#333333'\n");
}

// The brackets: each intention split where it crosses into the next row.
void Brackets(absl::Span<const TraceRow> rows, const Layout& l,
              std::string* script) {
  for (const auto& [agent, list] : ByAgent(rows)) {
    bool raised = false;
    for (const Intention& in : Intentions(list)) {
      raised = !raised;
      size_t from = in.first;
      for (size_t i = in.first; i <= in.last; ++i) {
        const bool row_ends = i == in.last || list[i + 1]->tick / l.width !=
                                                  list[i]->tick / l.width;
        if (!row_ends) continue;
        BracketPiece(in, *list[from], *list[i], from == in.first, i == in.last,
                     raised, l, script);
        from = i + 1;
      }
    }
  }
}

// Lines as one gnuplot double-quoted literal (in which "\n" breaks the
// line).
std::string DoubleQuoted(std::initializer_list<std::string> lines) {
  std::string out = "\"";
  bool first = true;
  for (const std::string& line : lines) {
    if (!first) out += "\\n";
    first = false;
    for (char c : line) {
      if (c == '"' || c == '\\') out += '\\';
      out += static_cast<unsigned char>(c) < 0x20 ? ' ' : c;
    }
  }
  return out + "\"";
}

// The tics naming each band, and the lines between the bands.
void Bands(const Layout& l, std::string* script) {
  std::string tics;
  for (const auto& [key, band] : l.bands) {
    const uint64_t first = key.row * l.width;
    absl::StrAppend(
        &tics, tics.empty() ? "" : ", ",
        DoubleQuoted({l.agents[key.agent],
                      absl::StrCat("ticks ", first, "-", first + l.width - 1)}),
        " ", Num(l.Base(band) + 0.5));
    absl::StrAppend(script, "set arrow from -0.5,", Num(l.Base(band)), " to ",
                    l.width - 0.5, ",", Num(l.Base(band)),
                    " nohead back lc rgb '#bbbbbb' lw 0.5\n");
    if (band > 0) {
      const double top = l.Base(band) - kBaseline + kBand;
      absl::StrAppend(script, "set arrow from -0.5,", Num(top), " to ",
                      l.width - 0.5, ",", Num(top),
                      " nohead back lc rgb '#666666' lw 1\n");
    }
  }
  absl::StrAppend(script, "set ytics (", tics, ") nomirror out scale 0\n");
}

// A key below the plot: each glyph, filled and hollow, the bars, the
// brackets.
void Key(const TraceSize& size, std::string* script) {
  const double y = 28.0 / size.height;
  const double w = 8.0 / size.width, h = 8.0 / size.height;
  double x = static_cast<double>(kLeftPx) / size.width;
  int tag = 1000000;
  auto label = [&](const std::string& text, double at_y) {
    absl::StrAppend(script, "set label ", Quote(text), " at screen ",
                    absl::StrFormat("%.4f", x), ", screen ",
                    absl::StrFormat("%.4f", at_y), " left font ',8'\n");
    x += (7.0 * static_cast<double>(text.size()) + 18) / size.width;
  };
  for (auto [e, name] :
       {std::pair{world::Experiment::kStep, "step"},
        std::pair{world::Experiment::kTurnLeft, "turn left"},
        std::pair{world::Experiment::kTurnRight, "turn right"}}) {
    for (bool filled : {true, false}) {
      absl::StrAppend(
          script, GlyphObject(tag++, e, filled, GlyphOf(e, x + w / 2, y, w, h),
                              /*screen=*/true));
      x += 12.0 / size.width;
    }
    label(name, y);
  }
  label("filled: succeeded, hollow: failed; bars: valence", y);
  // A second line: it fits the narrowest picture.
  x = static_cast<double>(kLeftPx) / size.width;
  label(
      "brackets: intentions (dashed: not as intended; amber: a random "
      "pick); S step, B bump, L R turns",
      12.0 / size.height);
}

std::string Script(absl::Span<const TraceRow> rows, const TraceOptions& o,
                   const Layout& l, const TraceSize& size,
                   const std::string& stem, std::string* data) {
  std::string s = absl::StrCat(
      "set terminal pngcairo size ", size.width, ",", size.height,
      " font ',9' noenhanced\nset output ", Quote(stem + ".png"), "\n",
      "set encoding utf8\nunset key\nset border 3 lc rgb '#666666'\n");
  absl::StrAppend(
      &s, "set lmargin at screen ",
      Num(static_cast<double>(kLeftPx) / size.width),
      "\nset rmargin at screen ",
      Num(static_cast<double>(kLeftPx + l.width * kColumnPx) / size.width),
      "\nset tmargin at screen ",
      Num(1 - static_cast<double>(kTopPx) / size.height),
      "\nset bmargin at screen ",
      Num(static_cast<double>(kBottomPx) / size.height), "\n");
  absl::StrAppend(&s, "set xrange [-0.5:", l.width - 0.5, "]\nset yrange [0:",
                  Num(static_cast<double>(l.bands.size()) * kBand), "]\n",
                  "set xtics 0,10 nomirror out\nset mxtics 10\n",
                  "set xlabel 'tick within the row (its first tick + x)'\n");
  if (!o.title.empty()) absl::StrAppend(&s, "set title ", Quote(o.title), "\n");
  Bands(l, &s);
  Glyphs(rows, l, &s, data);
  Brackets(rows, l, &s);
  Key(size, &s);
  // An empty data file would stop the plot: one bar outside the range.
  absl::StrAppend(data, "-10 0 0 0 0\n");
  absl::StrAppend(&s, "plot ", Quote(stem + ".dat"),
                  " using 1:2:3:4:5 with boxxyerror fs solid 0.85 noborder "
                  "lc rgb variable\n");
  return s;
}

absl::Status CheckOptions(absl::Span<const TraceRow> rows,
                          const TraceOptions& options, const std::string& png,
                          const TraceSize& size) {
  if (rows.empty()) return absl::InvalidArgumentError("no rows to trace");
  if (!absl::EndsWith(png, ".png") || png.size() <= 4 ||
      absl::EndsWith(png, "/.png")) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the trace's picture '", png, "' must be a file name ending in .png"));
  }
  if (options.ticks_per_row < 10 || options.ticks_per_row > 1000) {
    return absl::InvalidArgumentError(absl::StrCat(
        "ticks per row must be 10 to 1000, not ", options.ticks_per_row));
  }
  if (size.bands > kMaxTraceBands) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the trace would take ", size.bands, " bands of ",
        options.ticks_per_row, " ticks (one per agent and row), more than ",
        kMaxTraceBands, "; choose an agent or a shorter range of ticks"));
  }
  return absl::OkStatus();
}

}  // namespace

TraceSize TraceSizeOf(absl::Span<const TraceRow> rows,
                      const TraceOptions& options) {
  TraceSize size;
  size.bands = static_cast<int>(LayoutOf(rows, options).bands.size());
  // Wide enough for the key and the title however few ticks a row holds.
  size.width = std::max(
      kMinWidthPx,
      kLeftPx + static_cast<int>(options.ticks_per_row) * kColumnPx + kRightPx);
  size.height = kTopPx + size.bands * kBandPx + kBottomPx;
  return size;
}

absl::Status WriteTrace(absl::Span<const TraceRow> rows,
                        const TraceOptions& options, const std::string& png) {
  const TraceSize size = TraceSizeOf(rows, options);
  if (absl::Status s = CheckOptions(rows, options, png, size); !s.ok()) {
    return s;
  }
  const std::string path = png.substr(0, png.size() - 4);
  const size_t slash = path.rfind('/');
  const std::string dir =
      slash == std::string::npos ? "." : path.substr(0, slash);
  const std::string stem =
      path.substr(slash == std::string::npos ? 0 : slash + 1);
  if (absl::Status s = WriteFileAtomically(path + ".csv", TraceCsv(rows));
      !s.ok()) {
    return s;
  }
  std::string data;
  const std::string script =
      Script(rows, options, LayoutOf(rows, options), size, stem, &data);
  for (const auto& [file, text] :
       {std::pair<std::string, const std::string*>{path + ".dat", &data},
        std::pair<std::string, const std::string*>{path + ".gp", &script}}) {
    if (absl::Status s = WriteFileAtomically(file, *text); !s.ok()) return s;
  }
  const std::string log = stem + ".gnuplot.log";
  absl::Status drawn = RunGnuplot(options.gnuplot, dir, stem + ".gp", log);
  if (!drawn.ok()) {
    std::ifstream in(absl::StrCat(dir, "/", log));
    std::stringstream said;
    said << in.rdbuf();
    if (!said.str().empty()) {
      drawn = absl::Status(
          drawn.code(),
          absl::StrCat(drawn.message(), ": ", said.str().substr(0, 600)));
    }
    return drawn;
  }
  for (const std::string& f :
       {path + ".dat", path + ".gp", absl::StrCat(dir, "/", log)}) {
    unlink(f.c_str());
  }
  return absl::OkStatus();
}

}  // namespace umwelt::experiments
