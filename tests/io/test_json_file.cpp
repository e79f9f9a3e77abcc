#include <signal.h>
#include <sys/resource.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "apes/io/json_file.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using Catch::Matchers::Contains;

namespace {
using apes::test::file_bytes;
using apes::test::write_text;

std::string read_error(const fs::path& p) {
  try {
    apes::io::read_json(p);
  } catch (const apes::Error& e) {
    return e.what();
  }
  return "";
}

std::size_t entries(const fs::path& dir) {
  return static_cast<std::size_t>(
      std::distance(fs::directory_iterator(dir), fs::directory_iterator{}));
}

}  // namespace

TEST_CASE("write_json then read_json round-trips and ends the file with a newline") {
  apes::test::TempDir dir;
  const nlohmann::json j = {{"a", 1}, {"b", {1.5, "x", nullptr}}, {"c", {{"d", true}}}};
  const auto path = dir.path / "r.json";
  apes::io::write_json(path, j);
  CHECK(apes::io::read_json(path) == j);
  const std::string text = file_bytes(path);
  CHECK(text.back() == '\n');
  CHECK(text == j.dump(2) + "\n");
  apes::io::write_json(path, j, -1);
  CHECK(file_bytes(path) == j.dump() + "\n");
  CHECK(entries(dir.path) == 1);  // no temporary file left behind
}

TEST_CASE("write_json replaces an existing file") {
  apes::test::TempDir dir;
  const auto path = dir.path / "r.json";
  apes::io::write_json(path, {{"v", 1}});
  apes::io::write_json(path, {{"v", 2}});
  CHECK(apes::io::read_json(path).at("v") == 2);
}

TEST_CASE("write_json into a missing folder names the path and the system error") {
  apes::test::TempDir dir;
  const auto path = dir.path / "nope" / "r.json";
  try {
    apes::io::write_json(path, {{"v", 1}});
    FAIL("no error");
  } catch (const apes::Error& e) {
    CHECK_THAT(std::string(e.what()), Contains(path.string()));
    CHECK_THAT(std::string(e.what()), Contains("No such file or directory"));
  }
}

TEST_CASE("a write that fails part-way leaves the existing file intact") {
  apes::test::TempDir dir;
  const auto path = dir.path / "r.json";
  apes::io::write_json(path, {{"v", "old"}});
  const std::string before = file_bytes(path);
  // Limit the size of files this process may write, so the temporary file's write fails (EFBIG).
  const auto old_handler = ::signal(SIGXFSZ, SIG_IGN);
  rlimit old{};
  REQUIRE(::getrlimit(RLIMIT_FSIZE, &old) == 0);
  rlimit small = old;
  small.rlim_cur = 4096;
  REQUIRE(::setrlimit(RLIMIT_FSIZE, &small) == 0);
  std::string msg;
  try {
    apes::io::write_json(path, {{"v", std::string(1 << 20, 'x')}});
  } catch (const apes::Error& e) {
    msg = e.what();
  }
  REQUIRE(::setrlimit(RLIMIT_FSIZE, &old) == 0);
  ::signal(SIGXFSZ, old_handler);
  CHECK_THAT(msg, Contains(path.string()));
  CHECK_THAT(msg, Contains("File too large"));
  CHECK(file_bytes(path) == before);
  CHECK(entries(dir.path) == 1);
}

TEST_CASE("a rename over a folder fails and leaves the folder alone") {
  apes::test::TempDir dir;
  const auto target = dir.path / "taken";
  fs::create_directory(target);
  write_text(target / "keep", "k");
  try {
    apes::io::write_json(target, {{"v", 1}});
    FAIL("no error");
  } catch (const apes::Error& e) {
    CHECK_THAT(std::string(e.what()), Contains(target.string()));
  }
  CHECK(fs::is_directory(target));
  CHECK(file_bytes(target / "keep") == "k");
  CHECK(entries(dir.path) == 1);
}

TEST_CASE("json that cannot be serialised is an error and writes nothing") {
  apes::test::TempDir dir;
  const auto path = dir.path / "r.json";
  apes::io::write_json(path, {{"v", 1}});
  try {
    apes::io::write_json(path, {{"bad", std::string("\xff\xfe")}});
    FAIL("no error");
  } catch (const apes::Error& e) {
    CHECK_THAT(std::string(e.what()), Contains("cannot serialise"));
    CHECK_THAT(std::string(e.what()), Contains(path.string()));
  }
  CHECK(apes::io::read_json(path).at("v") == 1);
}

TEST_CASE("read_json names the file and the position of malformed or truncated JSON") {
  apes::test::TempDir dir;
  const auto missing = dir.path / "missing.json";
  auto msg = read_error(missing);
  CHECK_THAT(msg, Contains("no such file"));
  CHECK_THAT(msg, Contains(missing.string()));

  write_text(dir.path / "empty.json", "");
  CHECK_THAT(read_error(dir.path / "empty.json"), Contains("the file is empty"));
  write_text(dir.path / "blank.json", " \n\t\n");
  CHECK_THAT(read_error(dir.path / "blank.json"), Contains("only white space"));

  write_text(dir.path / "bad.json", "{\n  \"a\": 1,\n  \"b\": tru\n}\n");
  msg = read_error(dir.path / "bad.json");
  CHECK_THAT(msg, Contains("malformed JSON at line 3, column 11"));
  CHECK_THAT(msg, Contains("bad.json"));

  write_text(dir.path / "cut.json", "{\n  \"a\": [1, 2,");
  msg = read_error(dir.path / "cut.json");
  CHECK_THAT(msg, Contains("truncated JSON: the text ends early at line 2"));
  CHECK_THAT(msg, Contains("cut.json"));

  write_text(dir.path / "trailing.json", "{\"a\": 1} x");
  msg = read_error(dir.path / "trailing.json");
  CHECK_THAT(msg, Contains("malformed JSON at line 1, column 10"));

  CHECK_THAT(read_error(dir.path), Contains("is a folder"));
}

TEST_CASE("read_json rejects a key that appears twice and names its path") {
  apes::test::TempDir dir;
  write_text(dir.path / "dup.json", R"({"a": {"b": 1, "b": 2}})");
  CHECK_THAT(read_error(dir.path / "dup.json"), Contains("duplicate key \"a.b\""));
  write_text(dir.path / "dup2.json", R"({"runs": [{"x": 1}, {"y": 1, "y": 2}]})");
  CHECK_THAT(read_error(dir.path / "dup2.json"), Contains("duplicate key \"runs[1].y\""));
  write_text(dir.path / "dup3.json", R"({"z": [1, [2, 3], {"k": 0}], "q": 1, "q": 2})");
  CHECK_THAT(read_error(dir.path / "dup3.json"), Contains("duplicate key \"q\""));
  // The same key in sibling objects is fine.
  write_text(dir.path / "ok.json", R"({"a": {"b": 1}, "c": {"b": 2}, "d": [{"b": 1}, {"b": 2}]})");
  CHECK(apes::io::read_json(dir.path / "ok.json").at("c").at("b") == 2);
}
