// The Stack scene (appendix C.2) as a Bullet multibody world: a table, a goal pad, a hollow
// rectangular tube around the pad as tall as the full stack, four blocks equidistant around the
// pad and the Panda-like arm of panda.hpp starting over the pad.
//
// Control of one environment step (DESIGN.md, "Calibration: a Bullet probe"): the Cartesian
// target is the measured TCP plus the action's displacement (0.05 m per unit); damped-least-
// squares IK runs once per step on a separate copy of the arm, started from the measured joint
// angles; the joint targets are interpolated smoothly (with velocity feed-forward) over the
// substeps. The fingers are position-driven joint motors whose target moves at a fixed speed
// inside [0, 0.04] m; their force limit (40 N) is the grip. A gear constraint (ratio -1) keeps
// them symmetric, and they hold blocks by friction only (no welding).
#pragma once

#include <BulletCollision/BroadphaseCollision/btDbvtBroadphase.h>
#include <BulletCollision/CollisionDispatch/btCollisionDispatcher.h>
#include <BulletCollision/CollisionDispatch/btDefaultCollisionConfiguration.h>
#include <BulletCollision/CollisionShapes/btBoxShape.h>
#include <BulletCollision/CollisionShapes/btCompoundShape.h>
#include <BulletDynamics/Dynamics/btRigidBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyGearConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointMotor.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>

#include <Eigen/Dense>
#include <array>
#include <memory>
#include <vector>

#include "apes/core/error.hpp"
#include "apes/stack/panda.hpp"

namespace apes::stack {

/// Physical settings of the scene. Defaults are the calibrated ones (DESIGN.md).
struct StackConfig {
  int substeps = 15;          // physics steps per env step
  double substep_dt = 0.008;  // s; 15 x 8 ms = 0.12 s per env step
  int solver_iterations = 10;
  double friction = 1.0;          // blocks and fingers
  double finger_force = 40;       // N per finger
  double finger_speed = 0.2;      // m/s per finger at a full open/close action
  double tube_inner_half = 0.04;  // m, inner half-width of the tube around the pad
  double tube_height = 0.20;      // m, as tall as the full stack of four blocks
  // The expert (stack_env.hpp). The paper's noise std 0.2 makes the expert fail here (26% of
  // blocks-4 with the paper's gain-21 controller; docs/stack.md "Failure causes"); 0.1 is the
  // largest std measured that meets issue 30's targets (blocks-4 91%, each source task >= 96%;
  // 0.07 before the gain-21 controller), and 12 mm the release tolerance (docs/stack.md: 10 mm
  // cost too many steps chasing the noise once the path check kept blocks off the rim).
  double expert_noise = 0.1;          // std of the Gaussian action noise (motion dims only)
  double over_pad_tolerance = 0.012;  // m: release when the block's xy is this close to the pad
  // The expert's P gain (appendix C.2: 21) in action units per m of target offset, applied
  // before the noise and clipped after it; 0 gives the earlier dead-beat controller
  // clip(offset / 0.05), clipped before the noise (docs/stack.md, "Failure causes").
  double expert_gain = 21;
};

inline constexpr int kBlocks = 4;
inline constexpr double kBlockHalf = 0.025;
/// Block masses in kg: four distinct ones, block 0 the heaviest.
inline constexpr std::array<double, kBlocks> kBlockMass{0.4, 0.3, 0.2, 0.1};
inline constexpr double kBlockRadius = 0.15;   // distance of each block from the pad's centre
inline constexpr double kStep = 0.05;          // m of TCP displacement per unit action
inline constexpr double kStartHeight = 0.235;  // TCP height of the start pose (over the pad)
inline const btVector3 kPad(0, 0, 0);          // centre of the pad, on the table's top (z = 0)
inline const btVector3 kArmBase(-0.55, 0, 0);  // where the arm is mounted on the table
// The workspace box the TCP target is clipped to.
inline constexpr double kWorkXY = 0.3;
inline constexpr double kWorkZLow = 0.012;
inline constexpr double kWorkZHigh = 0.40;

/// Start position of block i: equidistant around the pad, at 45 + 90 i degrees.
inline btVector3 block_start(int i) {
  const double a = kPi / 4 + kPi / 2 * i;
  return kPad + btVector3(static_cast<btScalar>(kBlockRadius * std::cos(a)),
                          static_cast<btScalar>(kBlockRadius * std::sin(a)),
                          static_cast<btScalar>(kBlockHalf));
}

/// One Bullet world holding the scene. Not copyable (it owns Bullet objects); Stack rebuilds one
/// for every episode so that an episode depends on its seed only.
class Scene {
 public:
  using Joints = PandaIk::Joints;

