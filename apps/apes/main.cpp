// The `apes` command: one executable, one file per subcommand (see command.hpp).
//
//   apes expert --env corridor --task sparse-2 --episodes 100 [--seed S] [--json]
//
// Each subcommand registers itself; this file only builds the app, parses and returns the
// subcommand's exit code (2 for usage errors and bad input, 1 for run-time failures).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <iostream>
#include <string>
#include <string_view>
#include <vector>

#include "apes/core/version.hpp"
#include "command.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace {
// Threads for the matrix products. The default is one: the quick and smoke presets' products
// are small, and on a shared 2-core machine a second OpenMP thread that spins while the other
// core is busy made stage 1 thirty times slower (1.2 against 38 updates/s). Use --threads 2 for
// the paper preset's 512-wide networks on an otherwise idle machine.
void set_threads(int n) {
#ifdef _OPENMP
  omp_set_num_threads(n);
#else
  (void)n;
#endif
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "apes: priors, hierarchy and information asymmetry for skill transfer in reinforcement "
      "learning (APES, ICLR 2023).",
      "apes"};
  app.set_version_flag("--version", APES_VERSION_STRING, "Print the version and exit");
  app.require_subcommand(1);
  set_threads(1);
  app.add_option_function<int>("--threads", set_threads,
                               "Threads for the matrix products (default 1; see the README)")
      ->check(CLI::Range(1, 256));
  app.footer(
      "Run `apes <subcommand> --help` for a subcommand's options.\n"
      "Exit codes: 0 success, 1 run-time failure, 2 usage error or bad input (unknown name, bad\n"
      "value; a config, checkpoint or run directory that is malformed, missing or of another\n"
      "version or env; an output folder that cannot be written).");

  std::vector<apes::cli::Command> commands = apes::cli::registry();
  std::sort(commands.begin(), commands.end(),
            [](const auto& a, const auto& b) { return a.order < b.order; });
  apes::cli::Outcome outcome;
  for (const auto& c : commands) c.setup(app, outcome);

  // An unknown subcommand gets a message that lists the known ones (CLI11 would only say that a
  // subcommand is required).
  if (argc > 1 && argv[1][0] != '-') {
    const std::string_view first = argv[1];
    const bool known = std::any_of(commands.begin(), commands.end(),
                                   [&](const auto& c) { return c.name == first; });
    if (!known) {
      std::string names;
      for (const auto& c : commands) names += (names.empty() ? "" : ", ") + std::string(c.name);
      std::cerr << "apes: error: unknown subcommand '" << first << "'; valid subcommands: " << names
                << "\nRun `apes --help` for more information.\n";
      return apes::cli::kUsageError;
    }
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);  // prints help, the version, or the error
    return code == 0 ? 0 : apes::cli::kUsageError;
  }
  return outcome.exit_code;
}
