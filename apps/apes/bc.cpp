// `apes bc`: stage 1, variational behavioural cloning with DAgger, training the policy and every
// prior of the ablation in one run (section 4.1, appendix A).
//
//   apes bc --env corridor --preset quick|paper|smoke --seed S --out DIR [--config FILE]
//           [--set key=value ...] [--resume]
//
// Writes DIR/config.json (every hyperparameter used), DIR/state/ (the training state every
// checkpoint_every updates, for --resume: resume.hpp), DIR/checkpoint/ (pi_h, pi_l and every prior
// in nn's checked parameter format), DIR/attention.json (the APES mask per flattened input
// dimension) and, last, DIR/result.json; shows progress while training and prints a result table.
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "apes/algo.hpp"
#include "apes/core.hpp"
#include "apes/env.hpp"
#include "apes/io/json_file.hpp"
#include "apes/io/progress.hpp"
#include "apes/io/stage1_config.hpp"
#include "apes/methods.hpp"
#include "command.hpp"
#include "resume.hpp"
#include "stages.hpp"

namespace apes::cli {
namespace {

using CorridorTrainer =
    methods::trainer_for<Stage1, CorridorMaze<>, methods::Policy, methods::Stage1Priors>::type;

// The paper's Table 4 (CorridorMaze column) for the printed comparison.
struct PaperRow {
  const char* name;
  double kl;
  double entropy;
};
constexpr PaperRow kTable4[] = {{"apes", 0.16, 0.26},
                                {"apes-h20", 0.11, 2.08},
                                {"apes-h10", 0.12, 1.78},
                                {"apes-h1", 0.22, 0.78},
                                {"apes-s", 0.81, 0.70}};

const io::CheckpointKind kStage1State{"apes.stage1-state", 1, "corridor"};

const PaperRow* paper_row(const std::string& name) {
  for (const auto& r : kTable4)
    if (name == r.name) return &r;
  return nullptr;
}

const char* part_name(InputPart p) {
  switch (p) {
    case InputPart::observation:
      return "observation";
    case InputPart::action:
      return "action";
    case InputPart::valid:
      return "valid";
    case InputPart::task:
      return "task";
  }
  return "?";
}

io::Stage1ConfigFile make_config(const BcOptions& o) {
  io::Stage1ConfigFile cfg;
  try {
    cfg = io::Stage1ConfigFile(stage1_preset(o.preset));
    if (!o.config.empty()) io::load_config(o.config, cfg);
    if (!o.overrides.empty()) io::apply_overrides(cfg, o.overrides);
    if (o.seed_given) cfg.seed = o.seed;
    if (auto problem = cfg.validate())
      throw Error(*problem, o.config.empty() ? "config" : o.config);
  } catch (const Error& e) {
    throw UsageError(e.what());
  }
  return cfg;
}

}  // namespace

int run_bc(const BcOptions& o) {
  if (o.env != "corridor")
    throw UsageError(
        "stage 1 runs on --env corridor (the environment with a source-task set and "
        "a scripted expert); got '" +
        o.env + "'");
  if (o.out.empty()) throw UsageError("--out DIR is required");
  const io::Stage1ConfigFile cfg = make_config(o);
  const std::filesystem::path out(o.out);
  // The trainer is built from the command's config either way (same initial weights); a resumed
  // run then replaces its whole state with the saved one.
  auto trainer = std::make_unique<CorridorTrainer>(cfg);
  if (o.resume) {
    check_same(out, "config.json", io::to_json(cfg));
    if (finished(out, "bc")) return 0;
    const io::Checkpoint state = open_state(out, kStage1State);
    try {
      trainer->load_state(state);
    } catch (const Error& e) {
      throw UsageError(std::string("--resume: cannot load the training state: ") + e.what());
    }
    std::fprintf(stderr, "stage 1: resuming at update %lld of %lld from %s\n",
                 static_cast<long long>(trainer->updates()),
                 static_cast<long long>(cfg.total_updates()),
                 (out / kStateFolder).string().c_str());
  } else {
    start_fresh(out);
    io::save_config(out / "config.json", cfg);
  }

  const std::int64_t total = cfg.total_updates();
  io::ProgressOptions po;
  po.label = "stage 1";
  po.unit = "updates";
  io::Progress progress(total, po);
  try {
    trainer->train(
        [&](const Stage1Progress& p) {
          progress.set("nll", p.losses->nll);
          const auto names = CorridorTrainer::prior_names();
          for (std::size_t i = 0; i < names.size(); ++i)
            if (names[i] == "apes" || names[i] == "apes-h20" || names[i] == "apes-s")
              progress.set(std::string("kl_") + std::string(names[i]), p.losses->prior_kl[i]);
          progress.set("H(m)", p.losses->mask_entropy_log10[0]);
          progress.update(p.update);
        },
        [&] {
          write_state(out, kStage1State, *trainer,
                      {{"updates", trainer->updates()}, {"episodes", trainer->replay().added()}});
          if (o.inject_nan > 0 && trainer->updates() >= o.inject_nan)
            trainer->prior<0>().parameters().back()->value(0, 0) = NAN;  // APES's logit bias
        });
  } catch (const Error& e) {
    throw fault_with_state(e, out);
  }
  progress.finish();

  std::fprintf(stderr, "evaluating ...\n");
  const Stage1Result r = trainer->evaluate();
  trainer->save_checkpoint(out / "checkpoint");

  nlohmann::json result;
  result["env"] = o.env;
  result["preset"] = cfg.preset;
  result["seed"] = cfg.seed;
  nlohmann::json priors = nlohmann::json::object();
  for (const auto& p : r.priors)
    priors[p.name] = {{"kl", p.kl},
                      {"kl_level", std::string(to_string(p.kl_level))},
                      {"mask_entropy_log10", p.mask_entropy_log10}};
  result["priors"] = priors;
  result["policy_return_mean"] = r.policy_return_mean;
  result["policy_success_rate"] = r.policy_success_rate;
  result["expert_return_mean"] = r.expert_return_mean;
  result["expert_success_rate"] = r.expert_success_rate;
  result["random_return_mean"] = r.random_return_mean;
  result["final_nll"] = r.final_nll;
  result["updates"] = r.updates;
  result["episodes"] = r.episodes;
  result["train_seconds"] = r.train_seconds;

  nlohmann::json att;
  att["method"] = "apes";
  att["igf"] = "attention(h20)";
  att["entropy_log10"] = r.priors.front().mask_entropy_log10;
  att["value"] = "weight = exp(l_i - max l) (the factor applied), probability = softmax(l)_i";
  nlohmann::json dims = nlohmann::json::array();
  for (const MaskValue& m : trainer->attention("apes"))
    dims.push_back({{"kind", part_name(m.dim.part)},
                    {"component", m.dim.component},
                    {"lag", m.dim.lag},
                    {"weight", m.weight},
                    {"probability", m.probability}});
  att["dims"] = dims;
  io::write_json(out / "attention.json", att);
  io::write_json(out / "result.json", result);  // last: its presence marks a finished run

  io::Table table({{"prior", 0},
                   {"KL level", 0},
                   {"KL (nats)", 4},
                   {"H(m) log10", 3},
                   {"paper KL", 2},
                   {"paper H(m)", 2}});
  for (const auto& p : r.priors) {
    const PaperRow* row = paper_row(p.name);
    table.add_row({p.name, std::string(to_string(p.kl_level)), p.kl, p.mask_entropy_log10,
                   row ? io::Cell(row->kl) : io::Cell(""),
                   row ? io::Cell(row->entropy) : io::Cell("")});
  }
  std::cout << "\nstage 1 on corridor (" << cfg.preset << ", seed " << cfg.seed
            << "): " << r.updates << " updates, " << r.episodes << " episodes, " << r.train_seconds
            << " s\n\n";
  table.print(std::cout);
  std::printf("\npolicy return %.3f (success %.3f) | expert %.3f | random %.3f | ratio %.3f\n",
              r.policy_return_mean, r.policy_success_rate, r.expert_return_mean,
              r.random_return_mean,
              r.expert_return_mean > 0 ? r.policy_return_mean / r.expert_return_mean : 0.0);
  std::printf("wrote %s/{config.json, result.json, attention.json, checkpoint/}\n",
              out.string().c_str());
  return 0;
}

namespace {

void setup_bc(CLI::App& app, Outcome& outcome) {
  CLI::App* cmd = app.add_subcommand(
      "bc", "Stage 1: behavioural cloning with DAgger, training every prior at once.");
  auto opt = std::make_shared<BcOptions>();
  cmd->add_option("--env", opt->env, "Environment (corridor)")->capture_default_str();
  cmd->add_option("--preset", opt->preset, "Hyperparameter preset: quick, paper or smoke")
      ->capture_default_str();
  cmd->add_option("--seed", opt->seed, "Seed of every random number (overrides the config's)")
      ->each([opt](const std::string&) { opt->seed_given = true; });
  cmd->add_option("--out", opt->out, "Output directory")->required();
  cmd->add_option("--config", opt->config,
                  "JSON file overlaid on the preset (strict keys; see DIR/config.json)");
  cmd->add_option("--set", opt->overrides, "Override one key: --set lr=1e-3 (repeatable)");
  cmd->add_flag("--resume", opt->resume,
                "Continue the interrupted run in DIR from its last training state (give the "
                "run's original options; the result is bit-identical to an uninterrupted run)");
  // Testing only (hidden): poison a weight of the APES prior with NaN right after the first
  // training-state checkpoint at or after this update, to exercise the numerical-fault stop.
  cmd->add_option("--inject-nan", opt->inject_nan)->group("");
  cmd->footer(
      "Examples:\n"
      "  apes bc --env corridor --preset quick --seed 0 --out runs/bc-quick\n"
      "  apes bc --env corridor --preset smoke --out /tmp/bc --set episodes=64\n"
      "  apes bc --env corridor --preset quick --seed 0 --out runs/bc-quick --resume\n"
      "Writes DIR/config.json, DIR/state/, DIR/checkpoint/, DIR/attention.json and, last,\n"
      "DIR/result.json.");
  cmd->callback([opt, &outcome] { run("bc", outcome, [&] { return run_bc(*opt); }); });
}

const Registration register_bc{"bc", 20, &setup_bc};

}  // namespace
}  // namespace apes::cli
