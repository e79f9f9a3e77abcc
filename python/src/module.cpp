// apes._apes: the C++ environments seen from Python with Gymnasium's interface (docs/python.md).
//
//   env = apes.CorridorMaze(task="sparse-2")
//   obs, info = env.reset(seed=0)
//   obs, reward, terminated, truncated, info = env.step(action)
//   env.expert_action()
//
// (apes.Stack(task=..., **settings) and apes.Pendulum() alike; Stack when the build has Bullet)
// and a vectorised variant (apes.VectorCorridorMaze(n, task, seed)) whose step() takes an (n, d)
// array and steps every environment in C++ with the GIL released, resetting an environment in
// the step that ends its episode (info["final_observation"] holds the last observation), as
// Gymnasium's vector environments of version 0.29 do. The pure-Python package (apes/__init__.py)
// adds the spaces and the registration with Gymnasium when it is importable. A trained stage-2
// policy (apes.load_policy) is methods::TrainedPolicy, the library's own loader.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <array>
#include <cstdint>
#include <memory>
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
#include "apes/io/corridor_settings.hpp"
#include "apes/io/json_file.hpp"
#include "apes/methods/trained.hpp"
#include "apes/paper/presets.hpp"
#ifdef APES_PYTHON_STACK
#include "apes/stack.hpp"
#endif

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

/// E on the task called `task`: a transfer task, or a source task by its name.
template <class E>
typename E::Task task_of(const std::string& task, const char* label) {
  for (std::string_view n : E::transfer_task_names())
    if (n == task) return E::transfer_task(task);
  for (const auto& t : E::source_tasks())
    if (E::task_name(t) == task) return t;
  std::string valid;
  for (std::string_view n : E::transfer_task_names())
    valid += (valid.empty() ? "" : ", ") + std::string(n);
  throw py::value_error("unknown task '" + task + "' for " + label + "; valid tasks: " + valid +
                        " and the source tasks (" + E::task_name(E::source_tasks()[0]) + ", ...)");
}

/// The environment a run was made with (run.json's env_settings; E's defaults without them).
template <class E>
E environment_of(const apes::methods::Stage2Run&) {
  return E();
}

template <>
Corridor environment_of<Corridor>(const apes::methods::Stage2Run& run) {
  return Corridor(Corridor::source_tasks()[0],
                  apes::io::corridor_config_from_json(run.info, run.dir));
}

/// CorridorMaze's settings from keyword arguments (apes/io/corridor_settings.hpp), checked.
apes::CorridorMazeConfig corridor_config(const py::kwargs& settings) {
  apes::CorridorMazeConfig c{};
  for (const auto& [key, value] : settings) {
    const std::string name = py::str(key);
    if (auto problem = apes::io::set_corridor_setting(c, name, py::str(value)))
      throw py::value_error("CorridorMaze: " + *problem);
  }
  return c;
}

#ifdef APES_PYTHON_STACK
using apes::stack::Stack;

/// Stack's settings from keyword arguments (apes/stack/settings.hpp), checked.
apes::stack::StackConfig stack_config(const py::kwargs& settings) {
  apes::stack::StackConfig c{};
  for (const auto& [key, value] : settings) {
    const std::string name = py::str(key);
    const apes::stack::Setting* s = apes::stack::find_setting(name);
    if (s == nullptr)
      throw py::value_error("Stack has no setting '" + name +
                            "'; valid settings: " + apes::stack::setting_names());
    if (auto problem = apes::stack::set(c, *s, value.cast<double>()))
      throw py::value_error("Stack: " + *problem);
  }
  return c;
}

template <>
Stack environment_of<Stack>(const apes::methods::Stage2Run& run) {
  return Stack(apes::stack::config_from_json(run.info, run.dir));
}
#endif

/// A trained stage-2 policy of a run on E (methods::load_policy), acting from an observation
/// history as the trainer acts (Stage2::action), one history or a batch of them.
template <class E, std::size_t D>
class PyPolicy {
 public:
  PyPolicy(const std::string& run_dir, const std::string& from_dir, const std::string& env) {
    namespace m = apes::methods;
    const m::Stage2Run run = m::Stage2Run::read(run_dir, env, from_dir);
    policy_ = m::load_policy<E, D>(run, env, environment_of<E>(run),
                                   "give where it is now: load_policy(run, from_=BCDIR)");
    // The task's features and id, as every episode of the run's task carries them.
    apes::Rng rng(0);
    policy_->begin_episode(proto_, rng);
  }

