// Sweep specifications: which stage-1 and stage-2 runs a sweep makes (`apes sweep SPEC.json`).
//
// A spec is a JSON file with strict keys (io/config.hpp), for example sweeps/table2-corridor.json:
//
//   {
//     "name": "table2-corridor",
//     "preset": "quick",
//     "seeds": [0, 1, 2, 3, 4],
//     "groups": [
//       {"env": "corridor", "tasks": ["sparse-2", "semi-sparse-4"],
//        "methods": ["apes", "apes-h20", "rec-sac"]}
//     ]
//   }
//
// expand() turns it into runs. Stage-1 runs are shared: one per environment and seed serves every
// method of every group that reuses stage-1 modules (the paper trains all priors at once against
// one policy), and a group without methods asks for the stage-1 runs alone (Table 4). Every
// stage-2 run is identified by env, task, method, tag and seed; its folder inside the sweep's
// output directory is that identity:
//
//   bc/<env>/seed-<S>                                  stage 1
//   bc/<env>@<stage1_tag>/seed-<S>                     stage 1 of a group's own stage1_set
//   <env>/<task>/<method>[@<tag>][+pretrained]/seed-<S>  stage 2
//
// Two groups that name the same run, a name repeated inside a list, an unknown env, task or
// method, and a tag that is not a plain name are apes::InputErrors naming the key and the file.
#pragma once

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include "apes/core/error.hpp"
#include "apes/io/config.hpp"
#include "apes/io/json_file.hpp"

namespace apes::io {

/// One block of runs: every task × method × seed of one environment.
struct SweepGroup {
  std::string env;                 // empty: the catalog's first environment (the command's default)
  std::vector<std::string> tasks;  // transfer tasks; empty with no methods (stage 1 only)
  std::vector<std::string> methods;     // empty: the stage-1 runs of `seeds` only
  std::vector<std::uint64_t> seeds;     // empty: the spec's seeds
  std::vector<std::string> stage2_set;  // `apes transfer --set` overrides of this group's runs
  bool pretrained_high_level = false;   // Table 5: pi^H starts from stage 1's
  std::string tag;  // a variant's name (part of the run folder), e.g. "qlr-1e-4"
  // Stage-1 runs of other settings: `stage1_set` (after the spec's) in bc/<env>@<stage1_tag>/.
  std::string stage1_tag;
  std::vector<std::string> stage1_set;
  // Every stage-2 run of the group transfers from this seed's stage-1 run (the paper's protocol:
  // the best stage-1 seed, tools/paper_protocol.py); -1: each seed from its own.
  std::int64_t from_seed = -1;
  // The environment's settings of the group's runs, both stages (`apes bc/transfer --env-set`);
  // its stage-1 runs need a stage1_tag, as with stage1_set.
  std::vector<std::string> env_set;

  static auto fields() {
    using G = SweepGroup;
    return std::tuple{
        field("env", &G::env,
              "environment of the group's runs (absent or empty: the command's default)"),
        field("tasks", &G::tasks, "transfer tasks (empty only for a stage-1 group)"),
        field("methods", &G::methods,
              "stage-2 methods (empty: only the stage-1 runs of the group's seeds)"),
        field("seeds", &G::seeds, "seeds of the group's runs (empty: the spec's seeds)"),
        field("stage2_set", &G::stage2_set,
              "stage-2 overrides key=value, as `apes transfer --set` (keep the same for one tag)"),
        field("pretrained_high_level", &G::pretrained_high_level,
              "start pi^H from the stage-1 run's pi^H (Table 5, covariate shift)"),
        field("tag", &G::tag, "variant name added to the run folders ([a-z0-9._-], may be empty)"),
        field("stage1_tag", &G::stage1_tag,
              "the group's stage-1 runs are bc/<env>@<stage1_tag>/seed-S (needed with stage1_set)"),
        field("stage1_set", &G::stage1_set,
              "stage-1 overrides key=value of the group's stage-1 runs, after the spec's"),
        field("from_seed", &G::from_seed,
              "every stage-2 run transfers from this seed's stage-1 run (-1: from its own seed)",
              in_range(std::int64_t{-1}, std::numeric_limits<std::int64_t>::max())),
        field("env_set", &G::env_set,
              "the environment's settings KEY=VALUE of the group's stage-1 and stage-2 runs, as "
              "`apes bc --env-set` (with a stage1_tag)")};
  }
};

/// The whole spec.
struct SweepSpec {
  std::string name;
  std::string description;
  std::string preset = "quick";
  std::vector<std::uint64_t> seeds{0};
  std::int32_t threads = 1;
  std::vector<std::string> stage1_set;
  std::vector<SweepGroup> groups;

