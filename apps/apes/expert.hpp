// `apes expert`'s evaluation, shared by expert.cpp (CorridorMaze, Pendulum) and expert_stack.cpp
// (the Bullet Stack domain, compiled in its own translation unit so that no other part of the
// command includes Bullet).
#pragma once

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "apes/core.hpp"
#include "apes/env.hpp"
#include "command.hpp"
#include "environments.hpp"

namespace apes::cli {

struct ExpertOptions {
  std::string env = "corridor";
  std::string task;
  std::size_t episodes = 100;
  std::uint64_t seed = 0;
  bool json = false;
  std::string out;  // a directory for result.json (the --json object), or "" for none
  std::optional<double> noise;  // the Stack expert's action noise std (stack only)
};

/// An environment that names why an episode failed (stack::Stack: failure.hpp): failure_cause()
/// after an episode ("none" after a success) and the list of names, "none" first.
template <class E>
concept HasFailureCauses = requires(const E& e) {
  { e.failure_cause() } -> std::convertible_to<std::string_view>;
  E::failure_causes();
};

/// Runs o.episodes expert episodes from one Rng(o.seed) and prints the statistics (text, or one
/// JSON object with --json); with o.out, also writes that object to o.out/result.json.
template <Environment E>
int evaluate_expert(E& env, const ExpertOptions& o) {
  if constexpr (!ExpertEnvironment<E>) {
    throw UsageError("environment '" + o.env + "' has no scripted expert");
  } else {
    const std::string task = resolve_task<E>(o.task, o.env);
    Rng rng(o.seed);
    ReturnStats stats;
    nlohmann::json outcomes = nlohmann::json::object();  // episodes by outcome
    if constexpr (HasFailureCauses<E>) {
      for (const std::string_view name : E::failure_causes())
        outcomes[name == "none" ? std::string("success") : std::string(name)] = 0;
    }
    for (std::size_t i = 0; i < o.episodes; ++i) {
      select_task(env, task, rng);
      stats.add(rollout(env, expert_policy(env), rng));
      if constexpr (HasFailureCauses<E>) {
        const std::string_view cause = env.failure_cause();
        auto& n = outcomes[cause == "none" ? std::string("success") : std::string(cause)];
        n = n.template get<std::size_t>() + 1;
      }
    }
    nlohmann::json j;
    j["env"] = o.env;
    j["task"] = task;
    j["episodes"] = o.episodes;
    j["seed"] = o.seed;
    j["return_mean"] = stats.mean();
    j["return_std"] = stats.stddev();
    if constexpr (HasSuccess<E>) {
      j["success_rate"] = stats.success_rate();
    } else {
      j["success_rate"] = nullptr;
    }
    j["length_mean"] = stats.mean_length();
    if constexpr (HasFailureCauses<E>) {
      // Every episode once: "success", or the cause of its failure (the first adverse event).
      j["outcomes"] = outcomes;
      nlohmann::json rates = nlohmann::json::object();
      for (const auto& [name, n] : outcomes.items())
        rates[name] = static_cast<double>(n.template get<std::size_t>()) /
                      static_cast<double>(o.episodes);
      j["outcome_rates"] = rates;
    }
    if (o.noise) j["expert_noise"] = *o.noise;
    if (!o.out.empty()) {
      const std::filesystem::path dir(o.out);
      std::filesystem::create_directories(dir);
      std::ofstream f(dir / "result.json");
      f << j.dump(2) << "\n";
      if (!f) throw Error("could not write " + (dir / "result.json").string(), "apes expert");
    }
    if (o.json) {
      std::printf("%s\n", j.dump().c_str());
    } else {
      std::printf("expert on %s / %s: %zu episodes, seed %llu\n", o.env.c_str(), task.c_str(),
                  o.episodes, static_cast<unsigned long long>(o.seed));
      std::printf("  return        mean %.4f   std %.4f\n", stats.mean(), stats.stddev());
      if constexpr (HasSuccess<E>) {
        std::printf("  success rate  %.4f\n", stats.success_rate());
      } else {
        std::printf("  success rate  n/a (%s has no success test)\n", o.env.c_str());
      }
      std::printf("  length        mean %.2f steps\n", stats.mean_length());
      if constexpr (HasFailureCauses<E>) {
        std::printf("  outcomes     ");
        for (const auto& [name, n] : outcomes.items())
          std::printf(" %s %zu", name.c_str(), n.template get<std::size_t>());
        std::printf("\n");
      }
    }
    return 0;
  }
}

/// The Stack domain's expert (expert_stack.cpp; only in an apes built with APES_WITH_STACK).
int evaluate_stack_expert(const ExpertOptions& o);

}  // namespace apes::cli
