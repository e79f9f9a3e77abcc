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
#include "apes/env/corridor_maze.hpp"
#include "apes/env/pendulum.hpp"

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
}
