// apes::stack::Stack: the paper's robot-arm block-stacking domain (section 5.1, appendix C.2),
// simulated in Bullet with a Panda-like arm instead of MuJoCo's Fetch.
//
// Observation (29 dims, no velocities, appendix C.2 item 6): TCP position (3) and the two finger
// positions (2) — the proprioceptive part (appendix D.1) — then the four block positions (12) and
// the block positions relative to the TCP (12). Action (4): TCP displacement (dx, dy, dz) in
// [-1, 1] (0.05 m per unit) and the gripper (positive opens, negative closes).
// Reward: +1 each time the next block of the task's order comes to rest on the stack (on the pad
// for the first block, on the previous one after): within the tube, at its level's height
// (within 1.5 cm), slower than 5 cm/s and touching neither finger. Completing the order terminates.
// Tasks: source = every ordered pair (i, j) with i heavier than j, i.e. i < j (6 tasks, 35
// steps); transfer "blocks-4" = 0, 1, 2, 3 (65 steps).
//
// Every reset builds a fresh Bullet world (the start state is fixed, as in the paper), so an
// episode depends only on the actions taken: same seed, same trajectory, bit for bit. Copying a
// Stack copies its task and configuration and starts the copy at the initial state.
//
// The expert (appendix C.2, "Expert Setup") runs the paper's six segments per block with the
// calibrated fixes of DESIGN.md; see expert_action().
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "apes/core/error.hpp"
#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"
#include "apes/env/concepts.hpp"
#include "apes/stack/failure.hpp"
#include "apes/stack/scene.hpp"

namespace apes::stack {

/// A Stack task: the order in which blocks go on the pad, and an episode length.
struct StackTask {
  std::array<std::uint8_t, kBlocks> order{};
  std::uint8_t length = 0;
  std::uint16_t horizon = 0;
  int id = -1;  // position of the one-hot; -1 outside the catalogue

  constexpr bool operator==(const StackTask&) const = default;
};

/// The expert's segment of the current block (appendix C.2's six segments).
enum class ExpertSegment : std::uint8_t { above, lower, close, raise, over_pad, release, done };

class Stack {
 public:
  // --- the Environment concept --------------------------------------------------------------
  static constexpr std::size_t obs_dim = 5 + 3 * kBlocks + 3 * kBlocks;
  static constexpr std::size_t action_dim = 4;
  using Observation = std::array<Real, obs_dim>;
  using Action = std::array<Real, action_dim>;
  static constexpr Action action_low{-1, -1, -1, -1};
  static constexpr Action action_high{1, 1, 1, 1};
  static constexpr std::array<bool, obs_dim> proprioceptive = [] {
    std::array<bool, obs_dim> m{};
    for (std::size_t i = 0; i < 5; ++i) m[i] = true;  // TCP position and finger state
    return m;
  }();

  // --- tasks --------------------------------------------------------------------------------
  using Task = StackTask;
  static constexpr std::size_t num_source_tasks = 6;
  static constexpr std::size_t task_dim = num_source_tasks + 1;
  static constexpr std::size_t source_horizon = 35;
  static constexpr std::size_t blocks_4_horizon = 65;

