// `mpirun -n K apes sweep ...` (built with -DAPES_WITH_MPI=ON): rank 0 keeps the sweep and hands
// out runs dynamically, the other ranks run them. A worker rank sends READY (with the report of its
// last run: index, exit code, wall time and its result.json's text), rank 0 answers with a run
// (ASSIGN: its index, id and command line) or, once nothing more will start, STOP; rank 0 writes a
// worker's result.json into its own DIR when the file is not there (a DIR on a shared file system
// needs nothing gathered). MPI is started only under an MPI launcher: a plain `apes sweep` of an
// MPI build never touches it. Without MPI, Mpi is one rank and Workers has none, so that the
// scheduler and the entry point read the same either way.
#pragma once

#include <sys/types.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "apes/io/progress.hpp"
#include "spawn.hpp"
#include "state.hpp"

#ifdef APES_WITH_MPI
#include <mpi.h>
#endif

namespace apes::cli::sweep {

#ifdef APES_WITH_MPI

/// This process's rank among `ranks`: MPI_Init under an MPI launcher (one that sets
/// OMPI_COMM_WORLD_SIZE, PMI_SIZE or PMIX_RANK), MPI_Finalize at destruction; else rank 0 of 1.
class Mpi {
 public:
  Mpi()
      : on_(std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMI_SIZE") ||
            std::getenv("PMIX_RANK")) {
    if (!on_) return;
    MPI_Init(nullptr, nullptr);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &ranks_);
  }
  ~Mpi() {
    if (on_) MPI_Finalize();
  }
  Mpi(const Mpi&) = delete;
  Mpi& operator=(const Mpi&) = delete;
  int rank() const { return rank_; }
  int ranks() const { return ranks_; }

 private:
  bool on_;
  int rank_ = 0, ranks_ = 1;
};

enum Tag : int { kReady = 1, kAssign = 2, kStop = 3 };

inline void send_text(const std::string& text, int to, int tag) {
  MPI_Send(text.data(), static_cast<int>(text.size()), MPI_CHAR, to, tag, MPI_COMM_WORLD);
}
inline std::string recv_text(int from, int tag, MPI_Status* st) {
  MPI_Status probe;
  MPI_Probe(from, tag, MPI_COMM_WORLD, &probe);
  int n = 0;
  MPI_Get_count(&probe, MPI_CHAR, &n);
  std::string text(static_cast<std::size_t>(n), '\0');
  MPI_Recv(text.data(), n, MPI_CHAR, probe.MPI_SOURCE, probe.MPI_TAG, MPI_COMM_WORLD, st);
  return text;
}

/// A worker rank: asks rank 0 for a run, runs it, reports it (with its result.json), repeats.
inline int run_worker(int rank, const fs::path& dir, const std::string& exe) {
  nlohmann::json report = nlohmann::json::object();  // the first READY carries no result
  for (;;) {
    send_text(report.dump(), 0, kReady);
    MPI_Status st;
    MPI_Probe(0, MPI_ANY_TAG, MPI_COMM_WORLD, &st);
    const std::string text = recv_text(0, st.MPI_TAG, &st);
    if (st.MPI_TAG == kStop) return 0;
    const nlohmann::json job = nlohmann::json::parse(text);
    const auto args = job.at("args").get<std::vector<std::string>>();
    const std::string id = job.at("id").get<std::string>();
    const double t0 = io::steady_seconds();
    int code = 1;
    try {
      code = wait_for(spawn(exe, args, dir, log_name(id)));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "apes sweep (rank %d): %s\n", rank, e.what());
    }
    std::string result;
    if (code == 0) {
      std::ifstream in(dir / id / "result.json", std::ios::binary);
      std::ostringstream s;
      s << in.rdbuf();
      result = s.str();
    }
    report = {{"index", job.at("index")},
              {"exit_code", code},
              {"seconds", io::steady_seconds() - t0},
              {"result", result}};
  }
}

/// Rank 0's side of the `ranks - 1` worker ranks.
class Workers {
 public:
  explicit Workers(int ranks) : ranks_(ranks) {}

  /// Takes the reports of the workers that ended a run into `sweep`; every worker that asked for
  /// a run waits for one.
  void collect(Sweep& sweep) {
    while (ranks_ > 1) {
      int flag = 0;
      MPI_Status st;
      MPI_Iprobe(MPI_ANY_SOURCE, kReady, MPI_COMM_WORLD, &flag, &st);
      if (!flag) break;
      const int from = st.MPI_SOURCE;
      const nlohmann::json report = nlohmann::json::parse(recv_text(from, kReady, &st));
      if (report.contains("index")) {
        remote_.erase(from);
        sweep.finished(report["index"].get<std::size_t>(), report["exit_code"].get<int>(),
                       report["seconds"].get<double>(), report["result"].get<std::string>());
      }
      waiting_.push_back(from);
    }
  }

  /// Hands the ready runs to the waiting workers.
  void assign(Sweep& sweep) {
    while (!waiting_.empty()) {
      const auto i = sweep.next_ready();
      if (!i) break;
      const int rank = waiting_.back();
      waiting_.pop_back();
      const nlohmann::json job{
          {"index", *i}, {"id", sweep.runs()[*i].plan.id}, {"args", sweep.command(*i)}};
      sweep.started(*i, rank);
      remote_[rank] = *i;
      send_text(job.dump(), rank, kAssign);
    }
  }

  /// Whether a worker runs a run.
  bool busy() const { return !remote_.empty(); }

  /// Interrupted: with workers, ends every rank (their runs die with them) after writing the
  /// index; nothing without.
  void abort(const Sweep& sweep) {
    if (ranks_ <= 1) return;
    sweep.write_index();
    MPI_Abort(MPI_COMM_WORLD, 130);
  }

  /// Nothing more will start: tells the waiting workers to stop. True once every worker has.
  bool stop_waiting() {
    if (ranks_ == 1) return true;
    for (int r : waiting_) send_text("", r, kStop), ++stopped_;
    waiting_.clear();
    return stopped_ >= ranks_ - 1;
  }

 private:
  int ranks_;
  std::vector<int> waiting_;           // worker ranks that asked for a run and have none
  std::map<int, std::size_t> remote_;  // rank -> the run it runs
  int stopped_ = 0;
};

#else  // without MPI: one rank, no workers

class Mpi {
 public:
  int rank() const { return 0; }
  int ranks() const { return 1; }
};

inline int run_worker(int, const fs::path&, const std::string&) { return 0; }  // never called

class Workers {
 public:
  explicit Workers(int) {}
  void collect(Sweep&) {}
  void assign(Sweep&) {}
  bool busy() const { return false; }
  void abort(const Sweep&) {}
  bool stop_waiting() { return true; }
};

#endif

}  // namespace apes::cli::sweep
