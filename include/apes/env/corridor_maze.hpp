// apes::CorridorMaze: the paper's controlled domain (appendix C.1), usable in constant
// expressions (a static_assert can run an expert episode).
//
// c corridors of length l meet in a hallway. The observation is s in {0..l}^c: at most one
// component is non-zero, the depth of the agent in its corridor (s = 0 is the hallway). The
// action is one scalar a in [0, 1]. A task is an ordering of corridors; a corridor is done when
// the agent reaches its end (a half cycle) and comes back to the hallway (a full cycle).
//
// Our reading of appendix C.1 (DESIGN.md, docs/environments.md):
// - Corridor j owns the action slice [j/c, (j+1)/c). Let u = c*a - j in [0, 1) be the position
//   inside the slice. u in [0, w/2] moves one step deeper (psi_inc: a in [j/c, (j + w/2)/c]);
//   u in [1 - w/2, 1] moves one step back (psi_dec, read as a in [(j + 1 - w/2)/c, (j+1)/c];
//   the paper's printed upper bound (2j - w/2)/c is a typo).
// - "0, otherwise", literally (the default since issue 29's screen, docs/fidelity.md section 6):
//   in a corridor, an action in neither of its two bins (the gap between them, or another
//   corridor's slice) sets the depth to 0, back in the hallway. The reward rules are the state's:
//   a return to the hallway after the corridor's end is its full cycle, however it came about.
//   CorridorMazeConfig::otherwise = stay is our former reading ("no move": such an action leaves
//   the state unchanged), with which every run before 2026-12-25 was made.
// - In the hallway the deeper-bin of any corridor enters it (the paper runs f for all j); any
//   other action leaves the agent there.
// - Moves are clamped to [0, l].
// - Semi-sparse reward: +1 for each correct half cycle and each correct full cycle. Sparse:
//   +1 once, on the full cycle that completes the ordering. Traversing a corridor that is not
//   the next one of the ordering earns nothing and does not advance the task.
// - Completing the ordering terminates the episode (nothing more can be earned); the horizon
//   truncates it.
#pragma once

#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <string>
#include <string_view>

#include "apes/core/error.hpp"
#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"
#include "apes/env/concepts.hpp"

namespace apes {

enum class CorridorReward : std::uint8_t {
  sparse,       // +1 once, when the whole ordering is done
  semi_sparse,  // +1 per correct half cycle and per correct full cycle
};

/// A CorridorMaze task: an ordering of corridors, a reward type and an episode length.
template <std::size_t C>
struct CorridorTask {
  std::array<std::uint8_t, C> order{};  // the first `length` entries are the ordering
  std::uint8_t length = 0;
  CorridorReward reward = CorridorReward::semi_sparse;
  std::uint16_t horizon = 0;  // episode length (steps until truncation)
  int id = -1;                // position of the task's one-hot, -1 for a task outside the catalogue

  constexpr bool operator==(const CorridorTask&) const = default;
};

/// What an action in none of the agent's corridor bins does in a corridor (appendix C.1's
/// "0, otherwise" in f): `hallway` sets the depth to 0 (the literal reading, the default),
/// `stay` leaves it as it is (our former reading).
enum class CorridorOtherwise : std::uint8_t { stay, hallway };

/// CorridorMaze's run-time parameters. w in (0, 1] is the width of the move bins (appendix C.1:
/// "we set w = 0.9"); smaller w makes exploration harder. `otherwise`: see CorridorOtherwise.
struct CorridorMazeConfig {
  double w = 0.9;
  CorridorOtherwise otherwise = CorridorOtherwise::hallway;
  constexpr bool operator==(const CorridorMazeConfig&) const = default;
};

/// C corridors of length L (paper: c = 5, l = 6). C >= 4 so that semi-sparse-4 exists.
template <std::size_t C = 5, std::size_t L = 6>
class CorridorMaze {
  static_assert(C >= 4 && C <= 255, "CorridorMaze needs 4 to 255 corridors (semi-sparse-4 uses 4)");
  static_assert(L >= 1 && L <= 255, "CorridorMaze corridors have length 1 to 255");

