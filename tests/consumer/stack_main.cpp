// A downstream program linking apes::stack: Bullet must be found and linked through it.
#include <btBulletDynamicsCommon.h>
#include <apes/apes.hpp>
#include <cstdio>

int main() {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher(&config);
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world(&dispatcher, &broadphase, &solver, &config);
  world.setGravity(btVector3(0, 0, -9.81));
  btSphereShape shape(0.1);
  btDefaultMotionState motion(btTransform(btQuaternion::getIdentity(), btVector3(0, 0, 1)));
  btRigidBody ball(btRigidBody::btRigidBodyConstructionInfo(1.0, &motion, &shape,
                                                            btVector3(0.004, 0.004, 0.004)));
  world.addRigidBody(&ball);
  for (int i = 0; i < 60; ++i) world.stepSimulation(1.0 / 60, 1, 1.0 / 60);
  const double z = ball.getCenterOfMassPosition().z();
  world.removeRigidBody(&ball);
  std::printf("consumer_stack: a ball dropped for 1 s is at z = %.3f m\n", z);
  return z < 0.6 ? 0 : 1;  // free fall from 1 m for 1 s ends well below 0.6 m
}
