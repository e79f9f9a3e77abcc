#include <catch2/catch.hpp>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "apes/io/config.hpp"
#include "apes/nn/mlp.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using apes::Error;
using Catch::Matchers::Contains;

namespace demo {

enum class Prior { none, state, history };
constexpr auto enum_names(Prior) {
  return apes::io::enum_table<Prior>(
      {{Prior::none, "none"}, {Prior::state, "state"}, {Prior::history, "history"}});
}

struct Layer {
  std::int32_t width = 64;
  bool bias = true;
  static auto fields() {
    using namespace apes::io;
    return std::tuple{field("width", &Layer::width, "units", positive{}),
                      field("bias", &Layer::bias, "with a bias")};
  }
};

struct Stage1 {
  std::int32_t batch = 32;
  std::uint32_t episodes = 4000;
  std::uint8_t latents = 10;
  std::int64_t big = 1;
  double lr = 3e-4;
  float lambda = 0.95f;
  Prior prior = Prior::history;
  std::string optimiser = "adam";
  std::vector<std::int32_t> hidden{256, 256};
  std::vector<Prior> priors{Prior::state, Prior::history};
  std::vector<std::string> tags{};
  std::vector<Layer> layers{};
  std::int32_t history = 10;
  std::int32_t episode_length = 24;
  std::int32_t even = 2;
  static auto fields() {
    using namespace apes::io;
    return std::tuple{
        field("batch", &Stage1::batch, "whole episodes per update", positive{}),
        field("episodes", &Stage1::episodes, "DAgger episodes"),
        field("latents", &Stage1::latents, "latent size", positive{}),
        field("big", &Stage1::big, "a 64-bit count"),
        field("lr", &Stage1::lr, "Adam learning rate", in_range(0.0, 1.0)),
        field("lambda", &Stage1::lambda, "Retrace lambda", in_range(0.0, 1.0)),
        field("prior", &Stage1::prior, "which prior"),
        field("optimiser", &Stage1::optimiser, "optimiser", one_of{"adam", "sgd"}),
        field("hidden", &Stage1::hidden, "hidden widths", non_empty{}, positive{}),
        field("priors", &Stage1::priors, "priors trained together"),
        field("tags", &Stage1::tags, "free tags"),
        field("layers", &Stage1::layers, "layer list"),
        field("history", &Stage1::history, "history length", non_negative{}),
        field("episode_length", &Stage1::episode_length, "steps per episode", positive{}),
        field("even", &Stage1::even, "an even number",
              satisfies([](std::int32_t v) { return v % 2 == 0; }, "even"))};
  }
  std::optional<std::string> validate() const {
    if (history > episode_length)
      return "history (" + std::to_string(history) + ") is deeper than an episode (" +
             std::to_string(episode_length) + ")";
    return std::nullopt;
  }
};

struct Config {
  std::string method = "apes-h20";
  std::uint64_t seed = 1;
  bool verbose = false;
  Stage1 stage1{};
  static auto fields() {
    using namespace apes::io;
    return std::tuple{field("method", &Config::method, "method name"),
                      field("seed", &Config::seed, "random seed"),
                      field("verbose", &Config::verbose, "chatty output"),
                      field("stage1", &Config::stage1, "stage 1 settings")};
  }
};

}  // namespace demo

using demo::Config;
using demo::Prior;

