// apes._apes: the C++ environments seen from Python with Gymnasium's interface (docs/python.md).
//
//   env = apes.CorridorMaze(task="sparse-2")
//   obs, info = env.reset(seed=0)
//   obs, reward, terminated, truncated, info = env.step(action)
//   env.expert_action()
//
// and a vectorised variant (apes.VectorCorridorMaze(n, task, seed)) whose step() takes an (n, d)
// array and steps every environment in C++ with the GIL released, resetting an environment in
// the step that ends its episode (info["final_observation"] holds the last observation), as
// Gymnasium's vector environments of version 0.29 do. The pure-Python package (apes/__init__.py)
// adds the spaces and the registration with Gymnasium when it is importable.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "apes/core/error.hpp"
#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"
#include "apes/core/version.hpp"
#include "apes/data/episode.hpp"
#include "apes/env/corridor_maze.hpp"
#include "apes/env/pendulum.hpp"
#include "apes/io/json_file.hpp"
#include "apes/methods/registry.hpp"
#include "apes/nn/serialize.hpp"
#include "apes/paper/corridor.hpp"
#include "apes/policy.hpp"

namespace py = pybind11;

namespace {

using apes::Real;
using Array = py::array_t<Real, py::array::c_style | py::array::forcecast>;

/// Random streams of a Python environment: reset(seed) restarts both; the environment's own
/// draws (reset, the expert) take stream 0, so a seed gives the same episode as the C++
/// environment stepped with Rng(seed, 0).
constexpr std::uint64_t kStream = 0;

template <class E>
Array to_array(const std::array<Real, E::obs_dim>& o) {
  Array a(static_cast<py::ssize_t>(E::obs_dim));
  std::copy(o.begin(), o.end(), a.mutable_data());
  return a;
}

template <class E>
typename E::Action action_of(const Array& action) {
  if (action.size() != static_cast<py::ssize_t>(E::action_dim))
    throw py::value_error("the action has " + std::to_string(action.size()) +
                          " values; this environment takes " + std::to_string(E::action_dim));
  typename E::Action a{};
  const Real* p = action.data();
  for (std::size_t j = 0; j < E::action_dim; ++j) {
    if (!(p[j] >= E::action_low[j] && p[j] <= E::action_high[j]))
      throw py::value_error("action[" + std::to_string(j) + "] = " + std::to_string(p[j]) +
                            " lies outside the action box [" + std::to_string(E::action_low[j]) +
                            ", " + std::to_string(E::action_high[j]) + "]");
    a[j] = p[j];
  }
  return a;
}

/// One environment with Gymnasium's reset/step.
template <class E>
class PyEnv {
 public:
  explicit PyEnv(E env) : env_(std::move(env)) {}

  py::tuple reset(std::optional<std::uint64_t> seed) {
    if (seed) rng_ = apes::Rng(*seed, kStream);
    started_ = true;
    done_ = false;
    return py::make_tuple(to_array<E>(env_.reset(rng_)), py::dict());
  }

  py::tuple step(const Array& action) {
    if (!started_) throw py::value_error("step() before reset(): call reset() first");
    if (done_) throw py::value_error("step() after the episode ended: call reset() first");
    const auto s = env_.step(action_of<E>(action));
    done_ = s.done();
    return py::make_tuple(to_array<E>(s.observation), static_cast<double>(s.reward), s.terminated,
                          s.truncated, py::dict());
  }

  Array expert_action() {
    if (!started_ || done_) throw py::value_error("expert_action() needs a running episode");
    const auto a = env_.expert_action(rng_);
    Array out(static_cast<py::ssize_t>(E::action_dim));
    std::copy(a.begin(), a.end(), out.mutable_data());
    return out;
  }

  std::size_t horizon() const { return env_.horizon(); }
  E& env() { return env_; }

 private:
  E env_;
  apes::Rng rng_{0, kStream};
  bool started_ = false, done_ = false;
};

/// n environments stepped together in C++; environment i draws from Rng(seed, i).
template <class E>
class PyVectorEnv {
 public:
  PyVectorEnv(std::size_t n, const E& prototype, std::uint64_t seed) : envs_(n, prototype) {
    if (n == 0) throw py::value_error("a vector environment needs at least one environment");
    rngs_.reserve(n);
    for (std::size_t i = 0; i < n; ++i) rngs_.emplace_back(seed, i);
  }

  std::size_t size() const { return envs_.size(); }