  /// Every ordered pair with the heavier block below: (0,1), (0,2), (0,3), (1,2), (1,3), (2,3).
  static constexpr std::array<Task, num_source_tasks> source_tasks() {
    std::array<Task, num_source_tasks> t{};
    std::size_t n = 0;
    for (int i = 0; i < kBlocks; ++i)
      for (int j = i + 1; j < kBlocks; ++j) {
        t[n].order[0] = static_cast<std::uint8_t>(i);
        t[n].order[1] = static_cast<std::uint8_t>(j);
        t[n].length = 2;
        t[n].horizon = static_cast<std::uint16_t>(source_horizon);
        t[n].id = static_cast<int>(n);
        ++n;
      }
    return t;
  }
  static constexpr std::array<std::string_view, 1> transfer_task_names() { return {"blocks-4"}; }
  static constexpr Task transfer_task(std::string_view name) {
    if (name == "blocks-4") {
      Task t{};
      for (int i = 0; i < kBlocks; ++i)
        t.order[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(i);
      t.length = kBlocks;
      t.horizon = static_cast<std::uint16_t>(blocks_4_horizon);
      t.id = static_cast<int>(num_source_tasks);
      return t;
    }
    throw Error("unknown Stack task '" + std::string(name) + "'; valid transfer tasks: blocks-4",
                "Stack::transfer_task");
  }
  static std::string task_name(const Task& t) {
    if (t == transfer_task("blocks-4")) return "blocks-4";
    std::string s = t.id >= 0 ? "source" : "order";
    for (std::size_t i = 0; i < t.length; ++i) {
      s += '-';
      s += static_cast<char>('0' + t.order[i]);  // block indices are single digits
    }
    return s;
  }

  // --- construction -------------------------------------------------------------------------
  Stack() : Stack(source_tasks()[0]) {}
  /// On the first source task with these settings: the trainers and the commands set the task
  /// they need (a run's settings come back through stack::config_from_json).
  explicit Stack(const StackConfig& config) : Stack(source_tasks()[0], config) {}
  explicit Stack(const Task& task, StackConfig config = {}) : config_(config) { set_task(task); }
  Stack(const Stack& o) : Stack(o.task_, o.config_) {}
  Stack& operator=(const Stack& o) {
    if (this != &o) {
      config_ = o.config_;
      set_task(o.task_);
    }
    return *this;
  }
  Stack(Stack&&) noexcept = default;
  Stack& operator=(Stack&&) noexcept = default;

  /// Sets the task and restarts the episode at the initial state.
  void set_task(const Task& task) {
    if (task.length == 0 || task.length > kBlocks || task.horizon == 0)
      throw Error("invalid Stack task (empty order or zero horizon)", "Stack::set_task");
    for (std::size_t i = 0; i < task.length; ++i)
      if (task.order[i] >= kBlocks)
        throw Error("invalid Stack task (block out of range)", "Stack::set_task");
    task_ = task;
    start();
  }
  const Task& task() const { return task_; }
  const StackConfig& config() const { return config_; }
  std::array<Real, task_dim> task_one_hot() const {
    std::array<Real, task_dim> k{};
    if (task_.id >= 0 && static_cast<std::size_t>(task_.id) < task_dim)
      k[static_cast<std::size_t>(task_.id)] = 1;
    return k;
  }

  /// The start state is fixed (appendix C.2: no randomised spawn); the Rng is not used.
  Observation reset(Rng& /*rng*/) {
    start();
    return observation();
  }
  std::size_t horizon() const { return task_.horizon; }

  StepResult<obs_dim> step(const Action& a) {
    if (done_) throw Error("step after the episode ended; call reset first", "Stack::step");
    scene_->step(a[0], a[1], a[2], a[3]);
    const ExpertSegment acted = segment_;
    Real reward = 0;
    if (progress_ < task_.length && on_stack(task_.order[progress_], static_cast<int>(progress_))) {
      ++progress_;
      reward = 1;
    }
    ++t_;
    monitor_.observe(*scene_, task_.order, progress_, t_, static_cast<double>(a[3]),
                     static_cast<int>(acted));
    update_expert();
    StepResult<obs_dim> r;
    r.observation = observation();
    r.reward = reward;
    r.terminated = success();
    r.truncated = t_ >= task_.horizon;
    done_ = r.terminated || r.truncated;
    return r;
  }

  bool success() const { return progress_ == task_.length; }
  /// The episode's outcome so far (failure.hpp): none after a success, else the first adverse
  /// event, or timed_out without one. Meaningful once the episode has ended.
  Failure failure() const { return success() ? Failure::none : monitor_.cause_of_failure(); }
  std::string_view failure_cause() const { return failure_name(failure()); }
  static constexpr auto failure_causes() { return kFailureNames; }
  /// Every adverse event of the episode so far, also those it recovered from.
  const std::vector<FailureEvent>& failure_events() const { return monitor_.events(); }
  std::size_t progress() const { return progress_; }
  std::size_t time() const { return t_; }
  Scene& scene() { return *scene_; }
  const Scene& scene() const { return *scene_; }

  Observation observation() const {
    Observation o{};
    const btVector3 g = scene_->tcp();
    const auto f = scene_->fingers();
    o[0] = static_cast<Real>(g.x());
    o[1] = static_cast<Real>(g.y());
    o[2] = static_cast<Real>(g.z());
    o[3] = static_cast<Real>(f[0]);
    o[4] = static_cast<Real>(f[1]);
    for (int i = 0; i < kBlocks; ++i) {
      const btVector3 p = scene_->block_position(i);
      for (int c = 0; c < 3; ++c) {
        o[static_cast<std::size_t>(5 + 3 * i + c)] = static_cast<Real>(p[c]);
        o[static_cast<std::size_t>(5 + 3 * kBlocks + 3 * i + c)] = static_cast<Real>(p[c] - g[c]);
      }
    }
    return o;
  }

  /// Whether block b rests at stack level `level` (0 = on the pad).
  bool on_stack(int b, int level) const {
    const btRigidBody& body = scene_->block(b);
    const btVector3 p = body.getCenterOfMassPosition();
    const double inside = config_.tube_inner_half - kBlockHalf + 0.005;
    const double z = kBlockHalf * (1 + 2 * level);
    return std::abs(p.x() - kPad.x()) < inside && std::abs(p.y() - kPad.y()) < inside &&
           std::abs(p.z() - z) < 0.015 && body.getLinearVelocity().length() < 0.05 &&
           !scene_->block_touches_fingers(b);
  }

  // --- the expert (appendix C.2, "Expert Setup") --------------------------------------------
  // Six segments per block: 1) above the block at the carry height (0.235 m), gripper open;
  // 2) lower to the grip height, 1 cm below the block's centre (it held better than the paper's
  // 5 mm above it), starting on the last step of 1; 3) close until the fingers stop on the block
  // (this step also finishes the last 2 cm of the descent); 4) raise, 5) over the pad at the
  // carry height, begun once the TCP is 10 cm up; the block's xy is judged (within
  // over_pad_tolerance, 12 mm, at most 60 steps) and the TCP must be 2.5 cm above the tube's top;
  // 6) open until the block is 4 cm below the grip and slower than 0.1 m/s, or already clear of
  // the fingertips (the paper's "within 14 cm of the pad" never ends for the 4th block). A block
  // lost on the way sends the expert back to 1. Along every step of 1, 2 and 5 the planned
  // straight path is checked against the tube (path_clear): going to a block, the open fingers
  // descend only where they clear the rim; carrying, the block moves towards the pad only as far
  // as it clears the rim. Without that check a noisy step dragged the block over the rim, which
  // tipped it in the grasp (it landed tilted, or on the rim), and open fingers caught on a wall.
  // The overlaps fit four blocks into 65 steps (56 without noise). Motion actions are
  // clip(21 (target - TCP) + noise) — the paper's gain of 21 on the displacement, clipped after
  // Gaussian noise (std expert_noise) on the three motion dimensions; the gripper gets no noise.
  static constexpr double kCarry = kStartHeight;
  static constexpr double kGripBelow = 0.01;
  // The release needs the TCP at least this far above the tube's top (0.225 m, 1 cm under the
  // carry height): the open fingers' bottom (1 cm below the TCP) then clears it by 1.5 cm. The
  // block is over the tube's opening by then; requiring the carry height within +-1 cm, as
  // before, cost steps whenever the noise lifted the TCP (0.215 m measured slightly worse).
  static constexpr double kReleaseClearance = 0.025;

  Action expert_action(Rng& rng) const {
    const btVector3 g = scene_->tcp();
    btVector3 target = g;
    double grip = 1;
    if (segment_ != ExpertSegment::done) {
      const btVector3 p = scene_->block_position(expert_block());
      switch (segment_) {
        case ExpertSegment::above:
          target = btVector3(p.x(), p.y(), static_cast<btScalar>(kCarry));
          break;
        case ExpertSegment::lower:
          target = btVector3(p.x(), p.y(), p.z() - static_cast<btScalar>(kGripBelow));
          break;
        case ExpertSegment::close:  // the last centimetres of the descent, closing
          target = btVector3(p.x(), p.y(), p.z() - static_cast<btScalar>(kGripBelow));
          grip = -1;
          break;
        case ExpertSegment::raise:
          target = btVector3(g.x(), g.y(), static_cast<btScalar>(kCarry));
          grip = -1;
          break;
        case ExpertSegment::over_pad:
          target = btVector3(kPad.x(), kPad.y(), static_cast<btScalar>(kCarry)) + (g - p);
          target.setZ(static_cast<btScalar>(kCarry));
          grip = -1;
          break;
        case ExpertSegment::release:
        case ExpertSegment::done:
          break;
      }
    }
    // This step's planned TCP displacement (m), at most one step per axis.
    std::array<double, 3> d{};
    for (int c = 0; c < 3; ++c)
      d[static_cast<std::size_t>(c)] = kStep * std::clamp((target[c] - g[c]) / kStep, -1.0, 1.0);
    // Keep the fingers and the carried block off the tube's walls along the step's (straight)
    // path: while going to a block, descend only as far as the open fingers clear the rim; while
    // carrying, move towards the pad only as far as the block clears it (the probe's "keep out
    // until the block will clear the top" let a noisy step drag the block over the rim, which
    // tipped it in the grasp and it landed tilted or on the rim).
    if (segment_ == ExpertSegment::above || segment_ == ExpertSegment::lower) {
      for (int k = 0; k <= 10 && !path_clear(g, d, false); ++k)
        d[2] = std::min(kStep, d[2] + 0.01);  // descend less (or climb)
    } else if (segment_ == ExpertSegment::over_pad) {
      const double dx = d[0], dy = d[1];
      for (int k = 1; k <= 10 && !path_clear(g, d, true); ++k) {
        d[0] = dx * (1 - 0.1 * k);
        d[1] = dy * (1 - 0.1 * k);
      }
    }
    Action a{};
    for (int c = 0; c < 3; ++c) {
      // The paper's P controller: gain expert_gain (21) on the offset in m, clipped only after
      // the noise, so that the noise cannot slow an axis far from its target (clipping first
      // turned a saturated -1 + noise into a mean of -0.92). An axis the path check shortened
      // keeps the shortened displacement. expert_gain 0: the dead-beat d / 0.05, clipped before
      // the noise (the expert before issue 30).
      const double planned = d[static_cast<std::size_t>(c)];
      const double free = kStep * std::clamp((target[c] - g[c]) / kStep, -1.0, 1.0);
      double v = planned == free && config_.expert_gain > 0
                     ? config_.expert_gain * (target[c] - g[c])
                     : planned / kStep;
      v += config_.expert_noise * rng.normal();
      a[static_cast<std::size_t>(c)] = static_cast<Real>(std::clamp(v, -1.0, 1.0));
    }
    a[3] = static_cast<Real>(grip);
    return a;
  }
  ExpertSegment expert_segment() const { return segment_; }

 private:
  int expert_block() const {
    return task_.order[std::min<std::size_t>(expert_k_, task_.length - 1)];
  }

  // Whether moving the TCP from g by d (a straight line, sampled at 10 points) keeps the open
  // fingers (or, when `carrying`, the expert's block and the closed fingers) clear of the tube's
  // walls: wherever a footprint overlaps the walls' ring (3 mm margin), its bottom must be 4 mm
  // above the tube's top. Wider margins (6 mm) cost more steps than they saved (docs/stack.md).
  bool path_clear(const btVector3& g, const std::array<double, 3>& d, bool carrying) const {
    constexpr double margin = 0.003;
    const double outer = config_.tube_inner_half + 0.005, inner = config_.tube_inner_half;
    const double top = config_.tube_height + 0.004;
    const auto f = scene_->fingers();
    const double spread = std::max(f[0], f[1]) + kFingerHalf[1];  // fingers along the world y
    const btVector3 p = scene_->block_position(expert_block());
    auto over_ring = [&](double cx, double cy, double hx, double hy) {
      const bool overlaps = std::abs(cx - kPad.x()) < outer + hx + margin &&
                            std::abs(cy - kPad.y()) < outer + hy + margin;
      const bool within = std::abs(cx - kPad.x()) + hx < inner - margin &&
                          std::abs(cy - kPad.y()) + hy < inner - margin;
      return overlaps && !within;
    };
    for (int k = 1; k <= 10; ++k) {
      const double s = 0.1 * k;
      const double x = g.x() + s * d[0], y = g.y() + s * d[1], z = g.z() + s * d[2];
      // Fingers: 1 cm below the TCP at the bottom, kFingerHalf[0] wide along x.
      if (z - 0.01 < top && over_ring(x, y, kFingerHalf[0], spread)) return false;
      if (carrying && z + (p.z() - g.z()) - kBlockHalf < top &&
          over_ring(x + (p.x() - g.x()), y + (p.y() - g.y()), kBlockHalf, kBlockHalf))
        return false;
    }
    return true;
  }

  // Whether the expert's block sits between the fingers.
  bool held(int b) const {
    const btVector3 g = scene_->tcp();
    const btVector3 p = scene_->block_position(b);
    const auto f = scene_->fingers();
    const double dxy = std::hypot(p.x() - g.x(), p.y() - g.y());
    return dxy < 0.025 && std::abs(p.z() - g.z() - kGripBelow) < 0.02 &&
           f[0] + f[1] < 2 * kBlockHalf + 0.006;
  }

  // Advances the expert's segment from the state reached (called after every step, so that the
  // expert can label any state, e.g. under DAgger).
  void update_expert() {
    ++segment_steps_;
    if (expert_k_ < progress_) {  // a block was stacked: on to the next
      expert_k_ = progress_;
      enter(ExpertSegment::above);
    }
    if (expert_k_ >= task_.length) {
      segment_ = ExpertSegment::done;
      return;
    }
    const int b = expert_block();
    const btVector3 g = scene_->tcp();
    const btVector3 p = scene_->block_position(b);
    const double dxy = std::hypot(p.x() - g.x(), p.y() - g.y());
    switch (segment_) {
      case ExpertSegment::above:
        if (dxy < 0.09) enter(ExpertSegment::lower);  // the last step over descends already
        break;
      case ExpertSegment::lower:
        if (dxy > 0.06) {
          enter(ExpertSegment::above);
        } else if (std::abs(g.z() - (p.z() - kGripBelow)) < 0.02 || segment_steps_ >= 15) {
          enter(ExpertSegment::close);
        }
        break;
      case ExpertSegment::close: {
        const auto f = scene_->fingers();
        if (f[0] + f[1] < 2 * kBlockHalf + 0.004 || segment_steps_ >= 4)
          enter(held(b) ? ExpertSegment::raise : ExpertSegment::above);
        break;
      }
      case ExpertSegment::raise:
        if (!held(b)) {
          enter(ExpertSegment::above);
        } else if (g.z() > 0.10) {  // clear of the other blocks
          enter(ExpertSegment::over_pad);
        }
        break;
      case ExpertSegment::over_pad: {
        const double off = std::hypot(p.x() - kPad.x(), p.y() - kPad.y());
        if (!held(b)) {
          enter(ExpertSegment::above);
        } else if ((off < config_.over_pad_tolerance &&
                    g.z() > config_.tube_height + kReleaseClearance) ||
                   segment_steps_ >= 60) {
          enter(ExpertSegment::release);
        }
        break;
      }
      case ExpertSegment::release:
        // Let go: 4 cm below the grip and slower than 0.1 m/s, or already clear of the
        // fingertips (its top 5 mm below them).
        if ((p.z() < g.z() - 0.04 && scene_->block(b).getLinearVelocity().length() < 0.1) ||
            p.z() + kBlockHalf < g.z() - 0.015 || segment_steps_ >= 20) {
          // The block was let go: the next block, unless this one missed the tube.
          const double off = std::hypot(p.x() - kPad.x(), p.y() - kPad.y());
          if (off < config_.tube_inner_half) ++expert_k_;
          enter(ExpertSegment::above);
          if (expert_k_ >= task_.length) segment_ = ExpertSegment::done;
        }
        break;
      case ExpertSegment::done:
        break;
    }
  }
  void enter(ExpertSegment s) {
    segment_ = s;
    segment_steps_ = 0;
  }

  void start() {
    scene_ = std::make_unique<Scene>(config_);
    t_ = 0;
    progress_ = 0;
    done_ = false;
    expert_k_ = 0;
    monitor_.start();
    enter(ExpertSegment::above);
  }

  Task task_{};
  StackConfig config_{};
  std::unique_ptr<Scene> scene_;
  std::size_t t_ = 0;
  std::size_t progress_ = 0;
  bool done_ = false;
  std::size_t expert_k_ = 0;  // index in the order of the block the expert works on
  ExpertSegment segment_ = ExpertSegment::above;
  int segment_steps_ = 0;
  FailureMonitor monitor_;
};

static_assert(ExpertEnvironment<Stack> && TaskEnvironment<Stack> && HasSuccess<Stack>);

}  // namespace apes::stack