 public:
  static constexpr std::size_t corridors = C;
  static constexpr std::size_t length = L;

  // --- the Environment concept --------------------------------------------------------------
  static constexpr std::size_t obs_dim = C;
  static constexpr std::size_t action_dim = 1;
  using Observation = std::array<Real, obs_dim>;
  using Action = std::array<Real, action_dim>;
  static constexpr Action action_low{0};
  static constexpr Action action_high{1};
  // s is the agent's own position: all of it is proprioceptive (the task id is separate).
  static constexpr std::array<bool, obs_dim> proprioceptive = all_proprioceptive<obs_dim>();
  /// The largest value of each observation dimension (the depth L at a corridor's end), for a
  /// per-dimension input scale before the attention mask (igf::input_scale).
  static constexpr Observation observation_scale = [] {
    Observation o{};
    o.fill(static_cast<Real>(L));
    return o;
  }();

  // --- tasks --------------------------------------------------------------------------------
  using Task = CorridorTask<C>;
  /// Source tasks p_source(K): every ordered pair of distinct corridors (section 4.1).
  static constexpr std::size_t num_source_tasks = C * (C - 1);
  static constexpr std::size_t num_transfer_tasks = 2;
  /// The one-hot covers the catalogue: the source tasks, then sparse-2, then semi-sparse-4.
  static constexpr std::size_t task_dim = num_source_tasks + num_transfer_tasks;
  /// Episode lengths (appendix D tables: 24 for stage 1, 30 for sparse-2, 60 for semi-sparse-4
  /// with l = 6); written as multiples of l so that other lengths keep the same slack.
  static constexpr std::size_t source_horizon = 4 * L;
  static constexpr std::size_t sparse_2_horizon = 5 * L;
  static constexpr std::size_t semi_sparse_4_horizon = 10 * L;

  /// The source tasks, in one-hot order: (0,1), (0,2), ..., (C-1,C-2). Semi-sparse reward
  /// (stage 1 clones the expert and ignores rewards, eq. 4 sets r_k = 0; the reward is for
  /// monitoring), episode length 24.
  static constexpr std::array<Task, num_source_tasks> source_tasks() {
    std::array<Task, num_source_tasks> tasks{};
    std::size_t n = 0;
    for (std::size_t i = 0; i < C; ++i)
      for (std::size_t j = 0; j < C; ++j) {
        if (i == j) continue;
        Task& t = tasks[n];
        t.order[0] = static_cast<std::uint8_t>(i);
        t.order[1] = static_cast<std::uint8_t>(j);
        t.length = 2;
        t.reward = CorridorReward::semi_sparse;
        t.horizon = static_cast<std::uint16_t>(source_horizon);
        t.id = static_cast<int>(n);
        ++n;
      }
    return tasks;
  }

  static constexpr std::array<std::string_view, num_transfer_tasks> transfer_task_names() {
    return {"sparse-2", "semi-sparse-4"};
  }

  /// A named transfer task (p_trans(K)). The paper's figures 8 and 9 name the orderings
  /// (blue, orange) and (blue, orange, green, red): corridors (0, 1) and (0, 1, 2, 3).
  /// - sparse-2: corridors 0 then 1, sparse reward, 30 steps;
  /// - semi-sparse-4: corridors 0, 1, 2, 3, semi-sparse reward, 60 steps.
  static constexpr Task transfer_task(std::string_view name) {
    if (name == "sparse-2") {
      Task t{};
      t.order[0] = 0;
      t.order[1] = 1;
      t.length = 2;
      t.reward = CorridorReward::sparse;
      t.horizon = static_cast<std::uint16_t>(sparse_2_horizon);
      t.id = static_cast<int>(num_source_tasks);
      return t;
    }
    if (name == "semi-sparse-4") {
      Task t{};
      for (std::size_t i = 0; i < 4; ++i) t.order[i] = static_cast<std::uint8_t>(i);
      t.length = 4;
      t.reward = CorridorReward::semi_sparse;
      t.horizon = static_cast<std::uint16_t>(semi_sparse_4_horizon);
      t.id = static_cast<int>(num_source_tasks + 1);
      return t;
    }
    throw Error("unknown CorridorMaze task '" + std::string(name) +
                    "'; valid transfer tasks: sparse-2, semi-sparse-4",
                "CorridorMaze::transfer_task");
  }

