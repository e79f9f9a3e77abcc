#include <sys/stat.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "apes/io/checkpoint.hpp"
#include "apes/nn/mlp.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using apes::io::Checkpoint;
using apes::io::CheckpointKind;
using apes::io::CheckpointWriter;
using apes::io::RunDirectory;
using Catch::Matchers::Contains;

namespace {
using apes::test::file_bytes;
using apes::test::write_text;

const CheckpointKind kStage1{"apes.stage1", 1, "corridor-maze"};

apes::nn::Mlp<float> make_mlp(std::uint64_t seed) {
  apes::Rng rng(seed);
  return apes::nn::Mlp<float>({.in = 3, .hidden = {5, 4}, .out = 2}, rng, "prior");
}

bool same_weights(const apes::nn::Mlp<float>& a, const apes::nn::Mlp<float>& b) {
  const auto pa = a.parameters(), pb = b.parameters();
  if (pa.size() != pb.size()) return false;
  for (std::size_t i = 0; i < pa.size(); ++i)
    if (pa[i]->value.size() != pb[i]->value.size() ||
        std::memcmp(pa[i]->value.data(), pb[i]->value.data(),
                    sizeof(float) * static_cast<std::size_t>(pa[i]->value.size())) != 0)
      return false;
  return true;
}

std::string open_error(const fs::path& dir, const CheckpointKind& kind = kStage1) {
  try {
    Checkpoint::open(dir, kind);
  } catch (const apes::Error& e) {
    return e.what();
  }
  return "";
}

std::vector<std::string> listing(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

// A run directory with one committed checkpoint (generation 1) of `mlp`.
RunDirectory committed(const fs::path& dir, const apes::nn::Mlp<float>& mlp, std::int64_t step) {
  auto run = RunDirectory::create(dir);
  CheckpointWriter w(run, kStage1);
  w.add_parameters("prior", mlp.parameters(), {{"hidden", 5}});
  w.add_json("state", {{"step", step}, {"episodes", {1, 2, 3}}});
  w.add_bytes("rng", std::vector<std::uint8_t>{1, 2, 3, 255});
  w.commit({{"step", step}});
  return run;
}

struct Tiny {
  std::int32_t batch = 4;
  static auto fields() {
    return std::tuple{apes::io::field("batch", &Tiny::batch, "batch", apes::io::positive{})};
  }
};

}  // namespace

TEST_CASE("a run directory is created with its checkpoint folder and no probe left behind") {
  apes::test::TempDir tmp;
  const auto dir = tmp.path / "runs" / "a" / "s1";
  const auto run = RunDirectory::create(dir);
  CHECK(fs::is_directory(dir));
  CHECK(fs::is_directory(dir / "checkpoint"));
  CHECK(run.checkpoint_path() == dir / "checkpoint");
  CHECK(listing(dir) == std::vector<std::string>{"checkpoint"});
  CHECK(listing(dir / "checkpoint").empty());
  CHECK_FALSE(run.has_checkpoint());
  // Creating it again is fine and keeps what is there.
  write_text(dir / "notes.txt", "n");
  RunDirectory::create(dir);
  CHECK(file_bytes(dir / "notes.txt") == "n");
  CHECK(RunDirectory::open(dir).path() == dir);
}

TEST_CASE("a run directory that cannot be created or written is a clear error naming it") {
  apes::test::TempDir tmp;
  write_text(tmp.path / "file", "x");
  const auto under_file = tmp.path / "file" / "run";
  try {
    RunDirectory::create(under_file);
    FAIL("no error");
  } catch (const apes::Error& e) {
    CHECK_THAT(std::string(e.what()), Contains("cannot create the run directory"));
    CHECK_THAT(std::string(e.what()), Contains(under_file.string()));
    CHECK_THAT(std::string(e.what()), Contains("Not a directory"));
  }
  try {
    RunDirectory::create(tmp.path / "file");
    FAIL("no error");
  } catch (const apes::Error& e) {
    CHECK_THAT(std::string(e.what()), Contains((tmp.path / "file").string()));
  }
  CHECK_THROWS_WITH(RunDirectory::open(tmp.path / "absent"), Contains("no such run directory"));
  if (::geteuid() != 0) {  // root ignores permission bits
    const auto ro = tmp.path / "ro";
    fs::create_directory(ro);
    ::chmod(ro.c_str(), 0500);
    CHECK_THROWS_WITH(RunDirectory::create(ro / "run"), Contains((ro / "run").string()));
    fs::create_directory(tmp.path / "ro2");
    fs::create_directory(tmp.path / "ro2" / "checkpoint");
    ::chmod((tmp.path / "ro2").c_str(), 0500);
    CHECK_THROWS_WITH(RunDirectory::create(tmp.path / "ro2"), Contains("not writable"));
    ::chmod((tmp.path / "ro2").c_str(), 0700);
    ::chmod(ro.c_str(), 0700);
  }
}

TEST_CASE("the run's config is saved to config.json and loads back") {
  apes::test::TempDir tmp;
  const auto run = RunDirectory::create(tmp.path / "r");
  Tiny cfg;
  cfg.batch = 9;
  run.save_config(cfg);
  Tiny back;
  apes::io::load_config(run.file("config.json"), back);
  CHECK(back.batch == 9);
  run.write_json("result.json", {{"return", 3.5}});
  CHECK(apes::io::read_json(run.file("result.json")).at("return") == 3.5);
}

TEST_CASE("a checkpoint round-trips parameters bit for bit, json, bytes and info") {
  apes::test::TempDir tmp;
  const auto mlp = make_mlp(1);
  const auto run = committed(tmp.path / "r", mlp, 1200);
  CHECK(run.has_checkpoint());
  CHECK(listing(run.checkpoint_path()) == std::vector<std::string>{"manifest.json",
                                                                   "prior.g1.params", "rng.g1.bin",
                                                                   "state.g1.json"});

  auto other = make_mlp(2);
  REQUIRE_FALSE(same_weights(other, mlp));
  const auto ck = Checkpoint::open(tmp.path / "r", kStage1);
  CHECK(ck.generation() == 1);
  CHECK(ck.kind().env == "corridor-maze");
  CHECK(ck.apes_version() == APES_VERSION_STRING);
  CHECK(ck.info().at("step") == 1200);
  CHECK(ck.names() == std::vector<std::string>{"prior", "rng", "state"});
  CHECK(ck.load_parameters("prior", other.parameters()).at("hidden") == 5);
  CHECK(same_weights(other, mlp));
  CHECK(ck.read_json("state").at("episodes") == nlohmann::json::array({1, 2, 3}));
  CHECK(ck.read_bytes("rng") == std::vector<std::uint8_t>{1, 2, 3, 255});
  // The checkpoint folder itself opens too, and an empty env accepts any env.
  CHECK(Checkpoint::open(run.checkpoint_path(), {"apes.stage1", 1, ""}).generation() == 1);

  const auto m = apes::io::read_json(run.checkpoint_path() / "manifest.json");
  CHECK(m.at("format") == "apes.stage1");
  CHECK(m.at("format_version") == 1);
  CHECK(m.at("env") == "corridor-maze");
  CHECK(m.at("files").at("prior").at("file") == "prior.g1.params");
  CHECK(m.at("files").at("prior").at("kind") == "parameters");
}

TEST_CASE("a new checkpoint replaces the old one and removes its files only after commit") {
  apes::test::TempDir tmp;
  const auto first = make_mlp(1), second = make_mlp(2);
  const auto run = committed(tmp.path / "r", first, 100);
  {
    CheckpointWriter w(run, kStage1);
    CHECK(w.generation() == 2);
    w.add_parameters("prior", second.parameters());
    // Before commit the previous checkpoint is still the valid one.
    auto probe = make_mlp(3);
    const auto ck = Checkpoint::open(run.path(), kStage1);
    CHECK(ck.generation() == 1);
    ck.load_parameters("prior", probe.parameters());
    CHECK(same_weights(probe, first));
    w.commit({{"step", 200}});
  }
  CHECK(listing(run.checkpoint_path()) ==
        std::vector<std::string>{"manifest.json", "prior.g2.params"});
  auto probe = make_mlp(3);
  const auto ck = Checkpoint::open(run.path(), kStage1);
  CHECK(ck.generation() == 2);
  CHECK(ck.info().at("step") == 200);
  CHECK_FALSE(ck.has("state"));
  ck.load_parameters("prior", probe.parameters());
  CHECK(same_weights(probe, second));
}

TEST_CASE("an interrupted checkpoint leaves the previous one valid and its orphans are removed") {
  apes::test::TempDir tmp;
  const auto first = make_mlp(1), second = make_mlp(2);
  const auto run = committed(tmp.path / "r", first, 100);
  {
    CheckpointWriter w(run, kStage1);
    w.add_parameters("prior", second.parameters());
    // Destroyed without commit: as if killed here.
  }
  write_text(run.checkpoint_path() / ".state.g2.json.tmp-123-456", "{\"st");  // a torn write
  {
    auto probe = make_mlp(3);
    const auto ck = Checkpoint::open(run.path(), kStage1);
    CHECK(ck.generation() == 1);
    CHECK(ck.info().at("step") == 100);
    ck.load_parameters("prior", probe.parameters());
    CHECK(same_weights(probe, first));
  }
  CheckpointWriter w(run, kStage1);
  CHECK(w.generation() == 3);  // never reuses the orphan's generation
  w.add_json("state", {{"step", 300}});
  w.commit();
  CHECK(listing(run.checkpoint_path()) ==
        std::vector<std::string>{"manifest.json", "state.g3.json"});
}

TEST_CASE("opening a folder without a manifest says there is no finished checkpoint") {
  apes::test::TempDir tmp;
  const auto run = RunDirectory::create(tmp.path / "r");
  CheckpointWriter w(run, kStage1);
  w.add_json("state", {{"step", 1}});  // files, but no commit
  const auto msg = open_error(run.path());
  CHECK_THAT(msg, Contains("no finished checkpoint"));
  CHECK_THAT(msg, Contains((run.checkpoint_path() / "manifest.json").string()));
  CHECK_THAT(open_error(tmp.path / "absent"), Contains("no such folder"));
  write_text(tmp.path / "plain", "x");
  CHECK_THAT(open_error(tmp.path / "plain"), Contains("not a folder"));
}

TEST_CASE("a truncated or malformed manifest is a clear error naming the manifest") {
  apes::test::TempDir tmp;
  const auto run = committed(tmp.path / "r", make_mlp(1), 1);
  const auto mpath = run.checkpoint_path() / "manifest.json";
  const std::string text = file_bytes(mpath);
  write_text(mpath, text.substr(0, text.size() / 2));
  auto msg = open_error(run.path());
  CHECK_THAT(msg, Contains("the checkpoint manifest is unreadable: truncated JSON"));
  CHECK_THAT(msg, Contains(mpath.string()));
  write_text(mpath, "");
  CHECK_THAT(open_error(run.path()), Contains("the file is empty"));
  write_text(mpath, "[1, 2]");
  CHECK_THAT(open_error(run.path()), Contains("must be an object"));
  write_text(mpath, R"({"manifest": "something-else", "manifest_version": 1})");
  CHECK_THAT(open_error(run.path()), Contains("not a checkpoint manifest"));
  auto m = nlohmann::json::parse(text);
  m.erase("env");
  apes::io::write_json(mpath, m);
  msg = open_error(run.path());
  CHECK_THAT(msg, Contains("checkpoint manifest has no \"env\" field"));
  CHECK_THAT(msg, Contains(mpath.string()));
  m = nlohmann::json::parse(text);
  m["generation"] = "two";
  apes::io::write_json(mpath, m);
  CHECK_THAT(open_error(run.path()), Contains("\"generation\" must be an integer, found a string"));
}

TEST_CASE("a checkpoint of another format, version or env is refused with both names") {
  apes::test::TempDir tmp;
  const auto run = committed(tmp.path / "r", make_mlp(1), 1);
  auto msg = open_error(run.path(), {"apes.stage1", 2, "corridor-maze"});
  CHECK_THAT(msg,
             Contains("checkpoint format \"apes.stage1\" version 1 is not supported (this build "
                      "reads version 2)"));
  CHECK_THAT(msg, Contains("manifest.json"));
  msg = open_error(run.path(), {"apes.stage2", 1, "corridor-maze"});
  CHECK_THAT(msg, Contains("the checkpoint holds \"apes.stage1\", expected \"apes.stage2\""));
  msg = open_error(run.path(), {"apes.stage1", 1, "stack"});
  CHECK_THAT(msg, Contains("the checkpoint was written for env \"corridor-maze\", expected env "
                           "\"stack\""));
  CHECK_THAT(msg, Contains(run.checkpoint_path().string()));
  const auto mpath = run.checkpoint_path() / "manifest.json";
  auto m = apes::io::read_json(mpath);
  m["manifest_version"] = 7;
  apes::io::write_json(mpath, m);
  CHECK_THAT(open_error(run.path()), Contains("checkpoint manifest version 7 is not supported"));
}

TEST_CASE("a listed file that is missing, truncated or corrupt is an error naming that file") {
  apes::test::TempDir tmp;
  const auto mlp = make_mlp(1);
  const auto run = committed(tmp.path / "r", mlp, 1);
  const auto params = run.checkpoint_path() / "prior.g1.params";
  const auto state = run.checkpoint_path() / "state.g1.json";
  const std::string bytes = file_bytes(params);

  fs::remove(params);
  auto msg = open_error(run.path());
  CHECK_THAT(msg, Contains("a file the checkpoint manifest lists is missing"));
  CHECK_THAT(msg, Contains(params.string()));

  write_text(params, bytes.substr(0, bytes.size() - 10));
  msg = open_error(run.path());
  CHECK_THAT(msg, Contains("bytes, the checkpoint manifest says"));
  CHECK_THAT(msg, Contains(params.string()));

  std::string flipped = bytes;
  flipped[flipped.size() / 2] = static_cast<char>(flipped[flipped.size() / 2] ^ 0x40);
  write_text(params, flipped);
  const auto ck = Checkpoint::open(run.path(), kStage1);  // sizes match: opens
  auto probe = make_mlp(2);
  const auto before = make_mlp(2);
  CHECK_THROWS_WITH(ck.load_parameters("prior", probe.parameters()),
                    Contains("checksum does not match") && Contains(params.string()));
  CHECK(same_weights(probe, before));  // nothing loaded

  const std::string s = file_bytes(state);
  std::string s2 = s;
  s2[2] = s2[2] == 'x' ? 'y' : 'x';
  write_text(state, s2);
  CHECK_THROWS_WITH(ck.read_json("state"), Contains("checksum") && Contains(state.string()));
}

TEST_CASE("checkpoint entries are checked: names, duplicates, kinds and absent entries") {
  apes::test::TempDir tmp;
  const auto mlp = make_mlp(1);
  const auto run = committed(tmp.path / "r", mlp, 1);
  CheckpointWriter w(run, kStage1);
  CHECK_THROWS_WITH(w.add_json("../evil", {}), Contains("invalid checkpoint entry name"));
  CHECK_THROWS_WITH(w.add_json("", {}), Contains("invalid checkpoint entry name"));
  w.add_json("a", {});
  CHECK_THROWS_WITH(w.add_json("a", {}), Contains("already holds an entry \"a\""));
  w.commit();
  CHECK_THROWS_WITH(w.commit(), Contains("already committed"));
  CHECK_THROWS_WITH(w.add_json("b", {}), Contains("already committed"));

  const auto ck = Checkpoint::open(run.path(), kStage1);
  CHECK_THROWS_WITH(ck.read_json("nope"), Contains("holds no \"nope\" (it holds: a)"));
  auto probe = make_mlp(2);
  CHECK_THROWS_WITH(ck.load_parameters("a", probe.parameters()),
                    Contains("is json, not parameters"));
  CHECK_THROWS_AS(CheckpointWriter(tmp.path / "missing", kStage1), apes::Error);
  CHECK_THROWS_AS(CheckpointWriter(run, CheckpointKind{}), apes::Error);
}

TEST_CASE("parameters of another shape are refused by nn's loader with the file named") {
  apes::test::TempDir tmp;
  const auto run = committed(tmp.path / "r", make_mlp(1), 1);
  apes::Rng rng(5);
  apes::nn::Mlp<float> wide({.in = 3, .hidden = {6, 4}, .out = 2}, rng, "prior");
  const auto ck = Checkpoint::open(run.path(), kStage1);
  CHECK_THROWS_WITH(ck.load_parameters("prior", wide.parameters()),
                    Contains("shape") && Contains("prior.g1.params"));
}
