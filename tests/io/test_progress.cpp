#include <catch2/catch.hpp>
#include <cmath>
#include <sstream>
#include <string>

#include "apes/io/progress.hpp"

using apes::io::Progress;
using apes::io::ProgressOptions;
using Catch::Matchers::Contains;

namespace {

struct FakeClock {
  double t = 100.0;  // an arbitrary origin: only differences matter
  apes::io::Clock fn() {
    return [this] { return t; };
  }
};

ProgressOptions plain(double interval) {
  ProgressOptions o;
  o.label = "stage 1";
  o.mode = ProgressOptions::Mode::plain;
  o.plain_interval = interval;
  return o;
}

std::size_t count(const std::string& s, char c) {
  return static_cast<std::size_t>(std::count(s.begin(), s.end(), c));
}

}  // namespace

TEST_CASE("durations and rates are formatted compactly") {
  using apes::io::format_duration;
  using apes::io::format_rate;
  CHECK(format_duration(0) == "0:00");
  CHECK(format_duration(7.4) == "0:07");
  CHECK(format_duration(59.6) == "1:00");
  CHECK(format_duration(754) == "12:34");
  CHECK(format_duration(3723) == "1:02:03");
  CHECK(format_duration(std::nan("")) == "?");
  CHECK(format_duration(-1) == "?");
  CHECK(format_rate(1523.4) == "1523");
  CHECK(format_rate(15.23) == "15.2");
  CHECK(format_rate(1.523) == "1.52");
  CHECK(format_rate(0.1523) == "0.152");
}

TEST_CASE("in plain mode a full line is printed every interval and no more often") {
  FakeClock clock;
  std::ostringstream out;
  Progress p(1000, plain(10), out, clock.fn());
  CHECK_FALSE(p.tty());
  p.set("loss", 0.5);
  clock.t += 5;
  p.update(50);
  CHECK(out.str().empty());
  clock.t += 5;
  p.update(100);
  CHECK(out.str() == "stage 1  100/1000  10.0%  10.0 steps/s  elapsed 0:10  ETA 1:30  loss 0.5\n");
  clock.t += 9;
  p.update(190);
  CHECK(count(out.str(), '\n') == 1);
  clock.t += 1;
  p.update(200);
  CHECK(count(out.str(), '\n') == 2);
  CHECK(out.str().find('\r') == std::string::npos);
}

TEST_CASE("the rate is a moving average of recent samples and drives the ETA") {
  FakeClock clock;
  std::ostringstream out;
  ProgressOptions o = plain(1000);
  o.smoothing = 0.5;
  o.rate_window = 1.0;
  Progress p(1000, o, out, clock.fn());
  clock.t += 2;
  p.update(20);  // first sample: 10 steps/s
  CHECK(p.rate() == Approx(10.0));
  clock.t += 0.5;
  p.update(100);  // inside the window: no new sample
  CHECK(p.rate() == Approx(10.0));
  clock.t += 0.5;
  p.update(50);  // sample over 1 s: 30 steps/s, averaged with 10
  CHECK(p.rate() == Approx(20.0));
  CHECK(p.eta() == Approx(950.0 / 20.0));
  CHECK(p.elapsed() == Approx(3.0));
}

TEST_CASE("named values keep their first-set order and text values are shown verbatim") {
  FakeClock clock;
  std::ostringstream out;
  Progress p(0, plain(1), out, clock.fn());
  p.set("loss", 0.123456789);
  p.set_text("phase", "warm-up");
  p.set("return", 3.84);
  p.set("loss", 0.25);
  clock.t += 4;
  p.update(500);
  // Unknown total: no percentage and no ETA.
  CHECK(out.str() ==
        "stage 1  500 steps  125 steps/s  elapsed 0:04  loss 0.25  phase warm-up  "
        "return 3.84\n");
}

TEST_CASE("finish prints one summary line with the mean rate") {
  FakeClock clock;
  std::ostringstream out;
  Progress p(1000, plain(1000), out, clock.fn());
  p.set("return", 4.0);
  clock.t += 100;
  p.update(1000);
  p.finish();
  p.finish();
  CHECK(out.str() == "stage 1 done: 1000/1000 steps in 1:40 (10.0 steps/s)  return 4\n");
  p.update(2000);  // after finish: ignored
  CHECK(count(out.str(), '\n') == 1);
}

