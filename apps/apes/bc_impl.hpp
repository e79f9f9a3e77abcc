// The body of `apes bc` (stage 1) as a template over the environment E and pi^H's history depth D.
// bc.cpp instantiates it for CorridorMaze (depth 24) and bc_stack.cpp, compiled only with the
// Stack domain, for the Bullet Stack domain (depth 5), so that bc.cpp includes no Bullet header.
//
// run_bc_on<E, D>(o) writes o.out/config.json, state/ (the training state, for --resume),
// checkpoint/ (pi_h, pi_l and every prior), attention.json and, last, result.json, and prints the
// result beside the paper's Table 4 column of o.env.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>
#include <string_view>
#include <vector>

#include "apes/algo.hpp"
#include "apes/algo/stage1_config.hpp"
#include "apes/core.hpp"
#include "apes/env.hpp"
#include "apes/io/json_file.hpp"
#include "apes/io/progress.hpp"
#include "apes/methods.hpp"
#include "apes/paper/presets.hpp"
#include "command.hpp"
#include "environments.hpp"
#include "output.hpp"
#include "resume.hpp"
#include "run_files.hpp"
#include "stages.hpp"

namespace apes::cli {
namespace bc_detail {

// The paper's Table 4 (H(m) vs D_KL(pi^H || pi^H_0), "Corr/Stack") for the printed comparison.
struct PaperRow {
  std::string_view env;
  std::string_view name;
  double kl;
  double entropy;
};
inline constexpr PaperRow kTable4[] = {
    {"corridor", "apes", 0.16, 0.26},     {"corridor", "apes-h20", 0.11, 2.08},
    {"corridor", "apes-h10", 0.12, 1.78}, {"corridor", "apes-h1", 0.22, 0.78},
    {"corridor", "apes-s", 0.81, 0.70},   {"stack", "apes", 0.49, 1.20},
    {"stack", "apes-h20", 0.47, 2.26},    {"stack", "apes-h10", 0.49, 1.96},
    {"stack", "apes-h1", 0.65, 0.95},     {"stack", "apes-s", 0.75, 0.70}};

inline const PaperRow* paper_row(std::string_view env, std::string_view name) {
  for (const auto& r : kTable4)
    if (env == r.env && name == r.name) return &r;
  return nullptr;
}

inline const char* part_name(InputPart p) {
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

/// What APES's mask attends to (Table 4's question), for result.json: the mask's probability
/// mass softmax(l) and its share of the applied weights, summed by input kind (observation,
/// action, valid, task), and the probability by lag for each kind.
inline nlohmann::json attention_shares(const std::vector<MaskValue>& mask,
                                       const std::string& form) {
  nlohmann::json out;
  out["mask_form"] = form;
  double weights = 0;
  for (const MaskValue& m : mask) weights += m.weight;
  nlohmann::json by_kind = nlohmann::json::object(), weight_by_kind = nlohmann::json::object(),
                 by_lag = nlohmann::json::object();
  for (const MaskValue& m : mask) {
    const std::string kind = part_name(m.dim.part);
    by_kind[kind] = by_kind.value(kind, 0.0) + m.probability;
    weight_by_kind[kind] = weight_by_kind.value(kind, 0.0) + m.weight / weights;
    nlohmann::json& lags = by_lag[kind];
    if (lags.is_null()) lags = nlohmann::json::array();
    const auto lag = static_cast<std::size_t>(m.dim.lag);
    while (lags.size() <= lag) lags.push_back(0.0);
    lags[lag] = lags[lag].get<double>() + m.probability;
  }
  // The entropy of the applied weights normalised to sum 1: H(m) for the rescaled and softmax
  // forms, but not for the sigmoid form, whose H(m) (over softmax(l)) can reach 0 while most
  // weights stay near 1 (docs/fidelity.md, section 2).
  double h = 0;
  for (const MaskValue& m : mask)
    if (m.weight > 0) h -= m.weight / weights * math::log(m.weight / weights);
  out["weight_entropy_log10"] = h / std::numbers::ln10;  // math::log: the same bits on any CPU
  out["probability_by_kind"] = by_kind;
  out["weight_share_by_kind"] = weight_by_kind;
  out["probability_by_lag"] = by_lag;
  out["lag"] = "index i of probability_by_lag[kind] is the lag: s_{t-i}, a_{t-i}";
  return out;
}

/// The run's config: o.env's preset, then --config, --set and --seed (pi^H's depth must be
/// o.env's).
inline Stage1Config make_config(const BcOptions& o) {
  Stage1Config cfg;
  try {
    cfg = Stage1Config(paper::stage1_preset(o.preset, o.env));
    if (!o.config.empty()) {
      io::load_config(o.config, cfg);
      check_config_preset(o.config, io::to_json(cfg), o.preset);
    }
    refuse_owned_keys(o.overrides, kStage1OwnedKeys, "command line");
    if (!o.overrides.empty()) io::apply_overrides(cfg, o.overrides);
    if (o.seed_given) cfg.seed = o.seed;
    if (auto problem = paper::stage1_problem(cfg, o.env))
      throw Error(*problem, o.config.empty() ? "config" : o.config);
    if (auto problem = cfg.size_problem())
      throw Error(*problem, o.config.empty() ? "config" : o.config);
  } catch (const Error& e) {
    throw UsageError(e.what());
  }
  if (cfg.mask_lr == 0)
    std::fprintf(stderr, "apes bc: warning: mask_lr is 0: the attention mask never learns\n");
  return cfg;
}

}  // namespace bc_detail

/// --resume's check of E's settings against DIR/env.json. A run without env.json was made before
/// apes recorded them: with EnvironmentSettings<E>::kUnrecorded's settings where E records every
/// run's (json() is null for exactly those), unknown otherwise (a note, not checked).
template <class E>
void check_same_settings(const std::filesystem::path& dir, const nlohmann::json& settings) {
  if (std::filesystem::exists(dir / "env.json")) {
    check_same(dir, "env.json", settings);
  } else if (settings.is_null()) {
    return;
  } else if (EnvironmentSettings<E>::kAlwaysRecorded) {
    throw UsageError("--resume: " + dir.string() + " has no env.json, so it was made with " +
                     std::string(EnvironmentSettings<E>::kUnrecorded) + ", not this command's " +
                     settings.dump() + "; resume with the run's original settings");
  } else {
    std::fprintf(stderr,
                 "--resume: %s has no env.json (made before apes recorded it); the "
                 "environment's settings are not checked\n",
                 dir.string().c_str());
  }
}

/// Stage 1 of every prior of methods::Stage1Priors on environment E (named o.env) with pi^H's
/// history depth D.
template <class E, std::size_t D>
int run_bc_on(const BcOptions& o) {
  using Trainer = typename methods::trainer_for<Stage1, E, methods::PolicyOfDepth<D>,
                                                methods::Stage1Priors>::type;
  if (o.out.empty()) throw UsageError("--out DIR is required");
  const Stage1Config cfg = bc_detail::make_config(o);
  const io::CheckpointKind state_kind{"apes.stage1-state", 1, o.env};
  const std::filesystem::path dir(o.out);
  // The trainer is built from the command's config either way (same initial weights); a resumed
  // run then replaces its whole state with the saved one.
  // E's own settings (the Stack expert's noise, ...; --env-set): DIR/env.json, checked like
  // config.json. The trainer copies this environment for every episode.
  const E environment = EnvironmentSettings<E>::make(o.env_sets, o.env);
  const nlohmann::json settings = EnvironmentSettings<E>::json(environment);
  auto trainer = std::make_unique<Trainer>(cfg, environment);
  Output output = Output::open(dir, RunKind::stage1, o.resume, o.overwrite);
  StopMessage stop;
  if (o.resume) {
    check_same_config(dir, cfg);
    check_same_settings<E>(dir, settings);
    if (finished(dir, "bc")) return 0;
    const io::Checkpoint state = open_state(dir, state_kind);
    try {
      trainer->load_state(state);
    } catch (const Error& e) {
      throw UsageError(std::string("--resume: cannot load the training state: ") + e.what());
    }
    std::fprintf(stderr, "stage 1: resuming at update %lld of %lld from %s\n",
                 static_cast<long long>(trainer->updates()),
                 static_cast<long long>(cfg.total_updates()),
                 (dir / kStateFolder).string().c_str());
    stop.set(last_state_note(dir, state.info().dump()));
  } else {
    start_fresh(output);
    io::save_config(output.path() / "config.json", cfg);
    if (!settings.is_null()) io::write_json(output.path() / "env.json", settings);
    stop.set(no_state_yet(output));
  }

  const std::int64_t total = cfg.total_updates();
  io::ProgressOptions po;
  po.label = "stage 1";
  po.unit = "updates";
  po.first_step = trainer->updates();  // a resumed run's rate counts the updates it makes
  io::Progress progress(total, po);
  try {
    trainer->train(
        [&](const Stage1Progress& p) {
          progress.set("nll", p.losses->nll);
          const auto names = Trainer::prior_names();
          for (std::size_t i = 0; i < names.size(); ++i)
            if (names[i] == "apes" || names[i] == "apes-h20" || names[i] == "apes-s")
              progress.set(std::string("kl_") + std::string(names[i]), p.losses->prior_kl[i]);
          progress.set("H(m)", p.losses->mask_entropy_log10[0]);
          progress.update(p.update);
        },
        [&] {
          write_state(output, state_kind, *trainer,
                      {{"updates", trainer->updates()}, {"episodes", trainer->replay().added()}},
                      stop);
          if (o.inject_nan > 0 && trainer->updates() >= o.inject_nan)
            trainer->template prior<0>().parameters().back()->value(0, 0) =
                NAN;  // APES's logit bias
        });
  } catch (const Error& e) {
    throw fault_with_state(e, output);
  }
  progress.finish();
  training_done(output, stop);
  const std::filesystem::path out = output.path();

  std::fprintf(stderr, "evaluating ...\n");
  const Stage1Result r = trainer->evaluate();
  trainer->save_checkpoint(out / "checkpoint");

  nlohmann::json result;
  result["env"] = o.env;
  result["preset"] = cfg.preset;
  result["seed"] = cfg.seed;
  if (!settings.is_null()) result["env_settings"] = settings;
  nlohmann::json priors = nlohmann::json::object();
  for (const auto& p : r.priors)
    priors[p.name] = {{"kl", p.kl},
                      {"kl_level", std::string(to_string(p.kl_level))},
                      {"mask_entropy_log10", p.mask_entropy_log10}};
  result["priors"] = priors;
  result["attention"] = bc_detail::attention_shares(trainer->attention("apes"), cfg.mask_form);
  result["policy_return_mean"] = r.policy_return_mean;
  result["policy_success_rate"] = r.policy_success_rate;
  result["expert_return_mean"] = r.expert_return_mean;
  result["expert_success_rate"] = r.expert_success_rate;
  result["random_return_mean"] = r.random_return_mean;
  nlohmann::json per_task = nlohmann::json::array();
  for (const auto& t : r.source_tasks) {
    per_task.push_back({{"task", t.task},
                        {"policy_return_mean", t.policy_return_mean},
                        {"policy_success_rate", t.policy_success_rate},
                        {"expert_return_mean", t.expert_return_mean},
                        {"expert_success_rate", t.expert_success_rate}});
    if constexpr (requires(const E& e) { e.failure_cause(); })
      per_task.back()["policy_failures"] = t.policy_failures;
  }
  result["source_tasks"] = per_task;
  result["final_nll"] = r.final_nll;
  result["updates"] = r.updates;
  result["episodes"] = r.episodes;
  result["train_seconds"] = r.train_seconds;

  nlohmann::json att;
  att["method"] = "apes";
  att["igf"] = "attention(h20)";
  att["entropy_log10"] = r.priors.front().mask_entropy_log10;
  att["mask_form"] = cfg.mask_form;
  att["value"] = "weight = the factor applied (" + cfg.mask_form +
                 " form, igf/mask.hpp), probability = softmax(l)_i";
  nlohmann::json dims = nlohmann::json::array();
  for (const MaskValue& m : trainer->attention("apes"))
    dims.push_back({{"kind", bc_detail::part_name(m.dim.part)},
                    {"component", m.dim.component},
                    {"lag", m.dim.lag},
                    {"weight", m.weight},
                    {"probability", m.probability}});
  att["dims"] = dims;
  io::write_json(out / "attention.json", att);
  write_checksums(out);                         // the run as one unit (run_files.hpp)
  io::write_json(out / "result.json", result);  // last: its presence marks a finished run

  io::Table table({{"prior", 0},
                   {"KL level", 0},
                   {"KL (nats)", 4},
                   {"H(m) log10", 3},
                   {"paper KL", 2},
                   {"paper H(m)", 2}});
  for (const auto& p : r.priors) {
    const bc_detail::PaperRow* row = bc_detail::paper_row(o.env, p.name);
    table.add_row({p.name, std::string(to_string(p.kl_level)), p.kl, p.mask_entropy_log10,
                   row ? io::Cell(row->kl) : io::Cell(""),
                   row ? io::Cell(row->entropy) : io::Cell("")});
  }
  std::cout << "\nstage 1 on " << o.env << " (" << cfg.preset << ", seed " << cfg.seed
            << "): " << r.updates << " updates, " << r.episodes << " episodes, " << r.train_seconds
            << " s\n\n";
  table.print(std::cout);
  std::printf("\nAPES's mask (%s form) puts its probability on:", cfg.mask_form.c_str());
  for (const auto& [kind, share] : result["attention"]["probability_by_kind"].items())
    std::printf(" %s %.1f%%", kind.c_str(), 100 * share.template get<double>());
  std::printf("\n");
  constexpr bool classified = requires(const E& e) { e.failure_cause(); };
  std::vector<io::Column> columns{{"source task", 0},
                                  {"clone return", 3},
                                  {"clone success", 2},
                                  {"expert return", 3},
                                  {"expert success", 2}};
  if (classified) columns.push_back({"the clone's failures", 0});
  io::Table tasks(std::move(columns));
  for (const auto& t : r.source_tasks) {
    std::vector<io::Cell> row{t.task, t.policy_return_mean, t.policy_success_rate,
                              t.expert_return_mean, t.expert_success_rate};
    std::string causes;
    for (const auto& [cause, count] : t.policy_failures)
      causes += (causes.empty() ? "" : ", ") + cause + " " + std::to_string(count);
    if (classified) row.emplace_back(causes);
    tasks.add_row(std::move(row));
  }
  std::printf("\nthe deterministic clone on each source task (%lld episode%s each):\n",
              static_cast<long long>(cfg.eval_episodes_per_task),
              cfg.eval_episodes_per_task == 1 ? "" : "s");
  tasks.print(std::cout);
  std::printf("\npolicy return %.3f (success %.3f) | expert %.3f | random %.3f | ratio %.3f\n",
              r.policy_return_mean, r.policy_success_rate, r.expert_return_mean,
              r.random_return_mean,
              r.expert_return_mean > 0 ? r.policy_return_mean / r.expert_return_mean : 0.0);
  std::printf("wrote %s/{config.json, result.json, attention.json, checkpoint/}\n",
              out.string().c_str());
  return 0;
}

}  // namespace apes::cli