  explicit Scene(const StackConfig& config) : config_(config), ik_(kArmBase) {
    check(config.substeps > 0 && config.substep_dt > 0, "Stack needs positive substeps");
    collision_config_ = std::make_unique<btDefaultCollisionConfiguration>();
    dispatcher_ = std::make_unique<btCollisionDispatcher>(collision_config_.get());
    broadphase_ = std::make_unique<btDbvtBroadphase>();
    solver_ = std::make_unique<btMultiBodyConstraintSolver>();
    world_ = std::make_unique<btMultiBodyDynamicsWorld>(dispatcher_.get(), broadphase_.get(),
                                                        solver_.get(), collision_config_.get());
    world_->setGravity(btVector3(0, 0, -9.81f));
    world_->getSolverInfo().m_numIterations = config.solver_iterations;
    // Table (top at z = 0) and pad (flush with the top).
    add_static({0.5, 0.5, 0.025}, kPad + btVector3(0.1f, 0, -0.025f), 0.8);
    add_static({0.05, 0.05, 0.001}, kPad + btVector3(0, 0, -0.001f), 0.8);
    // The tube: four walls around the pad, inner half-width w, 5 mm thick.
    const double w = config.tube_inner_half, t = 0.0025, h = 0.5 * config.tube_height;
    for (int s = 0; s < 2; ++s) {
      const btScalar sign = s == 0 ? 1 : -1;
      add_static({w + 2 * t, t, h},
                 kPad + btVector3(0, sign * static_cast<btScalar>(w + t), static_cast<btScalar>(h)),
                 0.2);
      add_static({t, w, h},
                 kPad + btVector3(sign * static_cast<btScalar>(w + t), 0, static_cast<btScalar>(h)),
                 0.2);
    }
    for (int i = 0; i < kBlocks; ++i) add_block(i);
    build_arm();
  }
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;
  ~Scene() {
    // Constraints and bodies leave the world before anything is destroyed.
    for (auto& c : constraints_) world_->removeMultiBodyConstraint(c.get());
    world_->removeMultiBody(arm_.get());
    for (auto& c : colliders_) world_->removeCollisionObject(c.get());
    for (auto& b : bodies_) world_->removeRigidBody(b.get());
  }

  // --- state ---------------------------------------------------------------------------------
  btVector3 tcp() const {
    return arm_->localPosToWorld(kHandLink, btVector3(0, 0, static_cast<btScalar>(kTcp)));
  }
  std::array<double, 2> fingers() const {
    return {arm_->getJointPos(kFinger1), arm_->getJointPos(kFinger2)};
  }
  const btRigidBody& block(int i) const {
    return *bodies_[static_cast<std::size_t>(first_block_ + i)];
  }
  btRigidBody& block(int i) { return *bodies_[static_cast<std::size_t>(first_block_ + i)]; }
  btVector3 block_position(int i) const { return block(i).getCenterOfMassPosition(); }
  btMultiBody& arm() { return *arm_; }
  const btMultiBody& arm() const { return *arm_; }
  btMultiBodyDynamicsWorld& world() { return *world_; }
  const StackConfig& config() const { return config_; }
  Joints joints() const {
    Joints q;
    for (int i = 0; i < kArmDofs; ++i) q[i] = arm_->getJointPos(i);
    return q;
  }
  /// The hand orientation the IK holds: pointing down, fingers along the start pose's direction.
  const Eigen::Matrix3d& hand_axes() const { return axes_; }