  py::tuple reset(std::optional<std::uint64_t> seed) {
    if (seed)
      for (std::size_t i = 0; i < envs_.size(); ++i) rngs_[i] = apes::Rng(*seed, i);
    py::array_t<Real> obs({static_cast<py::ssize_t>(envs_.size()), py::ssize_t(E::obs_dim)});
    Real* o = obs.mutable_data();
    for (std::size_t i = 0; i < envs_.size(); ++i) {
      const auto s = envs_[i].reset(rngs_[i]);
      std::copy(s.begin(), s.end(), o + i * E::obs_dim);
    }
    started_ = true;
    return py::make_tuple(obs, py::dict());
  }

  py::tuple step(const Array& actions) {
    if (!started_) throw py::value_error("step() before reset(): call reset() first");
    const auto n = static_cast<py::ssize_t>(envs_.size());
    const auto d = static_cast<py::ssize_t>(E::action_dim);
    if (actions.ndim() != 2 || actions.shape(0) != n || actions.shape(1) != d)
      throw py::value_error("the actions must be an array of shape (" + std::to_string(n) + ", " +
                            std::to_string(d) + ")");
    py::array_t<Real> obs({n, py::ssize_t(E::obs_dim)}), final_obs({n, py::ssize_t(E::obs_dim)});
    py::array_t<Real> reward(n);
    py::array_t<bool> terminated(n), truncated(n);
    const Real* a = actions.data();
    Real* o = obs.mutable_data();
    Real* fo = final_obs.mutable_data();
    Real* r = reward.mutable_data();
    bool* te = terminated.mutable_data();
    bool* tr = truncated.mutable_data();
    bool bad = false;
    std::size_t bad_at = 0;
    {
      py::gil_scoped_release release;
      for (std::size_t i = 0; i < envs_.size() && !bad; ++i) {
        typename E::Action act{};
        for (std::size_t j = 0; j < E::action_dim; ++j) {
          const Real v = a[i * E::action_dim + j];
          if (!(v >= E::action_low[j] && v <= E::action_high[j])) {
            bad = true;
            bad_at = i;
          }
          act[j] = v;
        }
        if (bad) break;
        const auto s = envs_[i].step(act);
        r[i] = s.reward;
        te[i] = s.terminated;
        tr[i] = s.truncated;
        std::copy(s.observation.begin(), s.observation.end(), fo + i * E::obs_dim);
        if (s.done()) {
          const auto first = envs_[i].reset(rngs_[i]);
          std::copy(first.begin(), first.end(), o + i * E::obs_dim);
        } else {
          std::copy(s.observation.begin(), s.observation.end(), o + i * E::obs_dim);
        }
      }
    }
    if (bad)
      throw py::value_error("actions[" + std::to_string(bad_at) +
                            "] lies outside the action box (environments before it have stepped)");
    py::dict info;
    info["final_observation"] = final_obs;
    return py::make_tuple(obs, reward, terminated, truncated, info);
  }

  /// The expert's action for every environment (n, d).
  py::array_t<Real> expert_actions() {
    const auto n = static_cast<py::ssize_t>(envs_.size());
    py::array_t<Real> out({n, py::ssize_t(E::action_dim)});
    Real* p = out.mutable_data();
    for (std::size_t i = 0; i < envs_.size(); ++i) {
      const auto a = envs_[i].expert_action(rngs_[i]);
      std::copy(a.begin(), a.end(), p + i * E::action_dim);
    }
    return out;
  }

