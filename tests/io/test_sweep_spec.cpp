// Sweep specs below the command: io::expand() knows environments only from the catalog it is
// given, so a group without "env" takes the catalog's first one, and a spec written back (as the
// sweep does into its output folder) reads again and plans the same runs.
#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "apes/io/json_file.hpp"
#include "apes/io/sweep_spec.hpp"

using Catch::Matchers::Contains;

namespace {

apes::io::SweepSpec parse(const std::string& text) {
  apes::io::SweepSpec spec;
  apes::io::from_json(apes::io::parse_json(text, "spec.json"), spec, "spec.json");
  return spec;
}

const char* kNoEnv = R"({"name": "t", "seeds": [0], "groups": [
  {"tasks": ["reach-2"], "methods": ["m", "flat"]}]})";

apes::io::SweepCatalog catalog(const std::string& first) {
  return apes::io::SweepCatalog{{{first, {"reach-2"}}, {"other", {"reach-2"}}},
                                {{"m", true, false}, {"flat", false, true}}};
}

std::vector<std::string> ids(const std::vector<apes::io::PlannedRun>& plan) {
  std::vector<std::string> v;
  for (const auto& r : plan) v.push_back(r.id + " " + r.env);
  return v;
}

}  // namespace

TEST_CASE("sweep spec: a group without env takes the catalog's first environment") {
  const auto spec = parse(kNoEnv);
  CHECK(spec.groups.at(0).env.empty());
  const std::vector<std::string> want{"bc/my-env/seed-0 my-env", "my-env/reach-2/m/seed-0 my-env",
                                      "my-env/reach-2/flat/seed-0 my-env"};
  CHECK(ids(apes::io::expand(spec, catalog("my-env"), "spec.json")) == want);
  // Another catalog, another default: nothing in io names an environment.
  const auto plan = apes::io::expand(spec, catalog("maze"), "spec.json");
  CHECK(plan.at(0).id == "bc/maze/seed-0");
}

TEST_CASE("sweep spec: written back and read again, it plans the same runs") {
  const auto spec = parse(kNoEnv);
  const std::string text = apes::io::json_text(apes::io::to_json(spec), 2, "copy.json");
  const auto back = parse(text);
  CHECK(ids(apes::io::expand(back, catalog("my-env"), "copy.json")) ==
        ids(apes::io::expand(spec, catalog("my-env"), "spec.json")));
}

TEST_CASE("sweep spec: an unknown environment is named with the valid ones") {
  const auto spec = parse(R"({"name": "t", "seeds": [0], "groups": [
    {"env": "mars", "tasks": ["reach-2"], "methods": ["m"]}]})");
  CHECK_THROWS_WITH(apes::io::expand(spec, catalog("my-env"), "spec.json"),
                    Contains("groups[0].env: unknown environment 'mars'") &&
                        Contains("valid environments: my-env, other"));
}