  /// Whether block i touches either finger (a contact point closer than 1 mm).
  bool block_touches_fingers(int i) const {
    const btCollisionObject* b = &block(i);
    const int n = dispatcher_->getNumManifolds();
    for (int m = 0; m < n; ++m) {
      const btPersistentManifold* pm = dispatcher_->getManifoldByIndexInternal(m);
      const btCollisionObject* o0 = pm->getBody0();
      const btCollisionObject* o1 = pm->getBody1();
      const btCollisionObject* other = o0 == b ? o1 : o1 == b ? o0 : nullptr;
      if (other == nullptr || (other != finger_colliders_[0] && other != finger_colliders_[1]))
        continue;
      for (int c = 0; c < pm->getNumContacts(); ++c)
        if (pm->getContactPoint(c).getDistance() < btScalar(0.001)) return true;
    }
    return false;
  }

  // --- control -------------------------------------------------------------------------------
  /// One environment step: displacement (dx, dy, dz) in [-1, 1] (0.05 m per unit) and the
  /// gripper command g in [-1, 1] (positive opens, negative closes).
  void step(double dx, double dy, double dz, double g) {
    const btVector3 p = tcp();
    Eigen::Vector3d target(p.x() + kStep * dx, p.y() + kStep * dy, p.z() + kStep * dz);
    target.x() = std::clamp(target.x(), static_cast<double>(kPad.x()) - kWorkXY,
                            static_cast<double>(kPad.x()) + kWorkXY);
    target.y() = std::clamp(target.y(), static_cast<double>(kPad.y()) - kWorkXY,
                            static_cast<double>(kPad.y()) + kWorkXY);
    target.z() = std::clamp(target.z(), kWorkZLow, kWorkZHigh);
    const Joints q0 = joints();
    const Joints q1 = ik_.solve(q0, target, axes_, 10, 0.05);
    const double finger_v = config_.finger_speed * std::clamp(g, -1.0, 1.0);
    // The finger target starts from where the fingers are when the command turns (a target left
    // at 0 by a grip would otherwise delay the opening).
    const auto f = fingers();
    const double now = 0.5 * (f[0] + f[1]);
    if (finger_v > 0) finger_target_ = std::max(finger_target_, now);
    if (finger_v < 0) finger_target_ = std::min(finger_target_, now);
    const int n = config_.substeps;
    const double period = n * config_.substep_dt;
    const btScalar dt = static_cast<btScalar>(config_.substep_dt);
    for (int k = 1; k <= n; ++k) {
      const double s = static_cast<double>(k) / n;
      const double blend = s * s * (3 - 2 * s);      // smoothstep
      const double rate = 6 * s * (1 - s) / period;  // its time derivative
      for (int i = 0; i < kArmDofs; ++i) {
        const double dq = q1[i] - q0[i];
        joint_motors_[static_cast<std::size_t>(i)]->setPositionTarget(
            static_cast<btScalar>(q0[i] + blend * dq), btScalar(0.5));
        joint_motors_[static_cast<std::size_t>(i)]->setVelocityTarget(
            static_cast<btScalar>(rate * dq), btScalar(1));
      }
      // Finger targets move at finger_v inside [0, 0.04]; the motors' force limit is the grip.
      finger_target_ = std::clamp(finger_target_ + finger_v * config_.substep_dt, 0.0, kFingerMax);
      for (auto* m : finger_motors_) {
        m->setPositionTarget(static_cast<btScalar>(finger_target_), btScalar(0.5));
        m->setVelocityTarget(0, btScalar(0.5));
      }
      world_->stepSimulation(dt, 0, dt);
    }
  }

 private:
  btCollisionObject* add_static(std::array<double, 3> half, const btVector3& at, double friction) {
    auto shape = std::make_unique<btBoxShape>(detail::vec(half));
    shape->setMargin(0.001f);
    btRigidBody::btRigidBodyConstructionInfo info(0, nullptr, shape.get());
    info.m_startWorldTransform = btTransform(btQuaternion::getIdentity(), at);
    info.m_friction = static_cast<btScalar>(friction);
    auto body = std::make_unique<btRigidBody>(info);
    world_->addRigidBody(body.get());
    shapes_.push_back(std::move(shape));
    bodies_.push_back(std::move(body));
    ++first_block_;
    return bodies_.back().get();
  }