  /// A task of your own: an ordering of corridors (each < C, at most C of them), a reward type
  /// and an episode length. If it equals a catalogue task it gets that task's one-hot,
  /// otherwise its one-hot is all zeros.
  static constexpr Task make_task(std::initializer_list<int> order, CorridorReward reward,
                                  std::size_t horizon) {
    if (order.size() == 0 || order.size() > C)
      throw Error(
          std::string("a CorridorMaze task orders 1 to ") + std::to_string(C) + " corridors",
          "CorridorMaze::make_task");
    if (horizon == 0 || horizon > 65535)
      throw Error("a CorridorMaze task needs a horizon in [1, 65535]", "CorridorMaze::make_task");
    Task t{};
    std::size_t n = 0;
    for (int j : order) {
      if (j < 0 || static_cast<std::size_t>(j) >= C)
        throw Error(std::string("corridor ") + std::to_string(j) + " does not exist (there are " +
                        std::to_string(C) + ")",
                    "CorridorMaze::make_task");
      t.order[n++] = static_cast<std::uint8_t>(j);
    }
    t.length = static_cast<std::uint8_t>(n);
    t.reward = reward;
    t.horizon = static_cast<std::uint16_t>(horizon);
    t.id = -1;
    for (const Task& s : source_tasks())
      if (same_content(s, t)) t.id = s.id;
    for (std::string_view name : transfer_task_names()) {
      const Task s = transfer_task(name);
      if (same_content(s, t)) t.id = s.id;
    }
    return t;
  }

  /// A readable name: "sparse-2", "source-3-1", or "order-2-0-4/semi-sparse/40".
  static std::string task_name(const Task& t) {
    for (std::string_view name : transfer_task_names())
      if (transfer_task(name) == t) return std::string(name);
    std::string s;
    if (t.id >= 0 && t.id < static_cast<int>(num_source_tasks)) {
      s = "source";
    } else {
      s = "order";
    }
    for (std::size_t i = 0; i < t.length; ++i) {
      s += '-';
      s += std::to_string(t.order[i]);
    }
    if (s.starts_with("order")) {
      s += t.reward == CorridorReward::sparse ? "/sparse/" : "/semi-sparse/";
      s += std::to_string(t.horizon);
    }
    return s;
  }

  // --- construction and state ---------------------------------------------------------------
  constexpr CorridorMaze() : CorridorMaze(source_tasks()[0]) {}
  constexpr explicit CorridorMaze(const Task& task, CorridorMazeConfig config = {}) {
    if (!(config.w > 0 && config.w <= 1))
      throw Error("CorridorMaze needs a bin width w in (0, 1]", "CorridorMazeConfig::w");
    half_w_ = 0.5 * config.w;
    deeper_edge_ = static_cast<Real>(half_w_);
    back_edge_ = static_cast<Real>(1.0 - half_w_);
    w_ = config.w;
    to_hallway_ = config.otherwise == CorridorOtherwise::hallway;
    find_bin_edges();
    set_task(task);
  }

