// Progress output for long runs, and a fixed-width table printer for results.
//
// Progress shows steps done of the total, the rate (steps/s, smoothed), elapsed time, ETA and
// caller-supplied named values (losses, latest return):
//
//   stage 1  1200/4000  30.0%  152 steps/s  elapsed 0:08  ETA 0:18  loss 0.1234  return 3.84
//
// On a terminal (stderr is a TTY) it redraws one line in place with '\r'; otherwise (a log file,
// a pipe, CI) it prints a plain line every `plain_interval` seconds, so logs stay readable.
// finish() prints a final summary line. The clock is a parameter (seconds as a double), so tests
// are deterministic:
//
//   apes::io::Progress p(4000, {.label = "stage 1"});
//   for (...) { p.set("loss", loss); p.update(step + 1); }
//   p.finish();
//
// Table prints result tables: columns with names, rows of strings and numbers; numbers are
// right-aligned with the column's precision (fixed notation), text is left-aligned.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <iostream>
#include <ostream>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#if __has_include(<unistd.h>) && __has_include(<sys/ioctl.h>)
#include <sys/ioctl.h>
#include <unistd.h>
#define APES_IO_HAVE_TERMINAL 1
#endif

#include "apes/core/error.hpp"

namespace apes::io {

/// A clock: seconds since an arbitrary fixed point, never decreasing.
using Clock = std::function<double()>;

/// The default clock: std::chrono::steady_clock in seconds.
inline double steady_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// "0:07", "12:34", "1:02:03" (negative or non-finite: "?").
inline std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const auto total = static_cast<long long>(std::llround(seconds));
  const long long h = total / 3600, m = (total / 60) % 60, s = total % 60;
  char buf[48];
  if (h > 0)
    std::snprintf(buf, sizeof buf, "%lld:%02lld:%02lld", h, m, s);
  else
    std::snprintf(buf, sizeof buf, "%lld:%02lld", m, s);
  return buf;
}

/// A rate with about three significant digits: "1523", "152", "15.2", "1.52", "0.152".
inline std::string format_rate(double rate) {
  if (!std::isfinite(rate)) return "?";
  char buf[48];
  const double a = std::abs(rate);
  const int decimals = a >= 100 ? 0 : a >= 10 ? 1 : a >= 1 ? 2 : 3;
  std::snprintf(buf, sizeof buf, "%.*f", decimals, rate);
  return buf;
}