  void add_block(int i) {
    auto shape = std::make_unique<btBoxShape>(
        btVector3(btScalar(kBlockHalf), btScalar(kBlockHalf), btScalar(kBlockHalf)));
    shape->setMargin(0.001f);
    const btScalar m = static_cast<btScalar>(kBlockMass[static_cast<std::size_t>(i)]);
    btVector3 inertia;
    shape->calculateLocalInertia(m, inertia);
    btRigidBody::btRigidBodyConstructionInfo info(m, nullptr, shape.get(), inertia);
    info.m_startWorldTransform = btTransform(btQuaternion::getIdentity(), block_start(i));
    info.m_friction = static_cast<btScalar>(config_.friction);
    info.m_restitution = 0;
    auto body = std::make_unique<btRigidBody>(info);
    body->setActivationState(DISABLE_DEACTIVATION);
    body->setCollisionFlags(body->getCollisionFlags() | btCollisionObject::CF_HAS_FRICTION_ANCHOR);
    world_->addRigidBody(body.get());
    shapes_.push_back(std::move(shape));
    bodies_.push_back(std::move(body));
  }

  void build_arm() {
    // The start pose: IK from Panda's ready pose to the TCP over the pad, hand pointing down
    // with the fingers along the ready pose's finger direction (projected on the table).
    {
      Joints ready;
      for (int i = 0; i < kArmDofs; ++i) ready[i] = kPandaReady[static_cast<std::size_t>(i)];
      ik_.set_joints(ready);
      const Eigen::Matrix3d r = ik_.hand_axes();
      Eigen::Vector3d y(r(0, 1), r(1, 1), 0);
      y.normalize();
      const Eigen::Vector3d z(0, 0, -1);
      axes_.col(0) = y.cross(z);
      axes_.col(1) = y;
      axes_.col(2) = z;
      const Eigen::Vector3d start(kPad.x(), kPad.y(), kStartHeight);
      start_ = ik_.solve(ready, start, axes_, 200, 0.05);
    }
    arm_ = make_panda(kArmBase, true);
    for (int i = 0; i < kArmDofs; ++i) arm_->setJointPos(i, static_cast<btScalar>(start_[i]));
    arm_->setJointPos(kFinger1, static_cast<btScalar>(kFingerMax));
    arm_->setJointPos(kFinger2, static_cast<btScalar>(kFingerMax));
    world_->addMultiBody(arm_.get());
    // Colliders: the hand and the two fingers.
    auto add_collider = [&](int link, std::array<double, 3> half, const btVector3& offset,
                            int mask = btBroadphaseProxy::AllFilter) {
      auto box = std::make_unique<btBoxShape>(detail::vec(half));
      box->setMargin(0.001f);
      std::unique_ptr<btCollisionShape> shape;
      if (offset.isZero()) {
        shape = std::move(box);
      } else {
        auto compound = std::make_unique<btCompoundShape>();
        compound->addChildShape(btTransform(btQuaternion::getIdentity(), offset), box.get());
        shapes_.push_back(std::move(box));
        shape = std::move(compound);
      }
      auto col = std::make_unique<btMultiBodyLinkCollider>(arm_.get(), link);
      col->setCollisionShape(shape.get());
      col->setFriction(static_cast<btScalar>(config_.friction));
      col->setCollisionFlags(col->getCollisionFlags() | btCollisionObject::CF_HAS_FRICTION_ANCHOR);
      world_->addCollisionObject(col.get(), btBroadphaseProxy::DefaultFilter, mask);
      arm_->getLink(link).m_collider = col.get();
      shapes_.push_back(std::move(shape));
      colliders_.push_back(std::move(col));
      return colliders_.back().get();
    };
    // The arm links get colliders that collide with nothing: a multibody constraint (the joint
    // motors) on a link without a collider is never solved (its island id is -1).
    for (int i = 0; i < kArmDofs; ++i) add_collider(i, {0.02, 0.02, 0.02}, btVector3(0, 0, 0), 0);
    add_collider(kHandLink, {kHandHalf[0], kHandHalf[1], kHandHalf[2]},
                 btVector3(0, 0, static_cast<btScalar>(kHandComZ)));
    finger_colliders_[0] = add_collider(kFinger1, {kFingerHalf[0], kFingerHalf[1], kFingerHalf[2]},
                                        btVector3(0, 0, 0));
    finger_colliders_[1] = add_collider(kFinger2, {kFingerHalf[0], kFingerHalf[1], kFingerHalf[2]},
                                        btVector3(0, 0, 0));
    btAlignedObjectArray<btQuaternion> scratch_q;
    btAlignedObjectArray<btVector3> scratch_m;
    arm_->forwardKinematics(scratch_q, scratch_m);
    arm_->updateCollisionObjectWorldTransforms(scratch_q, scratch_m);
    // Joint motors (a motor's index is its link index).
    const btScalar dt = static_cast<btScalar>(config_.substep_dt);
    for (int i = 0; i < kArmDofs; ++i) {
      const double effort = kPandaJoints[static_cast<std::size_t>(i)].effort;
      auto m = std::make_unique<btMultiBodyJointMotor>(arm_.get(), i, 0,
                                                       static_cast<btScalar>(2 * effort) * dt);
      m->setPositionTarget(static_cast<btScalar>(start_[i]), btScalar(0.5));
      joint_motors_[static_cast<std::size_t>(i)] = m.get();
      world_->addMultiBodyConstraint(m.get());
      constraints_.push_back(std::move(m));
    }
    for (int f = 0; f < 2; ++f) {
      auto m = std::make_unique<btMultiBodyJointMotor>(
          arm_.get(), kFinger1 + f, 0, static_cast<btScalar>(config_.finger_force) * dt);
      finger_motors_[static_cast<std::size_t>(f)] = m.get();
      m->setPositionTarget(static_cast<btScalar>(kFingerMax), btScalar(0.5));
      world_->addMultiBodyConstraint(m.get());
      constraints_.push_back(std::move(m));
    }
    // The fingers move together (bullet3 issues 2101, 2791): gear ratio -1, erp 0.2.
    auto gear = std::make_unique<btMultiBodyGearConstraint>(
        arm_.get(), kFinger1, arm_.get(), kFinger2, btVector3(0, 0, 0), btVector3(0, 0, 0),
        btMatrix3x3::getIdentity(), btMatrix3x3::getIdentity());
    gear->setGearRatio(-1);
    gear->setErp(0.2f);
    gear->setMaxAppliedImpulse(static_cast<btScalar>(2 * config_.finger_force) * dt);
    world_->addMultiBodyConstraint(gear.get());
    constraints_.push_back(std::move(gear));
  }

  StackConfig config_;
  PandaIk ik_;
  Eigen::Matrix3d axes_ = Eigen::Matrix3d::Identity();
  Joints start_ = Joints::Zero();
  // Declaration order is destruction order reversed: the world goes first.
  std::unique_ptr<btDefaultCollisionConfiguration> collision_config_;
  std::unique_ptr<btCollisionDispatcher> dispatcher_;
  std::unique_ptr<btDbvtBroadphase> broadphase_;
  std::unique_ptr<btMultiBodyConstraintSolver> solver_;
  std::vector<std::unique_ptr<btCollisionShape>> shapes_;
  std::vector<std::unique_ptr<btRigidBody>> bodies_;
  std::unique_ptr<btMultiBody> arm_;
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders_;
  std::vector<std::unique_ptr<btMultiBodyConstraint>> constraints_;
  std::unique_ptr<btMultiBodyDynamicsWorld> world_;
  std::array<btMultiBodyJointMotor*, kArmDofs> joint_motors_{};
  std::array<btMultiBodyJointMotor*, 2> finger_motors_{};
  std::array<const btCollisionObject*, 2> finger_colliders_{};
  int first_block_ = 0;
  double finger_target_ = kFingerMax;
};

}  // namespace apes::stack