  /// Sets the task and puts the agent back in the hallway at t = 0 (as reset does).
  constexpr void set_task(const Task& task) {
    if (task.length == 0 || task.length > C || task.horizon == 0)
      throw Error("invalid CorridorMaze task (empty ordering or zero horizon)",
                  "CorridorMaze::set_task");
    for (std::size_t i = 0; i < task.length; ++i)
      if (task.order[i] >= C)
        throw Error("invalid CorridorMaze task (corridor out of range)", "CorridorMaze::set_task");
    task_ = task;
    start();
  }
  constexpr const Task& task() const { return task_; }
  constexpr double w() const { return w_; }
  constexpr CorridorMazeConfig config() const {
    return {w_, to_hallway_ ? CorridorOtherwise::hallway : CorridorOtherwise::stay};
  }

  /// The task's one-hot k (zeros for a task outside the catalogue).
  constexpr std::array<Real, task_dim> task_one_hot() const {
    std::array<Real, task_dim> k{};
    if (task_.id >= 0 && static_cast<std::size_t>(task_.id) < task_dim) k[task_.id] = 1;
    return k;
  }

  /// p(s_0) = 0^c: every episode starts in the hallway (the Rng is not used).
  constexpr Observation reset(Rng& /*rng*/) {
    start();
    return observation();
  }

  constexpr std::size_t horizon() const { return task_.horizon; }

  constexpr StepResult<obs_dim> step(const Action& action) {
    if (done_) throw Error("step after the episode ended; call reset first", "CorridorMaze::step");
    const Classified c = classify(action[0]);
    const std::uint32_t before = depth_;
    if (depth_ == 0) {
      // Hallway: any corridor's deeper-bin enters that corridor; everything else stays.
      if (c.deeper) {
        corridor_ = c.corridor;
        depth_ = 1;
      }
    } else if (c.corridor == corridor_ && (c.deeper | c.back)) {
      // In a corridor only its own bins act, clamped to [0, L].
      if (c.deeper && depth_ < L) ++depth_;
      if (c.back) --depth_;
    } else if (to_hallway_ && c.number) {
      depth_ = 0;  // the literal "0, otherwise": back in the hallway
    }
    Real reward = 0;
    // Progress on the corridor the ordering wants next (target_ = C once the ordering is done).
    if (depth_ != before && corridor_ == target_) {
      if (depth_ == L && !half_) {  // half cycle: its end is reached
        half_ = 1;
        if (task_.reward == CorridorReward::semi_sparse) reward += 1;
      } else if (depth_ == 0 && half_) {  // full cycle: back in the hallway, the corridor is done
        half_ = 0;
        ++next_;
        target_ = next_ < task_.length ? task_.order[next_] : static_cast<std::uint32_t>(C);
        if (task_.reward == CorridorReward::semi_sparse) reward += 1;
        if (complete() && task_.reward == CorridorReward::sparse) reward += 1;
      }
    }
    ++t_;
    StepResult<obs_dim> r;
    r.observation = observation();
    r.reward = reward;
    r.terminated = complete();
    r.truncated = t_ >= task_.horizon;
    done_ = r.terminated || r.truncated;
    return r;
  }

  // --- the expert (appendix C.1.1) ----------------------------------------------------------
  /// Samples uniformly inside the bin of the optimal move: into the next corridor of the
  /// ordering, deeper until its end, then back; out of a wrong corridor. Once the ordering is
  /// done it returns an action that changes nothing.
  constexpr Action expert_action(Rng& rng) const {
    // One draw first, then the choice of bin: a single straight path through the generator
    // lets the compiler keep its state in registers across steps.
    const Real u = unit_draw(rng);
    std::size_t j = target_;
    Move move = Move::deeper;
    if (complete()) {
      // Nothing left to do: in the hallway a back-bin does nothing, in corridor j another
      // corridor's bin does nothing.
      j = depth_ == 0 ? 0 : (corridor_ + 1) % C;
      move = depth_ == 0 ? Move::back : Move::deeper;
    } else if (depth_ != 0 && corridor_ != target_) {  // a wrong corridor: leave it
      j = corridor_;
      move = Move::back;
    } else if (depth_ != 0) {  // the right corridor: to its end, then back
      move = half_ ? Move::back : Move::deeper;
    }
    return draw_in_bin(j, move, u);
  }