  /// The action after `observations` (t + 1 rows) and `actions` (t rows), or a batch of such
  /// histories ((n, t + 1, obs) and (n, t, d): history i acts from Rng(seed, i)).
  Array act(const Array& observations, const Array& actions, bool deterministic,
            std::uint64_t seed) {
    const bool batch = observations.ndim() == 3;
    const py::ssize_t n = batch ? observations.shape(0) : 1;
    const py::ssize_t d = static_cast<py::ssize_t>(E::action_dim);
    if (batch && (actions.ndim() != 3 || actions.shape(0) != n))
      throw py::value_error("a batch of histories needs actions of shape (n, t, " +
                            std::to_string(d) + ") with n = " + std::to_string(n));
    std::vector<apes::data::Episode<E>> eps(static_cast<std::size_t>(n), proto_);
    for (py::ssize_t i = 0; i < n; ++i)
      fill(eps[std::size_t(i)], observations, actions, batch ? i : -1);
    Array out = batch ? Array({n, d}) : Array(d);
    Real* p = out.mutable_data();
    {
      py::gil_scoped_release release;
      for (py::ssize_t i = 0; i < n; ++i) {
        apes::Rng rng(seed, static_cast<std::uint64_t>(i));
        const auto a = policy_->action(eps[std::size_t(i)], deterministic, rng);
        std::copy(a.begin(), a.end(), p + i * d);
      }
    }
    return out;
  }

  /// The run's final evaluation again (as result.json reports it), or `episodes` episodes of it.
  py::dict evaluate(std::optional<std::int64_t> episodes) {
    if (episodes && *episodes < 1) throw py::value_error("episodes must be at least 1");
    apes::ReturnStats s;
    {
      py::gil_scoped_release release;
      s = policy_->final_evaluation(episodes);
    }
    py::dict r;
    r["return_mean"] = s.mean();
    r["return_std"] = s.stddev();
    r["success_rate"] = s.success_rate();
    r["eval_episodes"] = s.episodes();
    return r;
  }

  std::string method() const { return policy_->method(); }
  std::string task() const { return policy_->config().task; }
  bool deterministic() const { return policy_->config().eval_deterministic; }

 private:
  void fill(apes::data::Episode<E>& ep, const Array& obs, const Array& act, py::ssize_t b) const {
    const auto d = static_cast<py::ssize_t>(E::action_dim);
    const auto o = static_cast<py::ssize_t>(E::obs_dim);
    const py::ssize_t k = b < 0 ? 0 : 1;  // the axis after the batch's
    if (obs.ndim() != 2 + k || obs.shape(1 + k) != o || obs.shape(k) < 1)
      throw py::value_error(std::string("observations must have shape (") + (k ? "n, " : "") +
                            "t + 1, " + std::to_string(o) + ")");
    if (act.ndim() != 2 + k || act.shape(1 + k) != d || act.shape(k) != obs.shape(k) - 1)
      throw py::value_error(std::string("actions must have shape (") + (k ? "n, " : "") + "t, " +
                            std::to_string(d) + "): one fewer row than the observations");
    const Real* po = obs.data() + (k ? b * obs.shape(1) * o : 0);
    const Real* pa = act.data() + (k ? b * act.shape(1) * d : 0);
    ep.observations.assign(std::size_t(obs.shape(k)), {});
    ep.actions.assign(std::size_t(act.shape(k)), {});
    for (std::size_t i = 0; i < ep.observations.size(); ++i)
      std::copy(po + i * o, po + (i + 1) * o, ep.observations[i].begin());
    for (std::size_t i = 0; i < ep.actions.size(); ++i)
      std::copy(pa + i * d, pa + (i + 1) * d, ep.actions[i].begin());
  }

  std::unique_ptr<apes::methods::TrainedPolicy<E>> policy_;
  apes::data::Episode<E> proto_;
};

template <class E, std::size_t D>
void bind_policy(py::module_& m, const char* name, const char* env, const char* doc) {
  using P = PyPolicy<E, D>;
  const std::string env_name = env;
  py::class_<P>(m, name, doc)
      .def(py::init([env_name](const std::string& run_dir, const std::string& from_dir) {
             return std::make_unique<P>(run_dir, from_dir, env_name);
           }),
           py::arg("run_dir"), py::arg("from_dir") = "")
      .def("act", &P::act, py::arg("observations"), py::arg("actions"), py::kw_only(),
           py::arg("deterministic") = false, py::arg("seed") = 0,
           "The action after an observation history (t + 1, obs) and the actions taken (t, d); "
           "or a batch of histories (n, t + 1, obs), (n, t, d) giving (n, d).")
      .def("evaluate", &P::evaluate, py::arg("episodes") = py::none(),
           "The run's final evaluation again: return_mean, return_std, success_rate, "
           "eval_episodes as result.json reports them.")
      .def_property_readonly("method", &P::method)
      .def_property_readonly("task", &P::task)
      .def_property_readonly("deterministic", &P::deterministic,
                             "Whether the run evaluated with argmax z and mean actions.");
}

