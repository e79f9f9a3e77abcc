// libFuzzer target: the checkpoint loader (io/checkpoint.hpp) and the parameter-file reader
// (nn/serialize.hpp).
//
// The first byte picks what the rest is:
//   even  a parameter file's bytes (CBOR), read by nn::parameters_from_cbor into a fixed model of
//         two float parameters (2x3 and 1x3)
//   odd   a checkpoint manifest (manifest.json) in a folder that also holds two valid files,
//         prior.g1.params and state.g1.json; the checkpoint is opened, every entry it lists is
//         read back (parameters, JSON or bytes, by its kind), and a CheckpointWriter is created
//         on the folder (it reads the manifest to choose the next generation)
// Every input must end in a result or an apes::Error; any other exception escapes and libFuzzer
// reports it as a crash. A failed parameter load must leave the model unchanged.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "apes/core/file.hpp"
#include "apes/io/checkpoint.hpp"
#include "apes/nn/parameter.hpp"
#include "apes/nn/serialize.hpp"

namespace {

namespace fs = std::filesystem;

struct Model {
  apes::nn::Parameter<float> w{"w", 2, 3};
  apes::nn::Parameter<float> b{"b", 1, 3};
  std::vector<apes::nn::Parameter<float>*> params() { return {&w, &b}; }
};

void fill(Model& m, float base) {
  for (apes::Index i = 0; i < m.w.value.size(); ++i) m.w.value.data()[i] = base + float(i);
  for (apes::Index i = 0; i < m.b.value.size(); ++i) m.b.value.data()[i] = -base - float(i);
}

bool same(const Model& a, const Model& b) {
  return a.w.value == b.w.value && a.b.value == b.b.value;
}

void parameters(std::span<const std::uint8_t> bytes) {
  Model m, before;
  fill(m, 0.5f);
  fill(before, 0.5f);
  try {
    apes::nn::parameters_from_cbor(bytes, m.params(), "fuzz.params");
  } catch (const apes::Error& e) {
    if (e.problem().empty() || e.place().empty()) std::abort();
    if (!same(m, before)) std::abort();  // on error nothing changes
  }
}

fs::path scratch_path() {
  return fs::temp_directory_path() /
         ("apes-fuzz-checkpoint-" + std::to_string(static_cast<long>(::getpid())));
}

/// The scratch checkpoint folder, made once per process (and removed at exit): the two files
/// every manifest may name.
const fs::path& folder() {
  static const fs::path dir = [] {
    const fs::path d = scratch_path();
    fs::remove_all(d);
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(scratch_path(), ec);
    });
    fs::create_directories(d);
    Model m;
    fill(m, 1.0f);
    const auto params = apes::nn::parameters_to_cbor(m.params(), {{"step", 3}});
    apes::write_file_atomically(d / "prior.g1.params", params);
    const std::string state = "{\"step\": 3}\n";
    apes::write_file_atomically(
        d / "state.g1.json",
        std::span(reinterpret_cast<const std::uint8_t*>(state.data()), state.size()));
    return d;
  }();
  return dir;
}

void manifest(std::span<const std::uint8_t> bytes) {
  const fs::path& dir = folder();
  {
    std::FILE* f = std::fopen((dir / "manifest.json").c_str(), "wb");
    if (f == nullptr) std::abort();
    if (!bytes.empty() && std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size())
      std::abort();
    std::fclose(f);
  }
  try {
    const auto ck = apes::io::Checkpoint::open(dir, {"apes.fuzz", 1, "corridor-maze"});
    for (const auto& name : ck.names()) {
      try {
        Model m;
        ck.load_parameters(name, m.params());
      } catch (const apes::Error&) {
      }
      try {
        (void)ck.read_json(name);
      } catch (const apes::Error&) {
      }
      try {
        (void)ck.read_bytes(name);
      } catch (const apes::Error&) {
      }
    }
  } catch (const apes::Error& e) {
    if (e.problem().empty() || e.place().empty()) std::abort();
  }
  // The writer reads the manifest for the next generation; a bad one must not stop it.
  const apes::io::CheckpointWriter w(dir, {"apes.fuzz", 1, "corridor-maze"});
  if (w.generation() < 1) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::span<const std::uint8_t> rest(data + 1, size - 1);
  if (data[0] % 2 == 0)
    parameters(rest);
  else
    manifest(rest);
  return 0;
}