  // --- inspection ---------------------------------------------------------------------------
  constexpr Observation observation() const {
    // Component-wise selects (no store at a variable index, which a following vector load
    // of the observation could not forward from).
    Observation o{};
    const Real d = static_cast<Real>(depth_);
    for (std::size_t i = 0; i < C; ++i) o[i] = i == corridor_ ? d : Real{0};
    return o;
  }
  constexpr bool in_hallway() const { return depth_ == 0; }
  /// The corridor the agent is in (meaningful when not in the hallway).
  constexpr std::size_t corridor() const { return corridor_; }
  constexpr std::size_t depth() const { return depth_; }
  /// Corridors of the ordering completed so far.
  constexpr std::size_t progress() const { return next_; }
  /// Whether the half cycle of the next corridor is done.
  constexpr bool half_cycle_done() const { return half_ != 0; }
  constexpr std::size_t time() const { return t_; }
  constexpr bool complete() const { return next_ == task_.length; }
  constexpr bool success() const { return complete(); }

  enum class Move : std::uint8_t { deeper, back, none };
  struct Bin {
    std::size_t corridor;
    Move move;
    constexpr bool operator==(const Bin&) const = default;
  };

  /// Which corridor's bin `a` falls in and what it does there. Actions outside [0, 1] are
  /// clipped to it; NaN does nothing. (Evaluated in single precision, like step().)
  constexpr Bin bin(Real a) const {
    const Classified c = classify(a);
    return {c.corridor, c.deeper ? Move::deeper : c.back ? Move::back : Move::none};
  }

  /// A uniform draw inside corridor j's bin for `move` (the expert's sampler): uniform over
  /// the floats a in [lo, hi] with bin(a) == {j, move}, where lo and hi are found once, in
  /// the constructor (so no draw is ever rejected). The gap is empty when w = 1: its "draw" is
  /// then the point between the two bins (which moves deeper).
  constexpr Action sample_in_bin(std::size_t j, Move move, Rng& rng) const {
    return draw_in_bin(j, move, unit_draw(rng));
  }

 private:
  struct Classified {
    unsigned corridor;  // the slice [j/c, (j+1)/c) that a falls in
    unsigned deeper;    // 1 if a is in its deeper-bin
    unsigned back;      // 1 if a is in its back-bin
    unsigned number;    // 0 for NaN (which does nothing under either reading)
  };
  // u = c*a - j in [0, 1] is the position inside corridor j's slice: u <= w/2 is the
  // deeper-bin, u >= 1 - w/2 the back-bin (deeper wins if they touch, w = 1). Branch-free:
  // two selects become minss / maxss.
  constexpr Classified classify(Real a) const {
    const unsigned number = a == a;          // NaN does nothing
    Real x = a < kBelowOne ? a : kBelowOne;  // a = 1 is the top of the last slice
    x = x > Real{0} ? x : Real{0};
    const Real y = x * static_cast<Real>(C);      // in [0, C)
    const unsigned j = static_cast<unsigned>(y);  // y >= 0: truncation is floor
    const Real u = y - static_cast<Real>(j);      // position inside corridor j's slice
    const unsigned deeper = number & (u <= deeper_edge_);
    const unsigned back = number & (u >= back_edge_) & (deeper ^ 1u);
    return {j, deeper, back, number};
  }
  // The largest float below 1.
  static constexpr Real kBelowOne = 1.0f - 0x1.0p-24f;

  struct Edges {
    Real lo = 0;
    Real hi = 0;
  };