/// A named value with `digits` significant digits ("%.*g").
inline std::string format_value(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

struct ProgressOptions {
  enum class Mode { automatic, tty, plain };
  std::string label{};          // printed first ("stage 1"); may be empty
  std::string unit = "steps";   // the rate is shown as "<unit>/s"
  Mode mode = Mode::automatic;  // automatic: tty when `out` is std::cerr/std::clog and a TTY
  double plain_interval = 10;   // seconds between lines in plain mode
  double tty_interval = 0.2;    // seconds between redraws in tty mode
  double rate_window = 1.0;     // seconds between rate samples
  double smoothing = 0.3;       // weight of the newest sample in the rate's moving average
  int digits = 4;               // significant digits of named values
  int width = 0;                // tty line width; 0: ask the terminal (fallback 120)
  std::int64_t first_step = 0;  // steps already done when this Progress starts (a resumed run):
                                // rates, ETA and the summary count only the steps after it
};

class Progress {
 public:
  /// `total` steps (0 or less: unknown, no percentage or ETA).
  explicit Progress(std::int64_t total, ProgressOptions options = {}, std::ostream& out = std::cerr,
                    Clock clock = steady_seconds)
      : total_(total), opt_(std::move(options)), out_(&out), clock_(std::move(clock)) {
    if (!clock_) throw Error("Progress needs a clock", "apes::io::Progress");
    if (!(opt_.smoothing > 0 && opt_.smoothing <= 1))
      throw Error("Progress smoothing must be in (0, 1]", "apes::io::Progress");
    tty_ = opt_.mode == ProgressOptions::Mode::tty ||
           (opt_.mode == ProgressOptions::Mode::automatic && stream_is_terminal(out));
    if (opt_.first_step < 0 || (total_ > 0 && opt_.first_step > total_))
      throw Error("Progress first_step " + std::to_string(opt_.first_step) + " is outside [0, " +
                      std::to_string(std::max<std::int64_t>(total_, 0)) + "]",
                  "apes::io::Progress");
    step_ = sample_step_ = opt_.first_step;
    start_ = clock_();
    sample_t_ = last_print_ = start_;
  }
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// Ends an open tty line so later output starts on a fresh line (no summary: call finish()).
  ~Progress() {
    if (line_open_) *out_ << '\n' << std::flush;
  }

  /// Sets a named number shown on every line (in the order names were first set).
  void set(std::string_view name, double value) { slot(name) = value; }
  /// Sets a named text shown on every line.
  void set_text(std::string_view name, std::string text) { slot(name) = std::move(text); }

  /// Records that `step` steps are done; prints a line if one is due.
  void update(std::int64_t step) {
    if (finished_) return;
    step_ = step;
    const double t = clock_();
    now_ = t;
    if (t - sample_t_ >= opt_.rate_window && t > sample_t_) {
      const double inst = static_cast<double>(step - sample_step_) / (t - sample_t_);
      rate_ = has_rate_ ? opt_.smoothing * inst + (1 - opt_.smoothing) * rate_ : inst;
      has_rate_ = true;
      sample_t_ = t;
      sample_step_ = step;
    }
    if (t - last_print_ >= (tty_ ? opt_.tty_interval : opt_.plain_interval)) print_line(t);
  }
  /// update(current + n).
  void advance(std::int64_t n = 1) { update(step_ + n); }

  /// Prints the final summary line (once): steps done, elapsed time, mean rate (of the steps since
  /// `first_step`), named values.
  void finish() {
    if (finished_) return;
    finished_ = true;
    now_ = clock_();
    if (tty_)
      *out_ << '\r' << pad(summary()) << '\n' << std::flush;
    else
      *out_ << summary() << '\n' << std::flush;
    line_open_ = false;
  }

  /// The status line as it would be printed now (no clock read: uses the last update's time).
  std::string line() const {
    std::string s = opt_.label;
    const auto sep = [&] {
      if (!s.empty()) s += "  ";
    };
    sep();
    s.append(std::to_string(step_));
    if (total_ > 0) {
      s.append("/").append(std::to_string(total_));
      char pct[32];
      std::snprintf(pct, sizeof pct, "  %.1f%%",
                    100.0 * static_cast<double>(step_) / static_cast<double>(total_));
      s.append(pct);
    } else {
      s.append(" ").append(opt_.unit);
    }
    s.append("  ").append(format_rate(rate())).append(" ").append(opt_.unit).append("/s");
    s.append("  elapsed ").append(format_duration(elapsed()));
    if (total_ > 0) s.append("  ETA ").append(format_duration(eta()));
    append_values(s);
    return s;
  }

  /// The summary finish() prints.
  std::string summary() const {
    std::string s = opt_.label;
    s.append(s.empty() ? "done: " : " done: ").append(std::to_string(step_));
    if (total_ > 0) s.append("/").append(std::to_string(total_));
    s.append(" ").append(opt_.unit).append(" in ").append(format_duration(elapsed()));
    const double mean =
        elapsed() > 0 ? static_cast<double>(step_ - opt_.first_step) / elapsed() : 0.0;
    s.append(" (").append(format_rate(mean)).append(" ").append(opt_.unit).append("/s");
    if (opt_.first_step > 0) s.append(", resumed at ").append(std::to_string(opt_.first_step));
    s.append(")");
    append_values(s);
    return s;
  }

  /// Smoothed steps per second (before the first sample: the mean so far; NaN at time zero).
  /// Only steps after `first_step` count.
  double rate() const {
    if (has_rate_) return rate_;
    const double e = elapsed();
    return e > 0 ? static_cast<double>(step_ - opt_.first_step) / e : std::nan("");
  }
  /// Seconds left at the current rate (NaN when unknown).
  double eta() const {
    const double r = rate();
    if (total_ <= 0 || !std::isfinite(r) || r <= 0) return std::nan("");
    return static_cast<double>(std::max<std::int64_t>(total_ - step_, 0)) / r;
  }
  double elapsed() const { return now_ - start_; }
  std::int64_t step() const { return step_; }
  std::int64_t total() const { return total_; }
  bool tty() const { return tty_; }

 private:
  using Value = std::variant<double, std::string>;

  static bool stream_is_terminal(const std::ostream& out) {
#ifdef APES_IO_HAVE_TERMINAL
    if (&out == &std::cerr || &out == &std::clog) return ::isatty(STDERR_FILENO) == 1;
    if (&out == &std::cout) return ::isatty(STDOUT_FILENO) == 1;
#else
    (void)out;
#endif
    return false;
  }

  int line_width() const {
    if (opt_.width > 0) return opt_.width;
#ifdef APES_IO_HAVE_TERMINAL
    winsize ws{};
    if (::ioctl(STDERR_FILENO, TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0) return ws.ws_col;
#endif
    return 120;
  }

  Value& slot(std::string_view name) {
    for (auto& [n, v] : values_)
      if (n == name) return v;
    values_.emplace_back(std::string(name), Value{});
    return values_.back().second;
  }

  void append_values(std::string& s) const {
    for (const auto& [name, v] : values_) {
      s.append("  ").append(name).append(" ");
      if (const double* d = std::get_if<double>(&v))
        s.append(format_value(*d, opt_.digits));
      else
        s.append(std::get<std::string>(v));
    }
  }

  /// Fits `s` to the terminal width (a wrapped line cannot be redrawn with '\r') and pads it with
  /// spaces over what the previous, longer line left behind.
  std::string pad(std::string s) {
    const auto width = static_cast<std::size_t>(std::max(line_width() - 1, 8));
    if (s.size() > width) s.resize(width);
    const std::size_t n = s.size();
    if (n < shown_) s.append(shown_ - n, ' ');
    shown_ = n;
    return s;
  }

  void print_line(double t) {
    last_print_ = t;
    if (tty_) {
      *out_ << '\r' << pad(line()) << std::flush;
      line_open_ = true;
    } else {
      *out_ << line() << '\n' << std::flush;
    }
  }

  std::int64_t total_;
  ProgressOptions opt_;
  std::ostream* out_;
  Clock clock_;
  bool tty_ = false;
  double start_ = 0, now_ = 0, last_print_ = 0;
  double sample_t_ = 0, rate_ = 0;
  std::int64_t sample_step_ = 0, step_ = 0;
  bool has_rate_ = false, finished_ = false, line_open_ = false;
  std::size_t shown_ = 0;
  std::vector<std::pair<std::string, Value>> values_;
};

// ------------------------------------------------------------------------------------------------

/// One table cell: empty ("-"), text, an integer or a floating-point number.
class Cell {
 public:
  Cell() = default;
  Cell(const char* s) : v_(std::string(s)) {}       // NOLINT: implicit by design
  Cell(std::string s) : v_(std::move(s)) {}         // NOLINT
  Cell(std::string_view s) : v_(std::string(s)) {}  // NOLINT
  template <std::integral I>
  requires(!std::same_as<I, bool> && !std::same_as<I, char>) Cell(I i)
      : v_(static_cast<std::int64_t>(i)) {}  // NOLINT
  template <std::floating_point F>
  Cell(F f) : v_(static_cast<double>(f)) {}  // NOLINT

  bool is_number() const { return v_.index() >= 2; }
  bool empty() const { return v_.index() == 0; }
  /// The cell as printed with `precision` decimals for floating-point numbers.
  std::string text(int precision) const {
    switch (v_.index()) {
      case 0:
        return "-";
      case 1:
        return std::get<1>(v_);
      case 2:
        return std::to_string(std::get<2>(v_));
      default: {
        const double d = std::get<3>(v_);
        if (std::isnan(d)) return "nan";
        if (std::isinf(d)) return d > 0 ? "inf" : "-inf";
        char buf[512];
        std::snprintf(buf, sizeof buf, "%.*f", precision, d);
        return buf;
      }
    }
  }

 private:
  std::variant<std::monostate, std::string, std::int64_t, double> v_;
};

/// A table column: its name and the decimals of its floating-point cells. Table({"a", {"b", 2}}).
struct Column {
  std::string name;
  int precision = 3;
  Column(std::string n, int decimals = 3) : name(std::move(n)), precision(decimals) {}  // NOLINT
  Column(const char* n, int decimals = 3) : name(n), precision(decimals) {}             // NOLINT
};

/// A fixed-width table: text left-aligned, numbers right-aligned (a column is numeric when every
/// non-empty cell is a number), two spaces between columns, a dashed line under the header.
class Table {
 public:
  explicit Table(std::vector<Column> columns) : columns_(std::move(columns)) {
    if (columns_.empty()) throw Error("a table needs at least one column", "apes::io::Table");
    for (const auto& c : columns_)
      if (c.precision < 0 || c.precision > 17)
        throw Error(
            std::string("column \"").append(c.name).append("\": precision must be in [0, 17]"),
            "apes::io::Table");
  }

  /// Appends a row; it must have one cell per column.
  Table& add_row(std::vector<Cell> row) {
    if (row.size() != columns_.size())
      throw Error(std::string("a row has ")
                      .append(std::to_string(row.size()))
                      .append(" cells, the table has ")
                      .append(std::to_string(columns_.size()))
                      .append(" columns"),
                  "apes::io::Table");
    rows_.push_back(std::move(row));
    return *this;
  }
  std::size_t rows() const { return rows_.size(); }

  /// Writes the table (header, dashed line, rows), each line ending in '\n'.
  void print(std::ostream& os) const { print_impl(os, false); }
  /// Writes the table as a GitHub-flavoured Markdown table (numeric columns right-aligned).
  void print_markdown(std::ostream& os) const { print_impl(os, true); }
  std::string str() const {
    std::ostringstream os;
    print(os);
    return os.str();
  }

 private:
  void print_impl(std::ostream& os, bool markdown) const {
    const std::size_t n = columns_.size();
    std::vector<std::vector<std::string>> text(rows_.size(), std::vector<std::string>(n));
    std::vector<std::size_t> width(n);
    std::vector<bool> numeric(n, true);
    for (std::size_t c = 0; c < n; ++c) {
      width[c] = columns_[c].name.size();
      bool any = false;
      for (std::size_t r = 0; r < rows_.size(); ++r) {
        const Cell& cell = rows_[r][c];
        text[r][c] = cell.text(columns_[c].precision);
        width[c] = std::max(width[c], text[r][c].size());
        if (!cell.empty()) {
          any = true;
          if (!cell.is_number()) numeric[c] = false;
        }
      }
      if (!any) numeric[c] = false;
      if (markdown) width[c] = std::max<std::size_t>(width[c], 3);
    }
    const auto cell_text = [&](const std::string& s, std::size_t c) {
      std::string out;
      if (numeric[c]) out.append(width[c] - s.size(), ' ');
      out.append(s);
      if (!numeric[c]) out.append(width[c] - s.size(), ' ');
      return out;
    };
    const auto emit = [&](const auto& get) {
      std::string line = markdown ? "| " : "";
      for (std::size_t c = 0; c < n; ++c) {
        if (c) line += markdown ? " | " : "  ";
        line += cell_text(get(c), c);
      }
      if (markdown) {
        line += " |";
      } else {
        while (!line.empty() && line.back() == ' ') line.pop_back();
      }
      os << line << '\n';
    };
    emit([&](std::size_t c) { return columns_[c].name; });
    std::string rule = markdown ? "|" : "";
    for (std::size_t c = 0; c < n; ++c) {
      if (markdown) {
        rule.append(" ").append(width[c] - 1, '-').append(numeric[c] ? ":" : "-").append(" |");
      } else {
        if (c) rule += "  ";
        rule += std::string(width[c], '-');
      }
    }
    os << rule << '\n';
    for (std::size_t r = 0; r < rows_.size(); ++r) emit([&](std::size_t c) { return text[r][c]; });
  }

  std::vector<Column> columns_;
  std::vector<std::vector<Cell>> rows_;
};

}  // namespace apes::io
