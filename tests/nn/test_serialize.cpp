#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "apes/nn.hpp"

namespace fs = std::filesystem;
using apes::Matrix;
using apes::nn::Mlp;
using apes::nn::Parameter;
using apes::nn::ParameterList;

namespace {

// A fresh folder under the system temp folder, removed at scope exit.
struct TempDir {
  fs::path path;
  TempDir() {
    std::string templ = (fs::temp_directory_path() / "apes_test_nn_XXXXXX").string();
    REQUIRE(::mkdtemp(templ.data()) != nullptr);
    path = templ;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

void write_bytes(const fs::path& p, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

template <class S>
bool bit_identical(const Matrix<S>& a, const Matrix<S>& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(S) * static_cast<std::size_t>(a.size())) == 0;
}

template <class S>
bool all_bit_identical(const Mlp<S>& a, const Mlp<S>& b) {
  const auto pa = a.parameters(), pb = b.parameters();
  if (pa.size() != pb.size()) return false;
  for (std::size_t i = 0; i < pa.size(); ++i)
    if (!bit_identical(pa[i]->value, pb[i]->value)) return false;
  return true;
}

apes::nn::MlpConfig small() { return {.in = 3, .hidden = {5, 4}, .out = 2}; }

}  // namespace

TEST_CASE("saving and loading parameters round-trips bit-exactly") {
  TempDir dir;
  apes::Rng rng(11);
  Mlp<float> net(small(), rng, "pi");
  // Values that a decimal round trip would damage: denormals, -0, extremes, NaN, infinity.
  auto& w = net.layers()[0].weight.value;
  w(0, 0) = std::numeric_limits<float>::denorm_min();
  w(0, 1) = -0.0f;
  w(0, 2) = std::numeric_limits<float>::max();
  w(1, 0) = std::numeric_limits<float>::quiet_NaN();
  w(1, 1) = -std::numeric_limits<float>::infinity();
  w(1, 2) = 0.1f;
  const fs::path file = dir.path / "pi.params";
  apes::nn::save_parameters(file, net.parameters(), {{"note", "test"}});

  apes::Rng other(12);
  Mlp<float> loaded(small(), other, "pi");
  REQUIRE_FALSE(all_bit_identical(net, loaded));
  const auto meta = apes::nn::load_parameters(file, loaded.parameters());
  CHECK(all_bit_identical(net, loaded));
  CHECK(meta.at("note") == "test");

  // No temporary file is left behind, and saving again replaces the file atomically.
  apes::nn::save_parameters(file, loaded.parameters());
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir.path)) {
    ++entries;
    CHECK(e.path().filename() == "pi.params");
  }
  CHECK(entries == 1);
}

TEST_CASE("double parameters round-trip bit-exactly and float files load into double") {
  TempDir dir;
  apes::Rng rng(13);
  Mlp<double> net(small(), rng, "q");
  net.layers()[1].bias.value(0, 0) = 1.0 / 3.0;
  apes::nn::save_parameters(dir.path / "q.params", net.parameters());
  apes::Rng r2(14);
  Mlp<double> back(small(), r2, "q");
  apes::nn::load_parameters(dir.path / "q.params", back.parameters());
  CHECK(all_bit_identical(net, back));

  apes::Rng r3(15);
  Mlp<float> f(small(), r3, "q");
  apes::nn::save_parameters(dir.path / "f.params", f.parameters());
  apes::nn::load_parameters(dir.path / "f.params", back.parameters());
  CHECK(back.layers()[2].weight.value == f.layers()[2].weight.value.cast<double>());
}

TEST_CASE("loading a file of another format version throws an error naming the version") {
  TempDir dir;
  apes::Rng rng(1);
  Mlp<float> net(small(), rng);
  auto doc = apes::nn::parameters_to_json(net.parameters());
  doc["version"] = 2;
  const fs::path file = dir.path / "v2.params";
  write_bytes(file, nlohmann::json::to_cbor(doc));
  const auto before = net.layers()[0].weight.value;
  CHECK_THROWS_WITH(apes::nn::load_parameters(file, net.parameters()),
                    Catch::Contains("version 2") && Catch::Contains(file.string()));
  doc["format"] = "something.else";
  write_bytes(file, nlohmann::json::to_cbor(doc));
  CHECK_THROWS_WITH(apes::nn::load_parameters(file, net.parameters()),
                    Catch::Contains("something.else"));
  CHECK(net.layers()[0].weight.value == before);
}

