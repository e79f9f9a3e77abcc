// libFuzzer target: JSON text -> sweep spec -> planned runs, through io/sweep_spec.hpp (the
// strict loader of `apes sweep`).
//
// Every input must end in a plan or an apes::Error with a message and a place; any other
// exception escapes and libFuzzer reports it as a crash. A plan must hold each run once, name a
// stage-1 run before every stage-2 run that reuses it, and keep every folder inside the sweep
// folder (no absolute path, no "..").
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <string_view>

#include "apes/io/json_file.hpp"
#include "apes/io/sweep_spec.hpp"

namespace {

const apes::io::SweepCatalog& catalog() {
  static const apes::io::SweepCatalog c{
      {{"corridor", {"sparse-2", "semi-sparse-4"}}, {"stack", {"blocks-4"}}},
      {{"apes", true, false},
       {"apes-h1", true, false},
       {"apes-no-prior", true, false},
       {"hier-rec-sac", false, false},
       {"rec-sac", false, true},
       {"apes-h1-flat", true, true}}};
  return c;
}

void check_plan(const std::vector<apes::io::PlannedRun>& plan) {
  std::set<std::string> ids, stage1;
  for (const auto& r : plan) {
    if (!ids.insert(r.id).second) std::abort();  // a run twice
    if (r.id.empty() || r.id.front() == '/' || r.id.find("..") != std::string::npos) std::abort();
    if (r.stage == apes::io::PlannedRun::Stage::one) {
      stage1.insert(r.id);
    } else if (!r.from.empty() && !stage1.count(r.from)) {
      std::abort();  // reuses a stage-1 run the plan does not make first
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  apes::io::SweepSpec spec;
  try {
    apes::io::from_json(apes::io::parse_json(text, "fuzz.json"), spec, "fuzz.json");
    const nlohmann::json j = apes::io::to_json(spec);
    apes::io::SweepSpec back;
    apes::io::from_json(j, back, "round trip");  // what was read writes and reads back
    if (apes::io::to_json(back) != j) std::abort();
    check_plan(apes::io::expand(spec, catalog(), "fuzz.json"));
  } catch (const apes::Error& e) {
    if (e.problem().empty() || e.place().empty()) std::abort();  // a message and a place, always
  }
  return 0;
}
