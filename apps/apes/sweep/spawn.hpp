// `apes sweep`'s child processes. Each run is this executable started again (`apes bc ...` or
// `apes transfer ...`) in the sweep's folder, with stdin from /dev/null and stdout and stderr
// appended to the run's log, DIR/logs/<run>.log, under a line that gives the time, the sweep's pid
// and the command as one would type it. A child dies with the sweep (PR_SET_PDEATHSIG), so a killed
// sweep leaves no run behind, and its exit code is the command's own (128 + n when signal n ended
// it). A failed run is reported by its log's last line.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "../output.hpp"
#include "apes/core/error.hpp"

namespace apes::cli::sweep {

namespace fs = std::filesystem;

/// This executable's absolute path (the children run in DIR).
inline std::string self_path() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw Error("cannot find this executable: " + ec.message(), "/proc/self/exe");
  return p.string();
}

/// `apes ARGS...` as one would type it: arguments with other characters than [A-Za-z0-9-_./=+@:,]
/// (or empty ones) in single quotes.
inline std::string shell_line(const std::vector<std::string>& args) {
  std::string s = "apes";
  for (const auto& a : args) {
    const bool plain = std::all_of(a.begin(), a.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || std::strchr("-_./=+@:,", c);
    });
    s += " " + (plain && !a.empty() ? a : "'" + a + "'");
  }
  return s;
}

/// The log of run `id`, relative to DIR: logs/<id with '/' as '_'>.log.
inline std::string log_name(const std::string& id) {
  std::string s = id;
  std::replace(s.begin(), s.end(), '/', '_');
  return "logs/" + s + ".log";
}

/// A failed run's error message from its log: the last line that says "error:" (the command's
/// own message; a usage error is followed by CLI11's "Run with --help ..." line), else the last
/// non-empty line; at most 300 characters.
inline std::string failure_message(const fs::path& log) {
  std::ifstream in(log);
  std::string line, last, error;
  while (std::getline(in, line)) {
    if (const auto p = line.find_last_of('\r'); p != std::string::npos) line.erase(0, p + 1);
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    last = line;
    if (line.find("error:") != std::string::npos) error = line;
  }
  const std::string& out = error.empty() ? last : error;
  return out.size() > 300 ? out.substr(0, 300) + "..." : out;
}

/// Starts `exe args` in `cwd` with stdout and stderr appended to `log`; it dies with this process.
inline pid_t spawn(const std::string& exe, const std::vector<std::string>& args,
                   const fs::path& cwd, const fs::path& log) {
  fs::create_directories((cwd / log).parent_path());
  {
    std::ofstream head(cwd / log, std::ios::app);
    head << "=== " << timestamp() << " pid " << getpid() << ": " << shell_line(args) << "\n";
    if (!head) throw Error("cannot write the log", (cwd / log).string());
  }
  std::vector<std::string> argv_text{exe};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& s : argv_text) argv.push_back(s.data());
  argv.push_back(nullptr);
  const std::string dir = cwd.string(), log_path = (cwd / log).string();
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) throw Error(std::string("fork failed: ") + std::strerror(errno), "apes sweep");
  if (pid == 0) {
    // The child: only async-signal-safe calls until exec.
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);
    const int fd = open(log_path.c_str(), O_WRONLY | O_APPEND | O_CREAT, 0644);
    const int null = open("/dev/null", O_RDONLY);
    if (fd < 0 || null < 0 || chdir(dir.c_str()) != 0) _exit(127);
    dup2(null, 0);
    dup2(fd, 1);
    dup2(fd, 2);
    execv(exe.c_str(), argv.data());
    const char msg[] = "apes sweep: cannot start the run (exec failed)\n";
    [[maybe_unused]] const auto n = write(2, msg, sizeof msg - 1);
    _exit(127);
  }
  return pid;
}

/// A child's exit code (128 + n when signal n ended it).
inline int exit_code(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return 1;
}

/// Waits for child `pid` to end (through signals) and returns its exit code.
inline int wait_for(pid_t pid) {
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return exit_code(status);
}

/// The exit code of child `pid` when it has ended, without waiting; none while it runs.
inline std::optional<int> ended(pid_t pid) {
  int status = 0;
  if (waitpid(pid, &status, WNOHANG) != pid) return std::nullopt;
  return exit_code(status);
}

}  // namespace apes::cli::sweep
