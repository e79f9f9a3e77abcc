// A 7-DOF arm with the Franka Panda's kinematics and a two-finger parallel gripper, built in code
// as a Bullet btMultiBody (Debian's Bullet has no URDF importer), and the damped-least-squares
// inverse kinematics that the Stack domain uses to turn Cartesian gripper displacements into
// joint targets (appendix C.2 drives Fetch's gripper by Cartesian targets; here the same 4-D
// action drives a Panda-like arm).
//
// Kinematics: joint origins, axes and limits of the public panda_arm URDF (franka_description):
// seven revolute joints about their local z axes, a flange 0.107 m beyond joint 7, the hand
// turned -pi/4 about z, and two prismatic fingers 0.0584 m below the hand moving along +y and -y
// (each 0 to 0.04 m). The tool centre point (TCP) is 0.1034 m below the hand.
//
// Links of the multibody: 0..6 are the seven revolute joints, 7 is the fixed hand, 8 and 9 the
// fingers (a joint motor's index is its link index). Only the hand and the fingers collide (as in
// the calibration probe of DESIGN.md); the arm links are kinematic chain members without
// colliders. Each link's centre of mass sits at its joint frame, which changes the arm's
// dynamics, not its kinematics: stiff joint motors track the targets either way.
#pragma once

#include <BulletDynamics/Featherstone/btMultiBody.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

#include "apes/core/error.hpp"