  // For each corridor's three bins, the smallest and largest float in [0, 1] that bin()
  // classifies into it. Floats of one bin are contiguous, and the nominal edges (j/c,
  // (j + w/2)/c, ...) rounded to float are within a few floats of the true ones.
  constexpr void find_bin_edges() {
    auto up = [](Real x) { return std::bit_cast<Real>(std::bit_cast<std::uint32_t>(x) + 1u); };
    auto down = [](Real x) {
      return x > 0 ? std::bit_cast<Real>(std::bit_cast<std::uint32_t>(x) - 1u) : Real{0};
    };
    for (std::size_t j = 0; j < C; ++j)
      for (std::size_t m = 0; m < 3; ++m) {
        const Move move = static_cast<Move>(m);
        const Bin want{j, move};
        const double jd = static_cast<double>(j), cd = static_cast<double>(C);
        double lo = jd / cd, hi = (jd + half_w_) / cd;  // deeper
        if (move == Move::back) {
          lo = (jd + 1.0 - half_w_) / cd;
          hi = (jd + 1.0) / cd;
        } else if (move == Move::none) {
          lo = (jd + half_w_) / cd;
          hi = (jd + 1.0 - half_w_) / cd;
        }
        Edges e;
        bool found_lo = false, found_hi = false;
        Real a = static_cast<Real>(lo);
        for (int k = 0; k < 8; ++k) a = down(a);
        for (int k = 0; k < 24 && a <= Real{1}; ++k, a = up(a))
          if (bin(a) == want) {
            e.lo = a;
            found_lo = true;
            break;
          }
        Real b = static_cast<Real>(hi) < Real{1} ? static_cast<Real>(hi) : Real{1};
        for (int k = 0; k < 8 && b < Real{1}; ++k) b = up(b);
        for (int k = 0; k < 24 && b >= Real{0}; ++k, b = down(b))
          if (bin(b) == want) {
            e.hi = b;
            found_hi = true;
            break;
          }
        if (!found_lo || !found_hi) {  // an empty bin (the gap when w = 1): its position
          e.lo = static_cast<Real>(lo);
          e.hi = e.lo;
        }
        edges_[j * 3 + m] = e;
      }
  }

  static constexpr bool same_content(const Task& a, const Task& b) {
    if (a.length != b.length || a.reward != b.reward || a.horizon != b.horizon) return false;
    for (std::size_t i = 0; i < a.length; ++i)
      if (a.order[i] != b.order[i]) return false;
    return true;
  }

  constexpr void start() {
    corridor_ = 0;
    depth_ = 0;
    next_ = 0;
    half_ = 0;
    target_ = task_.order[0];
    t_ = 0;
    done_ = 0;
  }

  // Uniform in [0, 1) with 24 random bits (all a float holds).
  static constexpr Real unit_draw(Rng& rng) {
    return static_cast<Real>(rng.next() >> 40) * 0x1.0p-24f;
  }

  constexpr Action draw_in_bin(std::size_t j, Move move, Real u) const {
    const Edges& e = edges_[j * 3 + static_cast<std::size_t>(move)];
    Real a = e.lo + (e.hi - e.lo) * u;
    a = a < e.hi ? a : e.hi;  // rounding may step one float past an edge
    a = a > e.lo ? a : e.lo;
    return {a};
  }

  Task task_{};
  double w_ = 0.9;
  double half_w_ = 0.45;
  Real deeper_edge_ = 0.45f;  // w/2 in slice units
  Real back_edge_ = 0.55f;    // 1 - w/2
  // The state is held in 32-bit words: unsigned char fields may alias anything (the Rng's
  // words included), which forced a reload of every field after every store.
  std::uint32_t t_ = 0;
  std::uint32_t corridor_ = 0;
  std::uint32_t depth_ = 0;
  std::uint32_t next_ = 0;
  std::uint32_t target_ = 0;  // the corridor the ordering wants next, C when it is done
  std::uint32_t half_ = 0;    // 1 once the half cycle of the target corridor is done
  std::uint32_t done_ = 0;
  std::uint32_t to_hallway_ = 0;      // CorridorOtherwise::hallway
  std::array<Edges, 3 * C> edges_{};  // the expert's sampling ranges, by corridor and move
};

static_assert(ExpertEnvironment<CorridorMaze<>> && TaskEnvironment<CorridorMaze<>> &&
              HasSuccess<CorridorMaze<>>);

}  // namespace apes