TEST_CASE("a resumed run's rate, ETA and summary count only the steps since the resume") {
  FakeClock clock;
  std::ostringstream out;
  ProgressOptions o = plain(10);
  o.first_step = 600;
  Progress p(1000, o, out, clock.fn());
  CHECK(p.step() == 600);
  clock.t += 10;
  p.update(700);  // 100 steps in 10 s, not 700
  CHECK(p.rate() == Approx(10.0));
  CHECK(p.eta() == Approx(30.0));
  CHECK(out.str() == "stage 1  700/1000  70.0%  10.0 steps/s  elapsed 0:10  ETA 0:30\n");
  clock.t += 30;
  p.update(1000);
  p.finish();
  CHECK_THAT(out.str(),
             Contains("stage 1 done: 1000/1000 steps in 0:40 (10.0 steps/s, resumed at 600)\n"));
  ProgressOptions bad = plain(10);
  bad.first_step = 1001;
  CHECK_THROWS_WITH(Progress(1000, bad, out, clock.fn()),
                    Contains("first_step 1001 is outside [0, 1000]"));
  bad.first_step = -1;
  CHECK_THROWS_WITH(Progress(1000, bad, out, clock.fn()), Contains("first_step -1"));
}

TEST_CASE("in tty mode one line is redrawn in place and padded over a longer previous line") {
  FakeClock clock;
  std::ostringstream out;
  ProgressOptions o;
  o.mode = ProgressOptions::Mode::tty;
  o.tty_interval = 0.5;
  o.width = 200;
  {
    Progress p(100, o, out, clock.fn());
    CHECK(p.tty());
    p.set_text("note", "a long note here");
    clock.t += 1;
    p.update(10);
    const std::string first = out.str();
    REQUIRE(first.size() > 1);
    CHECK(first[0] == '\r');
    CHECK(first.find('\n') == std::string::npos);
    CHECK(first == "\r10/100  10.0%  10.0 steps/s  elapsed 0:01  ETA 0:09  note a long note here");
    clock.t += 0.2;
    p.update(12);  // sooner than tty_interval: nothing drawn
    CHECK(out.str() == first);
    p.set_text("note", "x");
    clock.t += 0.8;
    p.update(20);
    const std::string second = out.str().substr(first.size());
    CHECK(second[0] == '\r');
    // The new line is shorter; spaces cover the old one's tail.
    CHECK(second.size() == first.size());
    CHECK_THAT(second, Contains("20/100"));
    CHECK(second.back() == ' ');
  }
  // Leaving scope without finish() ends the open line.
  CHECK(out.str().back() == '\n');
  CHECK(count(out.str(), '\n') == 1);
}

TEST_CASE("a tty line is cut to the terminal width so it can be redrawn") {
  FakeClock clock;
  std::ostringstream out;
  ProgressOptions o;
  o.mode = ProgressOptions::Mode::tty;
  o.width = 30;
  Progress p(100, o, out, clock.fn());
  clock.t += 1;
  p.update(1);
  CHECK(out.str().size() == 1 + 29);
  p.finish();
  CHECK(out.str().back() == '\n');
}

TEST_CASE("progress rejects a missing clock and a bad smoothing weight") {
  std::ostringstream out;
  CHECK_THROWS_AS(Progress(10, {}, out, apes::io::Clock{}), apes::Error);
  ProgressOptions o;
  o.smoothing = 0;
  CHECK_THROWS_WITH(Progress(10, o, out), Contains("smoothing"));
}

TEST_CASE("a table right-aligns numbers with the column's precision and left-aligns text") {
  apes::io::Table t({{"method", 0}, {"return", 2}, {"kl", 3}, {"steps", 0}});
  t.add_row({"apes", 3.8412, 0.125, 15400});
  t.add_row({"rec-sac", 0.0, std::nan(""), 15400});
  t.add_row({"apes-h1", 2.58, apes::io::Cell{}, 9});
  CHECK(t.rows() == 3);
  CHECK(t.str() ==
        "method   return     kl  steps\n"
        "-------  ------  -----  -----\n"
        "apes       3.84  0.125  15400\n"
        "rec-sac    0.00    nan  15400\n"
        "apes-h1    2.58      -      9\n");
  std::ostringstream md;
  t.print_markdown(md);
  CHECK(md.str() ==
        "| method  | return |    kl | steps |\n"
        "| ------- | -----: | ----: | ----: |\n"
        "| apes    |   3.84 | 0.125 | 15400 |\n"
        "| rec-sac |   0.00 |   nan | 15400 |\n"
        "| apes-h1 |   2.58 |     - |     9 |\n");
}

TEST_CASE("a table row with the wrong number of cells is an error naming both counts") {
  apes::io::Table t({"a", "b"});
  CHECK_THROWS_WITH(t.add_row({1, 2, 3}), Contains("a row has 3 cells, the table has 2 columns"));
  CHECK(t.rows() == 0);
  CHECK_THROWS_AS(apes::io::Table(std::vector<apes::io::Column>{}), apes::Error);
}