namespace apes::stack {

/// One joint of the Panda URDF: origin (xyz, rpy) in the parent frame and position limits.
struct PandaJoint {
  std::array<double, 3> xyz;
  std::array<double, 3> rpy;
  double lower;
  double upper;
  double effort;  // N m
  double mass;    // kg of the child link
};

inline constexpr double kPi = 3.14159265358979323846;

/// panda_arm URDF (franka_description): joints 1..7.
inline constexpr std::array<PandaJoint, 7> kPandaJoints{{
    {{0, 0, 0.333}, {0, 0, 0}, -2.8973, 2.8973, 87, 2.74},
    {{0, 0, 0}, {-kPi / 2, 0, 0}, -1.7628, 1.7628, 87, 2.74},
    {{0, -0.316, 0}, {kPi / 2, 0, 0}, -2.8973, 2.8973, 87, 2.38},
    {{0.0825, 0, 0}, {kPi / 2, 0, 0}, -3.0718, -0.0698, 87, 2.38},
    {{-0.0825, 0.384, 0}, {-kPi / 2, 0, 0}, -2.8973, 2.8973, 12, 2.74},
    {{0, 0, 0}, {kPi / 2, 0, 0}, -0.0175, 3.7525, 12, 1.55},
    {{0.088, 0, 0}, {kPi / 2, 0, 0}, -2.8973, 2.8973, 12, 0.54},
}};
inline constexpr double kFlange = 0.107;         // joint 7 to the flange (panda_joint8)
inline constexpr double kHandYaw = -kPi / 4;     // panda_hand_joint
inline constexpr double kFingerOrigin = 0.0584;  // hand to the finger joints
inline constexpr double kFingerMax = 0.04;       // each finger's travel
inline constexpr double kTcp = 0.1034;           // hand to the tool centre point
inline constexpr double kHandMass = 0.73;
inline constexpr double kFingerMass = 0.1;
/// Panda's "ready" pose, the start of the IK that finds the arm's initial configuration.
inline constexpr std::array<double, 7> kPandaReady{0, -0.785, 0, -2.356, 0, 1.571, 0.785};

inline constexpr int kArmDofs = 7;
inline constexpr int kHandLink = 7;
inline constexpr int kFinger1 = 8;
inline constexpr int kFinger2 = 9;

// Finger collider: a box whose inner face is the finger's joint position, centred 1 cm above the
// TCP and reaching 1 cm below it.
inline constexpr double kFingerHalf[3] = {0.01, 0.008, 0.02};
inline constexpr double kFingerComZ = kTcp - kFingerOrigin - 0.01;
// Hand collider: a box above the fingers (the Panda hand is about 0.2 m wide along the fingers).
inline constexpr double kHandHalf[3] = {0.03, 0.1, 0.025};
inline constexpr double kHandComZ = 0.04;

namespace detail {
inline btQuaternion rpy_quaternion(const std::array<double, 3>& rpy) {
  btQuaternion q;
  q.setEulerZYX(static_cast<btScalar>(rpy[2]), static_cast<btScalar>(rpy[1]),
                static_cast<btScalar>(rpy[0]));
  return q;
}
inline btVector3 vec(const std::array<double, 3>& v) {
  return {static_cast<btScalar>(v[0]), static_cast<btScalar>(v[1]), static_cast<btScalar>(v[2])};
}
// Diagonal inertia of a solid box of mass m and half extents h.
inline btVector3 box_inertia(double m, double hx, double hy, double hz) {
  const double k = m / 3.0;
  return {static_cast<btScalar>(k * (hy * hy + hz * hz)),
          static_cast<btScalar>(k * (hx * hx + hz * hz)),
          static_cast<btScalar>(k * (hx * hx + hy * hy))};
}
}  // namespace detail

/// Builds the Panda-like multibody with its base at `base` (fixed). With `with_fingers` false it
/// has the 7 joints and the hand only (the IK copy). Colliders are not created here.
inline std::unique_ptr<btMultiBody> make_panda(const btVector3& base, bool with_fingers) {
  const int links = with_fingers ? 10 : 8;
  auto mb = std::make_unique<btMultiBody>(links, btScalar(4.0), btVector3(0.1f, 0.1f, 0.1f),
                                          /*fixedBase=*/true, /*canSleep=*/false);
  mb->setBaseWorldTransform(btTransform(btQuaternion::getIdentity(), base));
  const btVector3 zero(0, 0, 0);
  for (int i = 0; i < kArmDofs; ++i) {
    const PandaJoint& j = kPandaJoints[static_cast<std::size_t>(i)];
    // rotParentToThis maps parent-frame coordinates to this frame: the inverse of the URDF's
    // origin rotation (which maps child coordinates into the parent frame).
    mb->setupRevolute(i, static_cast<btScalar>(j.mass),
                      detail::box_inertia(j.mass, 0.06, 0.06, 0.1), i - 1,
                      detail::rpy_quaternion(j.rpy).inverse(), btVector3(0, 0, 1),
                      detail::vec(j.xyz), zero, /*disableParentCollision=*/true);
  }
  mb->setupFixed(kHandLink, static_cast<btScalar>(kHandMass),
                 detail::box_inertia(kHandMass, kHandHalf[0], kHandHalf[1], kHandHalf[2]),
                 kArmDofs - 1, detail::rpy_quaternion({0, 0, kHandYaw}).inverse(),
                 btVector3(0, 0, static_cast<btScalar>(kFlange)), zero, true);
  if (with_fingers) {
    const btVector3 inertia =
        detail::box_inertia(kFingerMass, kFingerHalf[0], kFingerHalf[1], kFingerHalf[2]);
    for (int f = 0; f < 2; ++f) {
      const btScalar side = f == 0 ? 1 : -1;
      mb->setupPrismatic(kFinger1 + f, static_cast<btScalar>(kFingerMass), inertia, kHandLink,
                         btQuaternion::getIdentity(), btVector3(0, side, 0),
                         btVector3(0, 0, static_cast<btScalar>(kFingerOrigin)),
                         btVector3(0, side * static_cast<btScalar>(kFingerHalf[1]),
                                   static_cast<btScalar>(kFingerComZ)),
                         true);
    }
  }
  mb->finalizeMultiDof();
  mb->setHasSelfCollision(false);
  mb->setCanSleep(false);
  mb->setLinearDamping(0);
  mb->setAngularDamping(0);
  mb->setUseGyroTerm(false);
  return mb;
}

/// Damped-least-squares IK for the TCP's position and a fixed hand orientation, on its own copy
/// of the arm (no world, no colliders): setJointPos updates the link cache that localPosToWorld
/// and the constraint Jacobian read.
class PandaIk {
 public:
  using Joints = Eigen::Matrix<double, 7, 1>;