namespace {
using apes::test::write_text;

// Runs from_json and returns the error message (or "" if it did not throw).
std::string error_of(const nlohmann::json& j, Config& cfg, std::string_view where = "test.json") {
  try {
    apes::io::from_json(j, cfg, where);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

std::string override_error(Config& cfg, std::string_view text) {
  try {
    apes::io::set_override(cfg, text);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("to_json writes every key, nested structs as objects and enums by name") {
  Config cfg;
  cfg.stage1.layers = {demo::Layer{128, false}};
  const auto j = apes::io::to_json(cfg);
  CHECK(j.at("method") == "apes-h20");
  CHECK(j.at("seed") == 1);
  CHECK(j.at("verbose") == false);
  const auto& s = j.at("stage1");
  CHECK(s.size() == std::tuple_size_v<decltype(demo::Stage1::fields())>);
  CHECK(s.at("prior") == "history");
  CHECK(s.at("priors") == nlohmann::json::array({"state", "history"}));
  CHECK(s.at("hidden") == nlohmann::json::array({256, 256}));
  CHECK(s.at("layers")[0].at("width") == 128);
  CHECK(s.at("layers")[0].at("bias") == false);
  // A float is written in its shortest form, not widened to double's digits.
  CHECK(s.at("lambda").dump() == "0.95");
}

TEST_CASE("a config round-trips through JSON unchanged") {
  Config a;
  a.method = "rec-sac";
  a.seed = 18446744073709551615ull;
  a.verbose = true;
  a.stage1.batch = 7;
  a.stage1.lr = 1.25e-3;
  a.stage1.lambda = 0.3f;
  a.stage1.prior = Prior::state;
  a.stage1.hidden = {1, 2, 3};
  a.stage1.priors = {Prior::none};
  a.stage1.tags = {"x", "y"};
  a.stage1.layers = {demo::Layer{5, false}, demo::Layer{6, true}};
  a.stage1.big = -9000000000000000000ll;
  Config b;
  apes::io::from_json(apes::io::to_json(a), b);
  CHECK(apes::io::to_json(b) == apes::io::to_json(a));
  CHECK(b.seed == a.seed);
  CHECK(b.stage1.lambda == a.stage1.lambda);
  CHECK(b.stage1.lr == a.stage1.lr);
  CHECK(b.stage1.big == a.stage1.big);
  CHECK(b.stage1.layers.size() == 2);
  CHECK(b.stage1.layers[1].width == 6);
}

TEST_CASE("from_json overlays only the given keys onto the preset") {
  Config cfg;
  cfg.stage1.batch = 64;  // the "preset"
  cfg.stage1.hidden = {32};
  apes::io::from_json(nlohmann::json::parse(R"({"seed": 5, "stage1": {"lr": 0.01}})"), cfg);
  CHECK(cfg.seed == 5);
  CHECK(cfg.stage1.lr == 0.01);
  CHECK(cfg.stage1.batch == 64);
  CHECK(cfg.stage1.hidden == std::vector<std::int32_t>{32});
  CHECK(cfg.method == "apes-h20");
  // A given array replaces the whole vector.
  apes::io::from_json(nlohmann::json::parse(R"({"stage1": {"hidden": [8, 9, 10]}})"), cfg);
  CHECK(cfg.stage1.hidden == std::vector<std::int32_t>{8, 9, 10});
  // Elements of an array of structs start from their defaults.
  apes::io::from_json(nlohmann::json::parse(R"({"stage1": {"layers": [{"width": 3}]}})"), cfg);
  REQUIRE(cfg.stage1.layers.size() == 1);
  CHECK(cfg.stage1.layers[0].width == 3);
  CHECK(cfg.stage1.layers[0].bias == true);
}

TEST_CASE("an unknown key names its dotted path, the file and the closest valid key") {
  Config cfg;
  const auto msg = error_of(nlohmann::json::parse(R"({"stage1": {"bacth": 8}})"), cfg);
  CHECK_THAT(msg, Contains("unknown key \"stage1.bacth\""));
  CHECK_THAT(msg, Contains("did you mean \"stage1.batch\"?"));
  CHECK_THAT(msg, Contains("test.json"));
  const auto top = error_of(nlohmann::json::parse(R"({"sed": 8})"), cfg);
  CHECK_THAT(top, Contains("unknown key \"sed\""));
  CHECK_THAT(top, Contains("did you mean \"seed\"?"));
  const auto deep = error_of(
      nlohmann::json::parse(R"({"stage1": {"layers": [{"width": 1}, {"widht": 2}]}})"), cfg);
  CHECK_THAT(deep, Contains("unknown key \"stage1.layers[1].widht\""));
  CHECK_THAT(deep, Contains("did you mean \"stage1.layers[1].width\"?"));
}

TEST_CASE("a failed overlay leaves the config unchanged") {
  Config cfg;
  cfg.stage1.batch = 11;
  const auto before = apes::io::to_json(cfg);
  // "seed" would be valid, but the later unknown key makes the whole overlay fail.
  CHECK_FALSE(
      error_of(nlohmann::json::parse(R"({"seed": 99, "stage1": {"batch": 3, "zzz": 1}})"), cfg)
          .empty());
  CHECK(apes::io::to_json(cfg) == before);
}

TEST_CASE("a wrong type names the key, the expected type and what was found") {
  Config cfg;
  auto msg = error_of(nlohmann::json::parse(R"({"stage1": {"batch": "32"}})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1.batch\" must be an integer (int32), found a string \"32\""));
  CHECK_THAT(msg, Contains("test.json"));
  msg = error_of(nlohmann::json::parse(R"({"verbose": 1})"), cfg);
  CHECK_THAT(msg, Contains("\"verbose\" must be a boolean, found an integer 1"));
  msg = error_of(nlohmann::json::parse(R"({"method": 3})"), cfg);
  CHECK_THAT(msg, Contains("\"method\" must be a string, found an integer 3"));
  msg = error_of(nlohmann::json::parse(R"({"stage1": {"lr": true}})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1.lr\" must be a number, found a boolean true"));
  msg = error_of(nlohmann::json::parse(R"({"stage1": 5})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1\" must be an object, found an integer 5"));
  msg = error_of(nlohmann::json::parse(R"({"stage1": {"hidden": 5}})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1.hidden\" must be an array of integers (int32)"));
  msg = error_of(nlohmann::json::parse(R"({"stage1": {"hidden": [1, null]}})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1.hidden[1]\" must be an integer (int32), found null"));
  msg = error_of(nlohmann::json::parse(R"([1, 2])"), cfg);
  CHECK_THAT(msg, Contains("must be an object, found an array"));
}

TEST_CASE("integers reject fractions and values outside the type's range") {
  Config cfg;
  auto msg = error_of(nlohmann::json::parse(R"({"stage1": {"batch": 1.5}})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1.batch\" must be an integer (int32), found a number 1.5"));
  msg = error_of(nlohmann::json::parse(R"({"stage1": {"episodes": -1}})"), cfg);
  CHECK_THAT(
      msg,
      Contains("\"stage1.episodes\" is -1, but must be an integer from 0 to 4294967295 (uint32)"));
  msg = error_of(nlohmann::json::parse(R"({"stage1": {"latents": 256}})"), cfg);
  CHECK_THAT(msg,
             Contains("\"stage1.latents\" is 256, but must be an integer from 0 to 255 (uint8)"));
  msg = error_of(nlohmann::json::parse(R"({"stage1": {"batch": 3000000000}})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1.batch\" is 3000000000"));
  msg = error_of(nlohmann::json::parse(R"({"stage1": {"big": 9223372036854775808}})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1.big\" is 9223372036854775808"));
  msg = error_of(nlohmann::json::parse(R"({"seed": -3})"), cfg);
  CHECK_THAT(msg, Contains("\"seed\" is -3, but must be an integer from 0"));
  msg = error_of(nlohmann::json::parse(R"({"stage1": {"episodes": 1e20}})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1.episodes\" is 1e+20"));
  // An integral float is an integer.
  apes::io::from_json(nlohmann::json::parse(R"({"stage1": {"episodes": 1e6, "big": -2.0}})"), cfg);
  CHECK(cfg.stage1.episodes == 1000000u);
  CHECK(cfg.stage1.big == -2);
  apes::io::from_json(nlohmann::json::parse(R"({"seed": 18446744073709551615})"), cfg);
  CHECK(cfg.seed == 18446744073709551615ull);
}

TEST_CASE("floating-point keys accept integers and reject values beyond float") {
  Config cfg;
  apes::io::from_json(nlohmann::json::parse(R"({"stage1": {"lr": 0, "lambda": 1}})"), cfg);
  CHECK(cfg.stage1.lr == 0.0);
  CHECK(cfg.stage1.lambda == 1.0f);
  demo::Stage1 s;
  nlohmann::json j = {{"lambda", 1e39}};
  std::string msg;
  try {
    apes::io::from_json(j, s, "f.json");
  } catch (const Error& e) {
    msg = e.what();
  }
  CHECK_THAT(msg, Contains("\"lambda\" is 1e+39, which is outside the range of float"));
}

TEST_CASE("a constraint violation names the key, the value and the allowed range") {
  Config cfg;
  auto msg = error_of(nlohmann::json::parse(R"({"stage1": {"batch": -4}})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1.batch\" is -4, but must be > 0"));
  CHECK_THAT(msg, Contains("test.json"));
  msg = error_of(nlohmann::json::parse(R"({"stage1": {"batch": 0}})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1.batch\" is 0, but must be > 0"));
  msg = error_of(nlohmann::json::parse(R"({"stage1": {"lambda": 1.5}})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1.lambda\" is 1.5, but must be in [0, 1]"));
  msg = error_of(nlohmann::json::parse(R"({"stage1": {"lr": -0.001}})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1.lr\" is -0.001, but must be in [0, 1]"));
  msg = error_of(nlohmann::json::parse(R"({"stage1": {"optimiser": "adamw"}})"), cfg);
  CHECK_THAT(msg,
             Contains("\"stage1.optimiser\" is \"adamw\", but must be one of \"adam\", \"sgd\""));
  msg = error_of(nlohmann::json::parse(R"({"stage1": {"hidden": []}})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1.hidden\" is [], but must be not empty"));
  msg = error_of(nlohmann::json::parse(R"({"stage1": {"hidden": [4, 0]}})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1.hidden[1]\" is 0, but must be > 0"));
  msg = error_of(nlohmann::json::parse(R"({"stage1": {"history": -1}})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1.history\" is -1, but must be >= 0"));
  msg = error_of(nlohmann::json::parse(R"({"stage1": {"even": 3}})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1.even\" is 3, but must be even"));
  msg = error_of(nlohmann::json::parse(R"({"stage1": {"layers": [{"width": -2}]}})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1.layers[0].width\" is -2, but must be > 0"));
  msg = error_of(nlohmann::json::parse(R"({"stage1": {"latents": 0}})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1.latents\" is 0, but must be > 0"));
}

TEST_CASE("a struct's validate hook reports cross-field problems with the struct's path") {
  Config cfg;
  const auto msg = error_of(nlohmann::json::parse(R"({"stage1": {"history": 30}})"), cfg);
  CHECK_THAT(msg, Contains("invalid \"stage1\": history (30) is deeper than an episode (24)"));
  CHECK_THAT(msg, Contains("test.json"));
  CHECK(cfg.stage1.history == 10);
  apes::io::from_json(nlohmann::json::parse(R"({"stage1": {"history": 30, "episode_length": 30}})"),
                      cfg);
  CHECK(cfg.stage1.history == 30);
}

TEST_CASE("enums are read by name and an unknown name suggests the closest") {
  Config cfg;
  apes::io::from_json(
      nlohmann::json::parse(R"({"stage1": {"prior": "none", "priors": ["state"]}})"), cfg);
  CHECK(cfg.stage1.prior == Prior::none);
  CHECK(cfg.stage1.priors == std::vector<Prior>{Prior::state});
  auto msg = error_of(nlohmann::json::parse(R"({"stage1": {"prior": "hsitory"}})"), cfg);
  CHECK_THAT(msg,
             Contains("\"stage1.prior\" is \"hsitory\", but must be one of \"none\", \"state\", "
                      "\"history\" (did you mean \"history\"?)"));
  msg = error_of(nlohmann::json::parse(R"({"stage1": {"priors": ["state", 2]}})"), cfg);
  CHECK_THAT(msg, Contains("\"stage1.priors[1]\" must be one of \"none\", \"state\", \"history\", "
                           "found an integer 2"));
  CHECK(apes::io::enum_name(Prior::state) == "state");
  CHECK_THROWS_AS(apes::io::enum_name(static_cast<Prior>(42)), Error);
}

TEST_CASE("load_config overlays a file and save_config writes one that loads back") {
  apes::test::TempDir dir;
  Config cfg;
  cfg.stage1.batch = 3;
  cfg.stage1.prior = Prior::none;
  const auto path = dir.path / "cfg.json";
  apes::io::save_config(path, cfg);
  Config back;
  apes::io::load_config(path, back);
  CHECK(back.stage1.batch == 3);
  CHECK(back.stage1.prior == Prior::none);
  CHECK(apes::io::to_json(back) == apes::io::to_json(cfg));

  write_text(dir.path / "partial.json", R"({"stage1": {"lr": 0.5}})");
  Config over;
  apes::io::load_config(dir.path / "partial.json", over);
  CHECK(over.stage1.lr == 0.5);
  CHECK(over.stage1.batch == 32);
}

TEST_CASE("load_config errors name the file: missing, empty, malformed, truncated, unknown key") {
  apes::test::TempDir dir;
  Config cfg;
  const auto message = [&](const fs::path& p) -> std::string {
    try {
      apes::io::load_config(p, cfg);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  const auto missing = dir.path / "missing.json";
  auto msg = message(missing);
  CHECK_THAT(msg, Contains("no such file"));
  CHECK_THAT(msg, Contains(missing.string()));

  write_text(dir.path / "empty.json", "");
  msg = message(dir.path / "empty.json");
  CHECK_THAT(msg, Contains("the file is empty"));
  CHECK_THAT(msg, Contains("empty.json"));

  write_text(dir.path / "bad.json", "{\n  \"seed\": 1,\n  \"stage1\": {\"batch\": 3,}\n}\n");
  msg = message(dir.path / "bad.json");
  CHECK_THAT(msg, Contains("malformed JSON at line 3, column"));
  CHECK_THAT(msg, Contains("bad.json"));

  write_text(dir.path / "cut.json", "{\n  \"seed\": 1,\n  \"stage1\": {\"bat");
  msg = message(dir.path / "cut.json");
  CHECK_THAT(msg, Contains("truncated JSON"));
  CHECK_THAT(msg, Contains("line 3"));
  CHECK_THAT(msg, Contains("cut.json"));

  write_text(dir.path / "typo.json", R"({"stage1": {"lamda": 0.5}})");
  msg = message(dir.path / "typo.json");
  CHECK_THAT(msg, Contains("unknown key \"stage1.lamda\"; did you mean \"stage1.lambda\"?"));
  CHECK_THAT(msg, Contains("typo.json"));

  write_text(dir.path / "dup.json", R"({"stage1": {"batch": 8, "batch": 16}})");
  msg = message(dir.path / "dup.json");
  CHECK_THAT(msg, Contains("duplicate key \"stage1.batch\""));
  CHECK_THAT(msg, Contains("dup.json"));

  msg = message(dir.path);
  CHECK_THAT(msg, Contains("is a folder"));
  CHECK(cfg.stage1.batch == 32);
}

TEST_CASE("set_override applies dotted keys with the same strictness as a file") {
  Config cfg;
  apes::io::set_override(cfg, "stage1.batch=8");
  CHECK(cfg.stage1.batch == 8);
  apes::io::set_override(cfg, "method=apes-h1");  // strings need no quotes
  CHECK(cfg.method == "apes-h1");
  apes::io::set_override(cfg, "method=\"x=y\"");  // but may have them
  CHECK(cfg.method == "x=y");
  apes::io::set_override(cfg, "method=123");  // a string key keeps digits as text
  CHECK(cfg.method == "123");
  apes::io::set_override(cfg, "stage1.prior=state");
  CHECK(cfg.stage1.prior == Prior::state);
  apes::io::set_override(cfg, "stage1.hidden=[16, 16, 16]");
  CHECK(cfg.stage1.hidden == std::vector<std::int32_t>{16, 16, 16});
  apes::io::set_override(cfg, "verbose=true");
  CHECK(cfg.verbose);
  apes::io::set_override(cfg, "stage1={\"lr\": 0.25}");
  CHECK(cfg.stage1.lr == 0.25);
  CHECK(cfg.stage1.batch == 8);

  auto msg = override_error(cfg, "stage1.bacth=32");
  CHECK_THAT(msg, Contains("unknown key \"stage1.bacth\"; did you mean \"stage1.batch\"?"));
  CHECK_THAT(msg, Contains("command line: stage1.bacth=32"));
  msg = override_error(cfg, "stage1.batch=abc");
  CHECK_THAT(msg, Contains("\"stage1.batch\" must be an integer (int32), found a string \"abc\""));
  msg = override_error(cfg, "stage1.batch=-1");
  CHECK_THAT(msg, Contains("\"stage1.batch\" is -1, but must be > 0"));
  msg = override_error(cfg, "stage1.batch=2.5");
  CHECK_THAT(msg, Contains("found a number 2.5"));
  msg = override_error(cfg, "stage1.batch");
  CHECK_THAT(msg, Contains("key=value"));
  msg = override_error(cfg, "stage1..batch=3");
  CHECK_THAT(msg, Contains("empty part"));
  msg = override_error(cfg, "stage1.prior=hist");
  CHECK_THAT(msg, Contains("\"stage1.prior\" is \"hist\""));
  msg = override_error(cfg, "seed.x=3");
  CHECK_THAT(msg, Contains("\"seed\" must be an integer (uint64), found an object"));
  CHECK(cfg.stage1.batch == 8);
}

TEST_CASE("apply_overrides is all or nothing") {
  Config cfg;
  const std::vector<std::string> good{"seed=4", "stage1.batch=2"};
  apes::io::apply_overrides(cfg, good);
  CHECK(cfg.seed == 4);
  CHECK(cfg.stage1.batch == 2);
  const std::vector<std::string> bad{"seed=5", "stage1.nope=2"};
  CHECK_THROWS_AS(apes::io::apply_overrides(cfg, bad), Error);
  CHECK(cfg.seed == 4);
}

TEST_CASE("describe lists every leaf key with its type, default, doc and constraints") {
  const auto rows = apes::io::describe(Config{});
  REQUIRE(rows.size() == 3 + std::tuple_size_v<decltype(demo::Stage1::fields())>);
  CHECK(rows[0].key == "method");
  CHECK(rows[3].key == "stage1.batch");
  CHECK(rows[3].type == "an integer (int32)");
  CHECK(rows[3].value == 32);
  CHECK(rows[3].doc == "whole episodes per update");
  CHECK(rows[3].constraints == std::vector<std::string>{"> 0"});
  const auto lr =
      std::find_if(rows.begin(), rows.end(), [](const auto& r) { return r.key == "stage1.lr"; });
  REQUIRE(lr != rows.end());
  CHECK(lr->constraints == std::vector<std::string>{"in [0, 1]"});
}

namespace bad_description {
struct Twice {
  int a = 0;
  int b = 0;
  static auto fields() {
    using namespace apes::io;
    return std::tuple{field("a", &Twice::a, ""), field("a", &Twice::b, "")};
  }
};
struct Dotted {
  int a = 0;
  static auto fields() { return std::tuple{apes::io::field("x.y", &Dotted::a, "")}; }
};
}  // namespace bad_description

TEST_CASE("a description that names a key twice or uses a dot is rejected") {
  bad_description::Twice t;
  CHECK_THROWS_WITH(apes::io::to_json(t), Contains("names key \"a\" twice"));
  bad_description::Dotted d;
  CHECK_THROWS_WITH(apes::io::from_json(nlohmann::json::object(), d), Contains("\"x.y\""));
}

// Types of another layer, described from outside (io/ may not edit nn/).
template <>
struct apes::io::enum_names_of<apes::nn::Activation> {
  static constexpr auto names() {
    using A = apes::nn::Activation;
    return apes::io::enum_table<A>({{A::None, "none"}, {A::Relu, "relu"}, {A::Tanh, "tanh"}});
  }
};
template <>
struct apes::io::config_fields<apes::nn::MlpConfig> {
  static auto fields() {
    using apes::nn::MlpConfig;
    using namespace apes::io;
    return std::tuple{field("in", &MlpConfig::in, "input size", non_negative{}),
                      field("hidden", &MlpConfig::hidden, "hidden widths", positive{}),
                      field("out", &MlpConfig::out, "output size", non_negative{}),
                      field("activation", &MlpConfig::activation, "hidden activation")};
  }
};

namespace {
struct Net {
  apes::nn::MlpConfig mlp{.in = 4, .hidden = {8}, .out = 2};
  static auto fields() { return std::tuple{apes::io::field("mlp", &Net::mlp, "the network")}; }
};
}  // namespace

TEST_CASE("structs and enums of other layers are described from outside through traits") {
  Net net;
  const auto j = apes::io::to_json(net);
  CHECK(j.at("mlp").at("activation") == "relu");
  CHECK(j.at("mlp").at("hidden") == nlohmann::json::array({8}));
  apes::io::set_override(net, "mlp.activation=tanh");
  CHECK(net.mlp.activation == apes::nn::Activation::Tanh);
  apes::io::set_override(net, "mlp.hidden=[16, 16]");
  CHECK(net.mlp.hidden == std::vector<apes::Index>{16, 16});
  CHECK_THROWS_WITH(apes::io::set_override(net, "mlp.activation=sigmoid"),
                    Contains("\"mlp.activation\" is \"sigmoid\", but must be one of \"none\", "
                             "\"relu\", \"tanh\""));
  CHECK_THROWS_WITH(apes::io::set_override(net, "mlp.ouput=3"),
                    Contains("did you mean \"mlp.out\"?"));
  CHECK(net.mlp.out == 2);
}