 private:
  std::vector<E> envs_;
  std::vector<apes::Rng> rngs_;
  bool started_ = false;
};

template <class E>
py::dict box(std::size_t n, const std::array<Real, E::action_dim>* low = nullptr,
             const std::array<Real, E::action_dim>* high = nullptr) {
  py::dict d;
  d["shape"] = py::make_tuple(n);
  if (low != nullptr) {
    d["low"] = std::vector<Real>(low->begin(), low->end());
    d["high"] = std::vector<Real>(high->begin(), high->end());
  }
  return d;
}

using Corridor = apes::CorridorMaze<>;

Corridor corridor(const std::string& task) {
  const auto names = Corridor::transfer_task_names();
  for (std::string_view n : names)
    if (n == task) return Corridor(Corridor::transfer_task(task));
  for (const auto& t : Corridor::source_tasks())
    if (Corridor::task_name(t) == task) return Corridor(t);
  std::string valid;
  for (std::string_view n : names) valid += (valid.empty() ? "" : ", ") + std::string(n);
  throw py::value_error("unknown task '" + task + "' for CorridorMaze; valid tasks: " + valid +
                        " and the source tasks (" +
                        Corridor::task_name(Corridor::source_tasks()[0]) + ", ...)");
}

/// A trained stage-2 policy of a CorridorMaze run, loaded from its checkpoint (pi_h.params, and
/// pi_l.params or pi.params; a reused pi^L from the stage-1 run the run names), acting from an
/// observation history as the trainer acts (Stage2::action: z ~ pi^H or its mode, then pi^L's
/// sample or mean).
class PyPolicy {
 public:
  using Pol = apes::paper::CorridorPolicy;
  using FlatPol = apes::paper::CorridorFlatPolicy;
  using Hier = apes::HierarchicalPolicy<Pol, Corridor, Real>;
  using FlatPi = apes::FlatNet<FlatPol, Corridor, Real>;
  using HighIgf = typename Pol::high::igf;
  using LowIgf = typename Pol::low::igf;

  PyPolicy(const std::string& run_dir, const std::string& from_dir) : dir_(run_dir) {
    namespace fs = std::filesystem;
    const auto read = [](const fs::path& p) {
      if (!fs::exists(p)) throw py::value_error(p.string() + " is missing: not a stage-2 run");
      return apes::io::read_json(p);
    };
    run_ = read(dir_ / "run.json");
    config_ = read(dir_ / "config.json");
    if (run_.value("env", "") != "corridor")
      throw py::value_error(
          "load_policy: only CorridorMaze runs are bound yet (this run's env is '" +
          run_.value("env", std::string("?")) + "')");
    method_ = run_.value("method", "");
    task_ = config_.at("task").get<std::string>();
    seed_ = config_.at("seed").get<std::uint64_t>();
    deterministic_ = config_.value("eval_deterministic", false);
    eval_episodes_ = config_.value("eval_episodes", std::int64_t(100));
    bool known = false, reuses = false, flat = false;
    apes::methods::with_method(apes::methods::All{}, method_, [&](auto tag) {
      using M = typename decltype(tag)::type;
      known = true;
      reuses = M::reuses_low_level;
      flat = M::flat_policy;
    });
    (void)known;
    flat_ = flat;
    const fs::path ck = dir_ / "checkpoint";
    if (!fs::is_directory(ck))
      throw py::value_error(ck.string() + " is missing: the run has not finished");
    const auto sizes = [](const nlohmann::json& c, const char* key) {
      std::vector<apes::Index> v;
      for (const auto& x : c.at(key)) v.push_back(x.get<apes::Index>());
      return v;
    };
    const auto module = [&](const nlohmann::json& c, const char* key, bool low) {
      apes::ModuleConfig m;
      m.hidden = sizes(c, key);
      m.tanh = low ? apes::Tanh{c.at("low_log_std_min").get<double>(),
                                c.at("low_log_std_max").get<double>()}
                   : apes::Tanh{-20, 2};
      return m;
    };
    apes::Rng init(0);
    if (flat_) {
      flat_pi_ = FlatPi(module(config_, "low_hidden", true), init, "pi");
      apes::nn::load_parameters(ck / "pi.params", flat_pi_.all_parameters());
      return;
    }
    const bool pretrained = config_.value("pretrained_high_level", false);
    nlohmann::json stage1;
    fs::path from = from_dir.empty() ? fs::path(run_.value("from", "")) : fs::path(from_dir);
    if (reuses || pretrained) stage1 = read(from / "config.json");
    const apes::ModuleConfig high =
        pretrained ? module(stage1, "high_hidden", false) : module(config_, "high_hidden", false);
    const apes::ModuleConfig low =
        reuses ? module(stage1, "low_hidden", true) : module(config_, "low_hidden", true);
    pi_ = Hier(high, low, init, "pi");
    apes::nn::load_parameters(ck / "pi_h.params", pi_.high().all_parameters());
    apes::nn::load_parameters((reuses ? from / "checkpoint" : ck) / "pi_l.params",
                              pi_.low().all_parameters());
  }

  /// The action after `observations` (t + 1 rows) and `actions` (t rows) of an episode of the
  /// run's task.
  Array act(const Array& observations, const Array& actions, bool deterministic,
            std::uint64_t seed) {
    apes::data::Episode<Corridor> ep;
    fill(ep, observations, actions);
    apes::Rng rng(seed, 0);
    return to_action(act_on(ep, deterministic, rng));
  }