TEST_CASE("loading into a network of another shape throws an error naming the parameter") {
  TempDir dir;
  apes::Rng rng(2);
  Mlp<float> net(small(), rng, "pi");
  const fs::path file = dir.path / "pi.params";
  apes::nn::save_parameters(file, net.parameters());
  Mlp<float> wider({.in = 3, .hidden = {6, 4}, .out = 2}, rng, "pi");
  const auto before = wider.layers()[2].weight.value;
  try {
    apes::nn::load_parameters(file, wider.parameters());
    FAIL("no error was thrown");
  } catch (const apes::Error& e) {
    const std::string msg = e.what();
    CHECK_THAT(
        msg, Catch::Contains("'pi.0.weight'") && Catch::Contains("3x5") && Catch::Contains("3x6"));
    CHECK(e.place() == file.string());
  }
  // Nothing was loaded: the check happens before any parameter is written.
  CHECK(wider.layers()[2].weight.value == before);
}

TEST_CASE("a parameter missing from the file or left over in it is an error naming it") {
  TempDir dir;
  Parameter<double> a("a", Matrix<double>{{1.0, 2.0}}), b("b", Matrix<double>{{3.0}});
  const fs::path file = dir.path / "a.params";
  apes::nn::save_parameters(file, ParameterList<double>{&a});
  CHECK_THROWS_WITH(apes::nn::load_parameters(file, ParameterList<double>{&a, &b}),
                    Catch::Contains("'b' is missing"));
  apes::nn::save_parameters(file, ParameterList<double>{&a, &b});
  CHECK_THROWS_WITH(apes::nn::load_parameters(file, ParameterList<double>{&b}),
                    Catch::Contains("'a'") && Catch::Contains("does not have"));
  Parameter<double> a2("a", 1, 1);
  CHECK_THROWS_WITH(apes::nn::save_parameters(file, ParameterList<double>{&a, &a2}),
                    Catch::Contains("two parameters are named 'a'"));
}

TEST_CASE("a missing, empty, truncated or corrupt file is an apes Error and never a crash") {
  TempDir dir;
  apes::Rng rng(3);
  Mlp<float> net({.in = 2, .hidden = {3}, .out = 2}, rng, "pi");
  const auto good = apes::nn::parameters_to_cbor(net.parameters());
  const fs::path file = dir.path / "bad.params";

  CHECK_THROWS_WITH(apes::nn::load_parameters(dir.path / "absent.params", net.parameters()),
                    Catch::Contains("cannot open") && Catch::Contains("absent.params"));
  write_bytes(file, {});
  CHECK_THROWS_WITH(apes::nn::load_parameters(file, net.parameters()), Catch::Contains("empty"));

  // Every proper prefix of a valid file.
  int truncated_errors = 0;
  for (std::size_t n = 1; n < good.size(); ++n) {
    std::vector<std::uint8_t> cut(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(n));
    try {
      apes::nn::parameters_from_cbor(cut, net.parameters(), "cut");
    } catch (const apes::Error&) {
      ++truncated_errors;
    }
  }
  CHECK(truncated_errors == static_cast<int>(good.size()) - 1);
  write_bytes(file, std::vector<std::uint8_t>(good.begin(), good.begin() + 40));
  CHECK_THROWS_WITH(apes::nn::load_parameters(file, net.parameters()),
                    Catch::Contains("truncated or corrupt") && Catch::Contains("bad.params"));

  // Every single-byte corruption either throws apes::Error or loads the original values exactly
  // (the data carries a checksum, so a flipped weight bit cannot load silently).
  Mlp<float> probe({.in = 2, .hidden = {3}, .out = 2}, rng, "pi");
  int flips_rejected = 0;
  for (std::size_t i = 0; i < good.size(); ++i) {
    auto bad = good;
    bad[i] ^= 0x5a;
    try {
      apes::nn::parameters_from_cbor(bad, probe.parameters(), "flip");
      CHECK(all_bit_identical(probe, net));
    } catch (const apes::Error&) {
      ++flips_rejected;
    }
  }
  CHECK(flips_rejected > static_cast<int>(good.size()) * 9 / 10);

  // Random garbage.
  std::vector<std::uint8_t> garbage(500);
  for (auto& byte : garbage) byte = static_cast<std::uint8_t>(rng.below(256));
  write_bytes(file, garbage);
  CHECK_THROWS_AS(apes::nn::load_parameters(file, net.parameters()), apes::Error);
}

TEST_CASE("saving into a folder that does not exist throws and leaves nothing behind") {
  TempDir dir;
  Parameter<float> a("a", 2, 2);
  const fs::path file = dir.path / "no" / "such" / "folder.params";
  CHECK_THROWS_WITH(apes::nn::save_parameters(file, apes::nn::ParameterList<float>{&a}),
                    Catch::Contains("temporary file"));
  CHECK_FALSE(fs::exists(dir.path / "no"));
}