  static auto fields() {
    using S = SweepSpec;
    return std::tuple{
        field("name", &S::name, "the sweep's name ([a-z0-9._-]; names its index file)",
              non_empty{}),
        field("description", &S::description, "free text (what the sweep reproduces)"),
        field("preset", &S::preset, "preset of every run", one_of{"paper", "quick", "smoke"}),
        field("seeds", &S::seeds, "seeds of every group that gives none", non_empty{}),
        field("threads", &S::threads, "OpenMP threads of each run (apes --threads)",
              in_range(1, 256)),
        field("stage1_set", &S::stage1_set,
              "stage-1 overrides key=value for every stage-1 run, as `apes bc --set`"),
        field("groups", &S::groups, "blocks of runs", non_empty{})};
  }
};

/// What expand() checks names against: the environments with their transfer tasks (the first is
/// the environment of a group that names none), and the methods with whether each reuses
/// stage-1 modules.
struct SweepCatalog {
  struct Env {
    std::string name;
    std::vector<std::string> tasks;
  };
  struct Method {
    std::string name;
    bool needs_stage1 = true;
    bool flat = false;  // no high level (pretrained_high_level does not apply)
  };
  std::vector<Env> envs;
  std::vector<Method> methods;
};

/// One run of an expanded sweep.
struct PlannedRun {
  enum class Stage { one, two };
  Stage stage = Stage::one;
  std::string id;  // the run's folder inside the sweep directory (see the header comment)
  std::string env, task, method, tag;
  std::uint64_t seed = 0;
  bool pretrained_high_level = false;
  std::vector<std::string> overrides;  // --set of the run
  std::vector<std::string> env_sets;   // --env-set of the run
  std::string from;                    // stage 2 reusing stage-1 modules: the stage-1 run's id
  std::size_t group = 0;               // the spec's group that asked for it (stage 2)
};

/// Reads a spec file strictly (unknown keys, wrong types and bad values are InputErrors).
inline SweepSpec load_sweep_spec(const std::filesystem::path& path) {
  SweepSpec spec;
  load_config(path, spec);
  return spec;
}

namespace detail {

inline bool plain_name(std::string_view s) {
  return !s.empty() && s.size() <= 64 && s != "." && s != ".." &&
         std::all_of(s.begin(), s.end(), [](char c) {
           return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '.' || c == '_' ||
                  c == '-';
         });
}

template <class T>
std::string show(const T& v) {
  if constexpr (std::is_same_v<T, std::string>)
    return cat("'", v, "'");
  else
    return std::to_string(v);
}

/// A value repeated inside one list is an error naming its key.
template <class T>
void no_repeats(const std::vector<T>& values, const std::string& key, std::string_view where) {
  for (std::size_t i = 0; i < values.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (values[i] == values[j])
        throw InputError(cat(key, "[", std::to_string(i), "]: ", show(values[i]), " is already ",
                             key, "[", std::to_string(j), "]"),
                         where);
}

template <class T>
std::string join_names(const std::vector<T>& items) {
  std::string s;
  for (const auto& i : items) s += (s.empty() ? "" : ", ") + i.name;
  return s;
}

}  // namespace detail

/// The runs of a spec, stage-1 runs first (in order of env and seed), then stage-2 runs by seed,
/// and for one seed in group, task and method order. `where` names the spec file in error messages.
inline std::vector<PlannedRun> expand(const SweepSpec& spec, const SweepCatalog& catalog,
                                      std::string_view where) {
  using detail::cat;
  if (!detail::plain_name(spec.name))
    throw InputError(
        cat("name: '", spec.name, "' is not a plain name (1 to 64 of a-z, 0-9, '.', '_', '-')"),
        where);
  detail::no_repeats(spec.seeds, "seeds", where);
  std::vector<PlannedRun> stage1, stage2;
  std::map<std::string, std::size_t> stage2_ids;  // id -> group
  const auto add_stage1 = [&](const SweepGroup& group, std::uint64_t seed) {
    const std::string id = cat("bc/", group.env, group.stage1_tag.empty() ? "" : "@",
                               group.stage1_tag, "/seed-", std::to_string(seed));
    std::vector<std::string> overrides = spec.stage1_set;
    overrides.insert(overrides.end(), group.stage1_set.begin(), group.stage1_set.end());
    for (const auto& r : stage1)
      if (r.id == id) {
        if (r.overrides != overrides || r.env_sets != group.env_set)
          throw InputError(cat("two groups give the stage-1 runs of ", id,
                               " other stage1_set overrides or env_set settings (give one of "
                               "them another stage1_tag)"),
                           where);
        return id;
      }
    PlannedRun r;
    r.stage = PlannedRun::Stage::one;
    r.id = id;
    r.env = group.env;
    r.tag = group.stage1_tag;
    r.seed = seed;
    r.overrides = std::move(overrides);
    r.env_sets = group.env_set;
    stage1.push_back(std::move(r));
    return id;
  };
  for (std::size_t g = 0; g < spec.groups.size(); ++g) {
    SweepGroup group = spec.groups[g];
    if (group.env.empty() && !catalog.envs.empty()) group.env = catalog.envs.front().name;
    const std::string key = cat("groups[", std::to_string(g), "]");
    const auto env = std::find_if(catalog.envs.begin(), catalog.envs.end(),
                                  [&](const auto& e) { return e.name == group.env; });
    if (env == catalog.envs.end())
      throw InputError(cat(key, ".env: unknown environment '", group.env,
                           "'; valid environments: ", detail::join_names(catalog.envs)),
                       where);
    if (!group.tag.empty() && !detail::plain_name(group.tag))
      throw InputError(cat(key, ".tag: '", group.tag,
                           "' is not a plain name (1 to 64 of a-z, 0-9, '.', '_', '-')"),
                       where);
    if (!group.stage1_tag.empty() && !detail::plain_name(group.stage1_tag))
      throw InputError(cat(key, ".stage1_tag: '", group.stage1_tag,
                           "' is not a plain name (1 to 64 of a-z, 0-9, '.', '_', '-')"),
                       where);
    if (!group.env_set.empty() && group.stage1_tag.empty())
      throw InputError(cat(key,
                           ".env_set: a group's own environment settings need a stage1_tag "
                           "(its stage-1 runs' folders bc/<env>@<stage1_tag>/, apart from the "
                           "spec's)"),
                       where);
    for (std::size_t i = 0; i < group.env_set.size(); ++i)
      if (group.env_set[i].find('=') == std::string::npos)
        throw InputError(cat(key, ".env_set[", std::to_string(i), "]: '", group.env_set[i],
                             "' is not KEY=VALUE"),
                         where);
    if (!group.stage1_set.empty() && group.stage1_tag.empty())
      throw InputError(cat(key,
                           ".stage1_set: a group's own stage-1 settings need a stage1_tag (the "
                           "runs' folders bc/<env>@<stage1_tag>/, apart from the spec's)"),
                       where);
    const std::vector<std::uint64_t>& seeds = group.seeds.empty() ? spec.seeds : group.seeds;
    detail::no_repeats(group.seeds, key + ".seeds", where);
    detail::no_repeats(group.tasks, key + ".tasks", where);
    detail::no_repeats(group.methods, key + ".methods", where);
    if (group.methods.empty()) {
      if (!group.tasks.empty() || !group.stage2_set.empty() || group.pretrained_high_level ||
          !group.tag.empty())
        throw InputError(cat(key,
                             ": a group without methods asks for stage-1 runs only; give it "
                             "no tasks, stage2_set, pretrained_high_level or tag"),
                         where);
      if (group.from_seed >= 0)
        throw InputError(cat(key, ".from_seed: a group without methods makes no transfers"), where);
      for (const auto s : seeds) add_stage1(group, s);
      continue;
    }
    if (group.tasks.empty())
      throw InputError(cat(key, ".tasks: a group with methods needs at least one transfer task"),
                       where);
    for (std::size_t t = 0; t < group.tasks.size(); ++t)
      if (std::find(env->tasks.begin(), env->tasks.end(), group.tasks[t]) == env->tasks.end()) {
        std::string valid;
        for (const auto& n : env->tasks) valid += (valid.empty() ? "" : ", ") + n;
        throw InputError(cat(key, ".tasks[", std::to_string(t), "]: unknown task '", group.tasks[t],
                             "' for environment '", group.env, "'; valid tasks: ", valid),
                         where);
      }
    for (std::size_t m = 0; m < group.methods.size(); ++m) {
      const auto method = std::find_if(catalog.methods.begin(), catalog.methods.end(),
                                       [&](const auto& c) { return c.name == group.methods[m]; });
      if (method == catalog.methods.end())
        throw InputError(
            cat(key, ".methods[", std::to_string(m), "]: unknown method '", group.methods[m],
                "'; valid methods: ", detail::join_names(catalog.methods)),
            where);
      if (group.pretrained_high_level && method->flat)
        throw InputError(cat(key, ".methods[", std::to_string(m), "]: method '", group.methods[m],
                             "' has a flat policy, no high level to pretrain "
                             "(pretrained_high_level is true)"),
                         where);
    }
    for (const auto& task : group.tasks)
      for (const auto& method_name : group.methods) {
        const auto& method = *std::find_if(catalog.methods.begin(), catalog.methods.end(),
                                           [&](const auto& c) { return c.name == method_name; });
        for (const auto s : seeds) {
          PlannedRun r;
          r.stage = PlannedRun::Stage::two;
          r.env = group.env;
          r.task = task;
          r.method = method_name;
          r.tag = group.tag;
          r.seed = s;
          r.pretrained_high_level = group.pretrained_high_level;
          r.overrides = group.stage2_set;
          r.env_sets = group.env_set;
          r.group = g;
          r.id =
              cat(group.env, "/", task, "/", method_name, group.tag.empty() ? "" : "@", group.tag,
                  group.pretrained_high_level ? "+pretrained" : "", "/seed-", std::to_string(s));
          if (const auto [it, fresh] = stage2_ids.emplace(r.id, g); !fresh)
            throw InputError(
                cat(key, " repeats the run ", r.id, " of groups[", std::to_string(it->second),
                    "] (give one of them another tag or other seeds)"),
                where);
          if (method.needs_stage1 || group.pretrained_high_level)
            r.from = add_stage1(
                group, group.from_seed >= 0 ? static_cast<std::uint64_t>(group.from_seed) : s);
          stage2.push_back(std::move(r));
        }
      }
  }
  std::stable_sort(stage1.begin(), stage1.end(), [](const auto& a, const auto& b) {
    return std::tie(a.env, a.tag, a.seed) < std::tie(b.env, b.tag, b.seed);
  });
  // Seed-major: every method of the first seed before the second seed's, so that an unfinished
  // sweep has whole seeds of every method to compare.
  std::stable_sort(stage2.begin(), stage2.end(),
                   [](const auto& a, const auto& b) { return a.seed < b.seed; });
  stage1.insert(stage1.end(), std::make_move_iterator(stage2.begin()),
                std::make_move_iterator(stage2.end()));
  return stage1;
}

}  // namespace apes::io