  /// The run's final evaluation again: `episodes` episodes of its task from Rng(seed, 30), as
  /// Stage2::result() evaluates (its eval_deterministic); the mean return and each episode's.
  py::tuple evaluate(std::optional<std::int64_t> episodes) {
    const std::int64_t n = episodes.value_or(eval_episodes_);
    apes::Rng rng(seed_, 30);
    std::vector<double> returns;
    {
      py::gil_scoped_release release;
      for (std::int64_t e = 0; e < n; ++e) {
        Corridor env(Corridor::transfer_task(task_));
        apes::data::Episode<Corridor> ep;
        ep.observations.push_back(env.reset(rng));
        ep.task = apes::task_features(env);
        double ret = 0;
        for (std::size_t t = 0; t < env.horizon(); ++t) {
          const auto a = act_on(ep, deterministic_, rng);
          const auto s = env.step(a);
          ep.actions.push_back(a);
          ep.observations.push_back(s.observation);
          ret += static_cast<double>(s.reward);
          if (s.done()) break;
        }
        returns.push_back(ret);
      }
    }
    double mean = 0;
    for (double r : returns) mean += r;
    return py::make_tuple(returns.empty() ? 0.0 : mean / double(returns.size()), returns);
  }

  std::string method() const { return method_; }
  std::string task() const { return task_; }

 private:
  void fill(apes::data::Episode<Corridor>& ep, const Array& obs, const Array& act) const {
    const auto d = static_cast<py::ssize_t>(Corridor::action_dim);
    const auto o = static_cast<py::ssize_t>(Corridor::obs_dim);
    if (obs.ndim() != 2 || obs.shape(1) != o || obs.shape(0) < 1)
      throw py::value_error("observations must have shape (t + 1, " + std::to_string(o) + ")");
    if (act.ndim() != 2 || act.shape(1) != d || act.shape(0) != obs.shape(0) - 1)
      throw py::value_error("actions must have shape (t, " + std::to_string(d) +
                            "): one fewer row than the observations");
    for (py::ssize_t i = 0; i < obs.shape(0); ++i) {
      typename Corridor::Observation x{};
      for (py::ssize_t j = 0; j < o; ++j) x[std::size_t(j)] = obs.at(i, j);
      ep.observations.push_back(x);
    }
    for (py::ssize_t i = 0; i < act.shape(0); ++i) {
      typename Corridor::Action a{};
      for (py::ssize_t j = 0; j < d; ++j) a[std::size_t(j)] = act.at(i, j);
      ep.actions.push_back(a);
    }
    Corridor env(Corridor::transfer_task(task_));
    ep.task = apes::task_features(env);
  }

  typename Corridor::Action act_on(const apes::data::Episode<Corridor>& ep, bool deterministic,
                                   apes::Rng& rng) {
    const std::size_t t = ep.actions.size();
    write<HighIgf>(ep, t, xh_);
    std::array<Real, Corridor::action_dim> u{};
    if (flat_) {
      const auto& heads = flat_pi_.forward(xh_, flat_ws_);
      apes::sample_component(flat_pi_.distribution(), heads, 0, 0, deterministic, rng,
                             std::span<Real>(u));
    } else {
      write<LowIgf>(ep, t, xl_);
      pi_.act(xh_, xl_, deterministic, rng, ws_, std::span<Real>(u));
    }
    return apes::ActionMap<Corridor>::to_env(std::span<const Real>(u));
  }

  template <class I>
  static void write(const apes::data::Episode<Corridor>& ep, std::size_t t, apes::MatrixR& x) {
    constexpr auto n = apes::igf::input_size_v<I, Corridor>;
    x.resize(1, static_cast<apes::Index>(n));
    apes::igf::Input<I, Corridor>::write(t, ep.observations, ep.actions, ep.task,
                                         std::span<Real>(x.data(), n));
  }

  static Array to_action(const typename Corridor::Action& a) {
    Array out(static_cast<py::ssize_t>(Corridor::action_dim));
    std::copy(a.begin(), a.end(), out.mutable_data());
    return out;
  }

