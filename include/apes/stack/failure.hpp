// Why a Stack episode failed, measured from the simulation state after every step
// (issue 30, sections 1 and 4): `FailureMonitor` watches the blocks, the fingers and the gripper
// command and records adverse events; a failed episode is classified by its first one, or as
// timed out when none happened (the clock ran out on a clean but slow episode).
//
// Events, each judged from the state reached by a step and that step's gripper command:
//  - grasp_failed: the gripper closed (command < 0) to less than a block's width minus 1 cm with
//    no block between the fingers — it closed on nothing (once per closing).
//  - dropped: a block that was carried (between the fingers, at least 1 cm off the table) left
//    the fingers while the command was still closing, or anywhere but over the tube (its centre
//    more than 1 cm outside the tube's walls).
//  - missed_tube: a block let go over the tube (the command opening) came to rest outside the
//    tube's opening: on the rim, beside the tube or off the table.
//  (A block comes to rest when it is slower than 5 cm/s and touches no finger on two consecutive
//  steps.)
//  - off_tower: a block let go came to rest inside the tube but not at a level of the tower
//    (tilted on, or wedged beside, the block below: its height 1.5 cm or more off every level).
//  - knocked_over: a block already counted as stacked left its place (its height 2 cm off its
//    level, or its centre outside the tube's opening).
// Any policy can be watched (it reads only the state and the action), not only the expert.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include "apes/stack/scene.hpp"

namespace apes::stack {

/// An episode's outcome: `none` for a success, otherwise the cause of the failure.
enum class Failure : std::uint8_t {
  none,
  grasp_failed,
  dropped,
  missed_tube,
  off_tower,
  knocked_over,
  timed_out
};
inline constexpr std::size_t kFailureKinds = 7;
inline constexpr std::array<std::string_view, kFailureKinds> kFailureNames{
    "none", "grasp_failed", "dropped", "missed_tube", "off_tower", "knocked_over", "timed_out"};
constexpr std::string_view failure_name(Failure f) {
  return kFailureNames[static_cast<std::size_t>(f)];
}

/// One adverse event: what, which block, at which step (1-based: the step whose result showed
/// it), in which expert segment (the segment whose action was taken; -1 if not the expert's),
/// and where the block was.
struct FailureEvent {
  Failure kind = Failure::none;
  int block = -1;
  std::size_t step = 0;
  int segment = -1;
  std::array<double, 3> at{};
};

/// The height of the centre of a block resting at tower level `level` (0 on the pad).
constexpr double level_height(int level) { return kBlockHalf * (1 + 2 * level); }

/// Whether a block's centre lies inside the tube's opening, over the pad (the reward's test).
inline bool inside_tube(const btVector3& p, const StackConfig& c) {
  const double inside = c.tube_inner_half - kBlockHalf + 0.005;
  return std::abs(p.x() - kPad.x()) < inside && std::abs(p.y() - kPad.y()) < inside;
}

/// Where a let-go block came to rest: on a level of the tower (none), outside the tube's
/// opening (missed_tube) or inside it off every level (off_tower).
inline Failure landing(const btVector3& p, const StackConfig& c) {
  if (!inside_tube(p, c)) return Failure::missed_tube;
  for (int level = 0; level < kBlocks; ++level)
    if (std::abs(p.z() - level_height(level)) < 0.015) return Failure::none;
  return Failure::off_tower;
}

class FailureMonitor {
 public:
  void start() {
    events_.clear();
    blocks_ = {};
    closing_failed_ = false;
  }

  /// Watches the state reached by step `step` (1-based), taken with gripper command `grip` by
  /// the expert in `segment`; `stacked` blocks of `order` had been counted before this step's
  /// reward, `stacked_now` after it.
  void observe(const Scene& s, const std::array<std::uint8_t, kBlocks>& order,
               std::size_t stacked_now, std::size_t step, double grip, int segment) {
    const StackConfig& c = s.config();
    const btVector3 g = s.tcp();
    const auto f = s.fingers();
    const double gap = f[0] + f[1];
    bool any_between = false;
    for (int b = 0; b < kBlocks; ++b) {
      BlockWatch& w = blocks_[static_cast<std::size_t>(b)];
      const btRigidBody& body = s.block(b);
      const btVector3 p = body.getCenterOfMassPosition();
      const bool touching = s.block_touches_fingers(b);
      const bool between = touching && std::hypot(p.x() - g.x(), p.y() - g.y()) < 0.03 &&
                           std::abs(p.z() - g.z()) < 0.035 && gap < 2 * kBlockHalf + 0.008;
      any_between = any_between || between;
      if (between && p.z() > kBlockHalf + 0.01) {
        w.carried = true;
        w.falling = false;
      } else if (w.carried && !between) {
        w.carried = false;
        w.falling = true;
        const double over = c.tube_inner_half + 0.015;  // the walls and 1 cm beyond
        const bool over_tube =
            std::abs(p.x() - kPad.x()) < over && std::abs(p.y() - kPad.y()) < over;
        if (grip < 0 || !over_tube) {
          record(Failure::dropped, b, step, segment, p);
          w.falling = false;  // judged once: the drop is the event
        }
      }
      // At rest: slower than 5 cm/s, touching no finger, on two consecutive steps (a block
      // sliding down between the walls can pause for one).
      const bool still = body.getLinearVelocity().length() < 0.05 && !touching;
      w.still_steps = w.falling && still ? w.still_steps + 1 : 0;
      if (w.still_steps >= 2) {
        w.falling = false;
        w.still_steps = 0;
        const Failure l = landing(p, c);
        if (l != Failure::none) record(l, b, step, segment, p);
      }
    }
    // Stacked blocks stay on their levels.
    for (std::size_t level = 0; level < stacked_now && level < kBlocks; ++level) {
      const int b = order[level];
      BlockWatch& w = blocks_[static_cast<std::size_t>(b)];
      const btVector3 p = s.block_position(b);
      if (!w.knocked && (std::abs(p.z() - level_height(static_cast<int>(level))) > 0.02 ||
                         !inside_tube(p, c))) {
        w.knocked = true;
        record(Failure::knocked_over, b, step, segment, p);
      }
    }
    if (grip >= 0) {
      closing_failed_ = false;
    } else if (!closing_failed_ && !any_between && gap < 2 * kBlockHalf - 0.01) {
      closing_failed_ = true;
      record(Failure::grasp_failed, -1, step, segment, g);
    }
  }

  const std::vector<FailureEvent>& events() const { return events_; }
  /// The cause of a failed episode: its first adverse event, or timed_out without one.
  Failure cause_of_failure() const {
    return events_.empty() ? Failure::timed_out : events_.front().kind;
  }

 private:
  struct BlockWatch {
    bool carried = false;  // between the fingers and off the table
    bool falling = false;  // let go, not yet at rest
    bool knocked = false;  // knocked off its level (recorded once)
    int still_steps = 0;   // consecutive steps at rest while falling
  };
  void record(Failure kind, int block, std::size_t step, int segment, const btVector3& p) {
    events_.push_back({kind, block, step, segment, {p.x(), p.y(), p.z()}});
  }

  std::vector<FailureEvent> events_;
  std::array<BlockWatch, kBlocks> blocks_{};
  bool closing_failed_ = false;
};

}  // namespace apes::stack