template <class E, class Cls>
void boxes(Cls& c) {
  c.def_property_readonly_static("observation_box", [](py::object) {
     return box<E>(E::obs_dim);
   }).def_property_readonly_static("action_box", [](py::object) {
    return box<E>(E::action_dim, &E::action_low, &E::action_high);
  });
}

template <class E>
auto bind_vector(py::module_& m, const char* name, const char* doc) {
  return py::class_<PyVectorEnv<E>>(m, name, doc)
      .def("reset", &PyVectorEnv<E>::reset, py::kw_only(), py::arg("seed") = py::none())
      .def("step", &PyVectorEnv<E>::step, py::arg("actions"))
      .def("expert_actions", &PyVectorEnv<E>::expert_actions)
      .def_property_readonly("num_envs", &PyVectorEnv<E>::size);
}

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

  auto cm = py::class_<PyEnv<Corridor>>(
      m, "CorridorMaze",
      "CorridorMaze (appendix C.1): 5 corridors of length 6. Keyword arguments set its settings: "
      "otherwise='hallway' (the default, the paper's literal \"0, otherwise\") or 'stay', w=0.9.");
  cm.def(py::init([](const std::string& task, const py::kwargs& settings) {
           return PyEnv<Corridor>(
               Corridor(task_of<Corridor>(task, "CorridorMaze"), corridor_config(settings)));
         }),
         py::kw_only(), py::arg("task") = "sparse-2");
  common<Corridor>(cm);
  boxes<Corridor>(cm);
  constexpr auto tasks = Corridor::transfer_task_names();
  m.attr("CORRIDOR_TRANSFER_TASKS") = std::vector<std::string>(tasks.begin(), tasks.end());

  auto pe = py::class_<PyEnv<apes::Pendulum>>(
      m, "Pendulum", "Gymnasium's Pendulum-v1 dynamics, actions in [-1, 1].");
  pe.def(py::init([] { return PyEnv<apes::Pendulum>(apes::Pendulum()); }));
  common<apes::Pendulum>(pe);
  boxes<apes::Pendulum>(pe);

  bind_vector<Corridor>(m, "VectorCorridorMaze", "n CorridorMazes stepped together in C++.")
      .def(py::init([](std::size_t n, const std::string& task, std::uint64_t seed,
                       const py::kwargs& settings) {
             return PyVectorEnv<Corridor>(
                 n, Corridor(task_of<Corridor>(task, "CorridorMaze"), corridor_config(settings)),
                 seed);
           }),
           py::arg("n"), py::kw_only(), py::arg("task") = "sparse-2", py::arg("seed") = 0);
  bind_policy<Corridor, apes::paper::kCorridorDepth>(
      m, "CorridorPolicy", "corridor", "A trained stage-2 policy of a CorridorMaze run.");

#ifdef APES_PYTHON_STACK
  m.attr("HAS_STACK") = true;
  auto st = py::class_<PyEnv<Stack>>(
      m, "Stack",
      "Stack (appendix C.2): a Panda-like arm stacking four blocks in Bullet. Keyword "
      "arguments set the domain's settings (expert_noise, friction, ...).");
  st.def(py::init([](const std::string& task, const py::kwargs& settings) {
           return PyEnv<Stack>(Stack(task_of<Stack>(task, "Stack"), stack_config(settings)));
         }),
         py::kw_only(), py::arg("task") = "blocks-4");
  common<Stack>(st);
  boxes<Stack>(st);
  st.def_property_readonly(
      "success", [](PyEnv<Stack>& e) { return e.env().success(); },
      "Whether every block of the task's order is on the stack.");
  constexpr auto stack_tasks = Stack::transfer_task_names();
  m.attr("STACK_TRANSFER_TASKS") = std::vector<std::string>(stack_tasks.begin(), stack_tasks.end());
  std::vector<std::string> sources;
  for (const auto& t : Stack::source_tasks()) sources.push_back(Stack::task_name(t));
  m.attr("STACK_SOURCE_TASKS") = sources;
  bind_vector<Stack>(m, "VectorStack", "n Stacks stepped together in C++ (GIL released).")
      .def(py::init([](std::size_t n, const std::string& task, std::uint64_t seed,
                       const py::kwargs& settings) {
             return PyVectorEnv<Stack>(
                 n, Stack(task_of<Stack>(task, "Stack"), stack_config(settings)), seed);
           }),
           py::arg("n"), py::kw_only(), py::arg("task") = "blocks-4", py::arg("seed") = 0);
  bind_policy<Stack, apes::paper::kStackDepth>(m, "StackPolicy", "stack",
                                               "A trained stage-2 policy of a Stack run.");
#else
  m.attr("HAS_STACK") = false;
#endif
}
