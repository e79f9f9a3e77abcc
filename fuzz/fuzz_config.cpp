// libFuzzer target: JSON text -> config struct, through the strict loaders of io/config.hpp with
// the stage-1 and stage-2 bindings (io/stage1_config.hpp, io/stage2_config.hpp).
//
// The first byte picks what the rest is:
//   0 mod 4  a stage-1 config file (parse_json + from_json onto the smoke preset)
//   1 mod 4  a stage-2 config file (onto the smoke preset of sparse-2)
//   2 mod 4  a stage-1 command-line override "key=value" (set_override)
//   3 mod 4  a stage-2 command-line override
// Every input must end in a valid config or an apes::Error; any other exception escapes and
// libFuzzer reports it as a crash. A config that loads must pass validate(), and must survive a
// round trip (to_json, then from_json onto the paper preset) unchanged.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "apes/io/config.hpp"
#include "apes/io/json_file.hpp"
#include "apes/algo/stage1_config.hpp"
#include "apes/algo/stage2_config.hpp"
#include "apes/paper/presets.hpp"

namespace {

template <class C>
void round_trip(const C& cfg, const C& start) {
  if (auto problem = cfg.validate()) std::abort();  // a loaded config is always valid
  const nlohmann::json j = apes::io::to_json(cfg);
  C back = start;
  apes::io::from_json(j, back, "round trip");  // must not throw: what was written reads back
  if (apes::io::to_json(back) != j) std::abort();
}

template <class C>
void load(std::string_view text, const C& start, bool override) {
  C cfg = start;
  const nlohmann::json before = apes::io::to_json(cfg);
  try {
    if (override)
      apes::io::set_override(cfg, text, "fuzz");
    else
      apes::io::from_json(apes::io::parse_json(text, "fuzz.json"), cfg, "fuzz.json");
  } catch (const apes::Error& e) {
    if (e.problem().empty() || e.place().empty()) std::abort();  // a message and a place, always
    if (apes::io::to_json(cfg) != before) std::abort();          // all or nothing
    return;
  }
  round_trip(cfg, start);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  static const apes::Stage1Config s1{apes::stage1_preset("smoke")};
  static const apes::Stage2Config s2{apes::paper::stage2_preset("smoke", "sparse-2")};
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  switch (data[0] % 4) {
    case 0:
      load(text, s1, false);
      break;
    case 1:
      load(text, s2, false);
      break;
    case 2:
      load(text, s1, true);
      break;
    default:
      load(text, s2, true);
      break;
  }
  return 0;
}
