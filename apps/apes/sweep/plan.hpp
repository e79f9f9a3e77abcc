// What `apes sweep` runs: the toolkit's environments, transfer tasks and methods as the sweep spec
// may name them (io/sweep_spec.hpp expands the spec against this catalog), the check of every
// run's config before anything starts (the env's or task's preset, then the spec's overrides, as
// the child will build it, so that a misspelt key fails the sweep at once, not a run hours in),
// and each run's command line.
#pragma once

#include <algorithm>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "../environments.hpp"
#include "../stages.hpp"
#include "apes/algo/stage1_config.hpp"
#include "apes/algo/stage2_config.hpp"
#include "apes/core/error.hpp"
#include "apes/env/corridor_maze.hpp"
#include "apes/io/sweep_spec.hpp"
#include "apes/methods.hpp"
#include "apes/paper/presets.hpp"

namespace apes::cli::sweep {

using io::PlannedRun;

/// The environments, transfer tasks and methods of this executable.
inline io::SweepCatalog catalog() {
  io::SweepCatalog c;
  for (const CommandEnvironment& e : kEnvironments) {
    if (!e.stages || !e.built) continue;
    io::SweepCatalog::Env env{std::string(e.name), {}};
    for (std::string_view t : e.transfer_tasks) env.tasks.emplace_back(t);
    c.envs.push_back(env);
  }
  for (std::string_view name : methods::names(methods::All{})) {
    bool needs = false, flat = false;
    methods::with_method(methods::All{}, name, [&](auto tag) {
      using M = typename decltype(tag)::type;
      needs = methods::needs_stage1_v<M>;
      flat = M::flat_policy;
    });
    c.methods.push_back({std::string(name), needs, flat});
  }
  return c;
}

/// Builds every run's config as the child will (the env's or task's preset, then the spec's
/// overrides) so that a typo in an override is reported before the first run starts.
inline void check_overrides(const io::SweepSpec& spec, const std::vector<PlannedRun>& runs,
                            const io::SweepCatalog& catalog, const std::string& where) {
  const auto fail = [&](const std::string& what, const Error& e) {
    throw InputError(what + ": " + e.what(), where);
  };
  // per env and stage-1 tag; per group, task, prior
  std::map<std::string, bool> stage1_checked, stage2_checked;
  for (const auto& r : runs) {
    // The environment's settings by name (their values are checked when the run starts).
    for (const auto& item : r.env_sets) {
      const std::string what = "groups[" + std::to_string(r.group) + "].env_set";
      const std::string key = item.substr(0, item.find('='));
      const CommandEnvironment* e = find_environment(r.env);
      if (e == nullptr || e->settings.empty())
        throw InputError(what + ": environment '" + r.env + "' has no settings (" + item + ")",
                         where);
      if (std::find(e->settings.begin(), e->settings.end(), key) == e->settings.end())
        throw InputError(what + ": " + r.env + " has no setting '" + key +
                             "'; valid settings: " + join(e->settings),
                         where);
    }
    if (r.stage == PlannedRun::Stage::one) {
      if (stage1_checked[r.env + "@" + r.tag]) continue;
      stage1_checked[r.env + "@" + r.tag] = true;
      try {
        Stage1Config cfg(paper::stage1_preset(spec.preset, r.env));
        refuse_owned_keys(r.overrides, kStage1OwnedKeys, "stage1_set");
        io::apply_overrides(cfg, r.overrides, "stage1_set");
        if (auto problem = paper::stage1_problem(cfg, r.env)) throw Error(*problem, "stage1_set");
        if (auto problem = cfg.size_problem()) throw Error(*problem, "stage1_set");
      } catch (const Error& e) {
        fail("stage1_set", e);
      }
      continue;
    }
    bool needs_prior = false;  // expand() checked that the method is in the catalog
    for (const auto& m : catalog.methods)
      if (m.name == r.method) needs_prior = m.needs_stage1;
    const std::string key =
        std::to_string(r.group) + "/" + r.task + "/" + (needs_prior ? "1" : "0");
    if (stage2_checked[key]) continue;
    stage2_checked[key] = true;
    const std::string name = "groups[" + std::to_string(r.group) + "].stage2_set";
    try {
      Stage2Config cfg(paper::stage2_preset(spec.preset, r.task, needs_prior));
      refuse_owned_keys(r.overrides, kStage2OwnedKeys, name);
      io::apply_overrides(cfg, r.overrides, name);
      if (auto problem = cfg.validate()) throw Error(*problem, name);
      if (auto problem = cfg.size_problem()) throw Error(*problem, name);
      if (cfg.task != r.task) throw Error("the overrides change the task", name);
    } catch (const Error& e) {
      fail(name, e);
    }
  }
}

/// The child's command line (after the executable) for a run in DIR.
inline std::vector<std::string> command_of(const io::SweepSpec& spec, const PlannedRun& r,
                                           bool resume, bool overwrite) {
  std::vector<std::string> a{"--threads", std::to_string(spec.threads)};
  if (r.stage == PlannedRun::Stage::one) {
    a.insert(a.end(), {"bc", "--env", r.env});
  } else {
    a.insert(a.end(), {"transfer", "--env", r.env, "--task", r.task, "--method", r.method});
    if (!r.from.empty()) a.insert(a.end(), {"--from", r.from});
    if (r.pretrained_high_level) a.emplace_back("--pretrained-high-level");
  }
  a.insert(a.end(), {"--preset", spec.preset, "--seed", std::to_string(r.seed), "--out", r.id});
  for (const auto& o : r.overrides) a.insert(a.end(), {"--set", o});
  for (const auto& e : r.env_sets) a.insert(a.end(), {"--env-set", e});
  if (resume) a.emplace_back("--resume");
  if (overwrite) a.emplace_back("--overwrite");
  return a;
}

}  // namespace apes::cli::sweep