  std::filesystem::path dir_;
  nlohmann::json run_, config_;
  std::string method_, task_;
  std::uint64_t seed_ = 0;
  bool deterministic_ = false, flat_ = false;
  std::int64_t eval_episodes_ = 100;
  Hier pi_;
  FlatPi flat_pi_;
  typename Hier::Workspace ws_;
  typename FlatPi::Workspace flat_ws_;
  apes::MatrixR xh_, xl_;
};

template <class E, class Cls>
void common(Cls& c) {
  c.def("reset", &PyEnv<E>::reset, py::kw_only(), py::arg("seed") = py::none(),
        "Starts an episode: (observation, info). A seed restarts the environment's random stream "
        "(Rng(seed, 0), as in C++); without one the stream goes on (seed 0 before the first).")
      .def("step", &PyEnv<E>::step, py::arg("action"),
           "(observation, reward, terminated, truncated, info), as Gymnasium defines them.")
      .def("expert_action", &PyEnv<E>::expert_action,
           "The scripted expert's action for the current state (it draws from the env's stream).")
      .def_property_readonly("horizon", &PyEnv<E>::horizon, "Steps before truncation.");
}

}  // namespace

PYBIND11_MODULE(_apes, m) {
  m.doc() = "apes: the C++ environments of the APES toolkit (docs/python.md)";
  m.attr("__version__") = APES_VERSION_STRING;
  py::register_exception<apes::Error>(m, "Error", PyExc_ValueError);

  auto cm = py::class_<PyEnv<Corridor>>(m, "CorridorMaze",
                                        "CorridorMaze (appendix C.1): 5 corridors of length 5.");
  cm.def(py::init([](const std::string& task) { return PyEnv<Corridor>(corridor(task)); }),
         py::kw_only(), py::arg("task") = "sparse-2");
  common<Corridor>(cm);
  cm.def_property_readonly_static("observation_box", [](py::object) {
      return box<Corridor>(Corridor::obs_dim);
    }).def_property_readonly_static("action_box", [](py::object) {
    return box<Corridor>(Corridor::action_dim, &Corridor::action_low, &Corridor::action_high);
  });
  constexpr auto tasks = Corridor::transfer_task_names();
  m.attr("CORRIDOR_TRANSFER_TASKS") = std::vector<std::string>(tasks.begin(), tasks.end());

  auto pe = py::class_<PyEnv<apes::Pendulum>>(
      m, "Pendulum", "Gymnasium's Pendulum-v1 dynamics, actions in [-1, 1].");
  pe.def(py::init([] { return PyEnv<apes::Pendulum>(apes::Pendulum()); }));
  common<apes::Pendulum>(pe);
  pe.def_property_readonly_static("observation_box", [](py::object) {
      return box<apes::Pendulum>(apes::Pendulum::obs_dim);
    }).def_property_readonly_static("action_box", [](py::object) {
    return box<apes::Pendulum>(apes::Pendulum::action_dim, &apes::Pendulum::action_low,
                               &apes::Pendulum::action_high);
  });

  py::class_<PyVectorEnv<Corridor>>(m, "VectorCorridorMaze",
                                    "n CorridorMazes stepped together in C++.")
      .def(py::init([](std::size_t n, const std::string& task, std::uint64_t seed) {
             return PyVectorEnv<Corridor>(n, corridor(task), seed);
           }),
           py::arg("n"), py::kw_only(), py::arg("task") = "sparse-2", py::arg("seed") = 0)
      .def("reset", &PyVectorEnv<Corridor>::reset, py::kw_only(), py::arg("seed") = py::none())
      .def("step", &PyVectorEnv<Corridor>::step, py::arg("actions"))
      .def("expert_actions", &PyVectorEnv<Corridor>::expert_actions)
      .def_property_readonly("num_envs", &PyVectorEnv<Corridor>::size);

  py::class_<PyPolicy>(m, "Policy", "A trained stage-2 policy of a CorridorMaze run.")
      .def(py::init<const std::string&, const std::string&>(), py::arg("run_dir"),
           py::arg("from_dir") = "")
      .def("act", &PyPolicy::act, py::arg("observations"), py::arg("actions"), py::kw_only(),
           py::arg("deterministic") = false, py::arg("seed") = 0,
           "The action after an observation history (t + 1, 5) and the actions taken (t, 1).")
      .def("evaluate", &PyPolicy::evaluate, py::arg("episodes") = py::none(),
           "The run's final evaluation again: (mean return, returns).")
      .def_property_readonly("method", &PyPolicy::method)
      .def_property_readonly("task", &PyPolicy::task);
}
