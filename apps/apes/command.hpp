// How a subcommand joins the `apes` executable.
//
// A subcommand is one file, apps/apes/<name>.cpp, that defines a setup function and registers
// it at namespace scope:
//
//   void setup_bc(CLI::App& app, apes::cli::Outcome& outcome);   // adds "bc" with its options
//   const apes::cli::Registration register_bc{"bc", 20, &setup_bc};
//
// main.cpp creates the app, calls every registered setup in `order`, parses, and returns the
// exit code the subcommand's callback left in `outcome`. Nothing else needs editing (the
// CMake glob picks up the new file).
//
// Exit codes: 0 success; 1 a run-time failure; 2 a usage error (an unknown name, a bad value,
// a parse error) or bad input (an apes::InputError: a config, checkpoint or run directory that is
// missing, malformed, of another version or env; an output folder that cannot be created or
// written), with one line on stderr that names the problem and the place.
#pragma once

#include <CLI/CLI.hpp>
#include <charconv>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <iostream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "apes/core/error.hpp"

namespace apes::cli {

inline constexpr int kFailure = 1;
inline constexpr int kUsageError = 2;

/// A mistake in the command line (exit code 2).
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The values of an unsigned option (--seed, --episodes ...): a whole number in [0, max] in decimal
/// digits. CLI11 alone reads "-1" into an unsigned option as its largest value and 2^64 or more
/// as 2^64 - 1; config files refuse both, and so does the command line.
inline CLI::Validator whole_number(std::uint64_t max = UINT64_MAX) {
  return CLI::Validator(
      [max](std::string& s) -> std::string {
        std::uint64_t v = 0;
        const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
        if (s.empty() || ec != std::errc() || end != s.data() + s.size() || v > max)
          return "'" + s + "' is not a whole number in [0, " + std::to_string(max) + "]";
        return {};
      },
      "", "whole_number");
}

/// What a subcommand's callback reports back to main.
struct Outcome {
  int exit_code = 0;
};

using Setup = void (*)(CLI::App& app, Outcome& outcome);

struct Command {
  std::string_view name;
  int order = 0;  // position in `apes --help`
  Setup setup = nullptr;
};

/// The subcommands linked into this executable.
inline std::vector<Command>& registry() {
  static std::vector<Command> commands;
  return commands;
}

struct Registration {
  Registration(std::string_view name, int order, Setup setup) {
    registry().push_back({name, order, setup});
  }
};

/// Runs a subcommand's body, turning exceptions into messages and exit codes.
template <class Body>
void run(std::string_view command, Outcome& outcome, Body&& body) {
  try {
    outcome.exit_code = body();
  } catch (const UsageError& e) {
    std::cerr << "apes " << command << ": error: " << e.what() << "\n"
              << "Run with --help for more information.\n";
    outcome.exit_code = kUsageError;
  } catch (const apes::InputError& e) {
    std::cerr << "apes " << command << ": error: " << e.what() << "\n";
    outcome.exit_code = kUsageError;
  } catch (const std::filesystem::filesystem_error& e) {
    // A folder the command was given that cannot be created or read (the subcommands touch the
    // file system directly only for the paths on their command line).
    std::string what = e.what();  // "filesystem error: cannot create directories: ... [path]"
    if (const std::string_view prefix = "filesystem error: "; what.starts_with(prefix))
      what.erase(0, prefix.size());
    std::cerr << "apes " << command << ": error: " << what << "\n";
    outcome.exit_code = kUsageError;
  } catch (const apes::Error& e) {
    std::cerr << "apes " << command << ": error: " << e.what() << "\n";
    outcome.exit_code = kFailure;
  } catch (const std::exception& e) {
    std::cerr << "apes " << command << ": unexpected error: " << e.what() << "\n";
    outcome.exit_code = kFailure;
  }
}

}  // namespace apes::cli