  explicit PandaIk(const btVector3& base) : mb_(make_panda(base, false)) {}

  void set_joints(const Joints& q) {
    for (int i = 0; i < kArmDofs; ++i) mb_->setJointPos(i, static_cast<btScalar>(q[i]));
  }
  btVector3 tcp() const {
    return mb_->localPosToWorld(kHandLink, btVector3(0, 0, static_cast<btScalar>(kTcp)));
  }
  /// The hand's axes in world coordinates (columns x, y, z).
  Eigen::Matrix3d hand_axes() const {
    Eigen::Matrix3d r;
    for (int c = 0; c < 3; ++c) {
      btVector3 e(0, 0, 0);
      e[c] = 1;
      const btVector3 w = mb_->localDirToWorld(kHandLink, e);
      r.col(c) << w.x(), w.y(), w.z();
    }
    return r;
  }
  /// Forward kinematics: the TCP for joint angles q.
  btVector3 tcp_at(const Joints& q) {
    set_joints(q);
    return tcp();
  }

  /// The 6x7 Jacobian of the TCP (linear rows, then angular rows) at the current joints.
  Eigen::Matrix<double, 6, 7> jacobian() {
    const btVector3 p = tcp();
    Eigen::Matrix<double, 6, 7> jac;
    const int n = 6 + mb_->getNumDofs();  // fixed base: the first six entries stay zero
    row_.resize(n);
    for (int r = 0; r < 6; ++r) {
      btVector3 e(0, 0, 0);
      e[r % 3] = 1;
      const btVector3 zero(0, 0, 0);
      mb_->fillConstraintJacobianMultiDof(kHandLink, p, r < 3 ? zero : e, r < 3 ? e : zero,
                                          &row_[0], scratch_r_, scratch_v_, scratch_m_);
      for (int c = 0; c < kArmDofs; ++c) jac(r, c) = row_[static_cast<std::size_t>(6 + c)];
    }
    return jac;
  }

  /// Joint angles that bring the TCP to `target` with the hand's axes `axes`, starting from q0;
  /// at most `iterations` damped Gauss-Newton steps (damping `lambda`), clamped to the limits.
  Joints solve(const Joints& q0, const Eigen::Vector3d& target, const Eigen::Matrix3d& axes,
               int iterations = 10, double lambda = 0.05) {
    Joints q = q0;
    for (int it = 0; it < iterations; ++it) {
      set_joints(q);
      const btVector3 p = tcp();
      Eigen::Matrix<double, 6, 1> e;
      e.head<3>() = target - Eigen::Vector3d(p.x(), p.y(), p.z());
      const Eigen::Matrix3d r = hand_axes();
      Eigen::Vector3d w = Eigen::Vector3d::Zero();
      for (int c = 0; c < 3; ++c) w += r.col(c).cross(axes.col(c));
      e.tail<3>() = 0.5 * w;
      if (e.norm() < 1e-5) break;
      const Eigen::Matrix<double, 6, 7> j = jacobian();
      const Eigen::Matrix<double, 6, 6> a =
          j * j.transpose() + lambda * lambda * Eigen::Matrix<double, 6, 6>::Identity();
      q += j.transpose() * a.ldlt().solve(e);
      for (int i = 0; i < kArmDofs; ++i) {
        const PandaJoint& jt = kPandaJoints[static_cast<std::size_t>(i)];
        q[i] = std::clamp(q[i], jt.lower, jt.upper);
      }
    }
    return q;
  }

 private:
  std::unique_ptr<btMultiBody> mb_;
  btAlignedObjectArray<btScalar> row_;
  btAlignedObjectArray<btScalar> scratch_r_;
  btAlignedObjectArray<btVector3> scratch_v_;
  btAlignedObjectArray<btMatrix3x3> scratch_m_;
};

}  // namespace apes::stack
