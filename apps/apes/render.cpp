// `apes render`: headless PNG snapshots of an expert episode of the Bullet Stack domain, and the
// episode's trajectory (gripper, fingers and block positions per step) for
// tools/stack_trajectory.py.
//
//   apes render --env stack --task blocks-4 --seed S --out DIR [--width W] [--height H]
//
// The picture is ray cast through a Bullet collision world (btCollisionWorld::rayTest with an
// all-hits callback) that holds the scene's own collision shapes at their current transforms,
// plus capsules along the arm's links (the arm's links do not collide in the simulation, so they
// carry no useful shapes). Shading: Lambert by the hit normal and the object's colour, a shadow
// ray towards the light, the tube drawn translucent with its rim opaque. The episode is the
// first one `apes expert --env stack --task T --seed S` runs (same Rng, same draws).
//
// DIR receives frame-<step>-<label>.png (start; carry-k when the k-th block is lifted clear;
// placed-k when it comes to rest on the stack; end) and trajectory.json.
#include <stb/stb_image_write.h>

#include <BulletCollision/CollisionShapes/btCapsuleShape.h>
#include <BulletCollision/NarrowPhaseCollision/btRaycastCallback.h>
#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "../../precompiled/stack.hpp"
#include "command.hpp"
#include "environments.hpp"
#include "stack_cli.hpp"
#include "transfer_impl.hpp"

namespace apes::cli {
namespace {

using stack::Stack;

struct RenderOptions {
  std::string env = std::string(kStackName);
  std::string task;
  std::uint64_t seed = 0;
  std::string out;
  int width = 640;
  int height = 480;
  std::string policy;  // a stage-2 run on stack: draw its trained policy instead of the expert
  std::string from;    // its stage-1 run, when it has moved from where run.json says it was
};

// --- materials --------------------------------------------------------------------------------
enum Material : int {
  kTable,
  kPad,
  kTube,
  kBlock0,
  kBlock1,
  kBlock2,
  kBlock3,
  kHand,
  kArm,
  kFinger
};
struct Colour {
  double r, g, b;
};
// Blocks 0..3 (heaviest first): red, green, blue, yellow.
constexpr std::array<Colour, 10> kColours{{{0.82, 0.76, 0.66},
                                           {0.30, 0.32, 0.36},
                                           {0.55, 0.75, 0.95},
                                           {0.85, 0.15, 0.13},
                                           {0.15, 0.68, 0.22},
                                           {0.15, 0.32, 0.90},
                                           {0.95, 0.80, 0.10},
                                           {0.22, 0.22, 0.25},
                                           {0.90, 0.90, 0.88},
                                           {0.55, 0.55, 0.58}}};
constexpr double kTubeAlpha = 0.22;  // opacity of one tube wall
constexpr int kTubeGroup = 64;       // collision group of the tube (shadow rays skip it)

// --- a collision world that mirrors the scene at one instant ------------------------------------
class RenderWorld {
 public:
  explicit RenderWorld(Stack& env)
      : dispatcher_(&config_), world_(&dispatcher_, &broadphase_, &config_) {
    stack::Scene& scene = env.scene();
    btMultiBodyDynamicsWorld& sim = scene.world();
    const btCollisionObjectArray& objects = sim.getCollisionObjectArray();
    for (int i = 0; i < objects.size(); ++i) {
      const btCollisionObject* o = objects[i];
      int material = -1;
      if (const auto* link = btMultiBodyLinkCollider::upcast(o)) {
        if (link->m_link < stack::kHandLink) continue;  // drawn as capsules below
        material = link->m_link == stack::kHandLink ? kHand : kFinger;
      } else {
        for (int b = 0; b < stack::kBlocks; ++b)
          if (o == &scene.block(b)) material = kBlock0 + b;
        if (material < 0) material = static_material(*o);
      }
      btTransform at = o->getWorldTransform();
      // The pad is flush with the table's top; drawn 1.5 mm higher so that it shows.
      if (material == kPad) at.getOrigin() += btVector3(0, 0, btScalar(0.0015));
      add(o->getCollisionShape(), at, material);
    }
    // The arm: capsules between successive joint frames, from the base to the hand.
    const btMultiBody& arm = scene.arm();
    std::vector<btVector3> points{arm.getBasePos()};
    for (int l = 0; l <= stack::kHandLink; ++l) {
      const btVector3 p = arm.localPosToWorld(l, btVector3(0, 0, 0));
      if ((p - points.back()).length() > 1e-3) points.push_back(p);
    }
    for (std::size_t k = 0; k + 1 < points.size(); ++k) {
      const double radius = k < 3 ? 0.055 : 0.045;
      add_segment(points[k], points[k + 1], radius);
    }
  }
  RenderWorld(const RenderWorld&) = delete;
  RenderWorld& operator=(const RenderWorld&) = delete;
  ~RenderWorld() {
    for (auto& o : objects_) world_.removeCollisionObject(o.get());
  }

  btCollisionWorld& world() { return world_; }

 private:
  // Table, pad or tube wall, told apart by their boxes' extents (scene.hpp).
  static int static_material(const btCollisionObject& o) {
    btVector3 lo, hi;
    o.getCollisionShape()->getAabb(btTransform::getIdentity(), lo, hi);
    const btVector3 half = 0.5 * (hi - lo);
    if (half.x() > 0.2) return kTable;
    if (half.z() < 0.005) return kPad;
    return kTube;
  }

  void add(const btCollisionShape* shape, const btTransform& at, int material) {
    auto o = std::make_unique<btCollisionObject>();
    o->setCollisionShape(const_cast<btCollisionShape*>(shape));  // Bullet's API is not const
    o->setWorldTransform(at);
    o->setUserIndex(material);
    const int group = material == kTube ? kTubeGroup : btBroadphaseProxy::DefaultFilter;
    world_.addCollisionObject(o.get(), group, btBroadphaseProxy::AllFilter);
    objects_.push_back(std::move(o));
  }

  void add_segment(const btVector3& a, const btVector3& b, double radius) {
    const btVector3 d = b - a;
    const btScalar len = d.length();
    auto shape = std::make_unique<btCapsuleShapeZ>(static_cast<btScalar>(radius), len);
    const btQuaternion q = shortestArcQuat(btVector3(0, 0, 1), d / len);
    add(shape.get(), btTransform(q, 0.5 * (a + b)), kArm);
    shapes_.push_back(std::move(shape));
  }

  btDefaultCollisionConfiguration config_;
  btCollisionDispatcher dispatcher_;
  btDbvtBroadphase broadphase_;
  btCollisionWorld world_;
  std::vector<std::unique_ptr<btCollisionShape>> shapes_;
  std::vector<std::unique_ptr<btCollisionObject>> objects_;
};

// --- the camera and the ray caster --------------------------------------------------------------
// The exact surface normal at p (Bullet's convex ray cast reports an approximate one): boxes
// (also as the one child of a compound) by their face, capsules by their axis.
btVector3 surface_normal(const btCollisionObject& o, const btVector3& p,
                         const btVector3& fallback) {
  const btCollisionShape* shape = o.getCollisionShape();
  btTransform at = o.getWorldTransform();
  if (shape->isCompound()) {
    const auto* compound = static_cast<const btCompoundShape*>(shape);
    if (compound->getNumChildShapes() != 1) return fallback;
    at = at * compound->getChildTransform(0);
    shape = compound->getChildShape(0);
  }
  const btVector3 q = at.invXform(p);
  btVector3 n = fallback;
  if (shape->getShapeType() == BOX_SHAPE_PROXYTYPE) {
    const btVector3 half = static_cast<const btBoxShape*>(shape)->getHalfExtentsWithMargin();
    int axis = 0;  // the face nearest to p (by distance: the tube's walls are 5 mm thin)
    double best = 1e9;
    for (int i = 0; i < 3; ++i) {
      const double gap = std::abs(half[i] - std::abs(q[i]));
      if (gap < best) {
        best = gap;
        axis = i;
      }
    }
    btVector3 local(0, 0, 0);
    local[axis] = q[axis] < 0 ? -1 : 1;
    n = at.getBasis() * local;
  } else if (shape->getShapeType() == CAPSULE_SHAPE_PROXYTYPE) {
    const auto* capsule = static_cast<const btCapsuleShape*>(shape);
    const int up = capsule->getUpAxis();
    btVector3 axis_point(0, 0, 0);
    axis_point[up] = std::clamp(q[up], -capsule->getHalfHeight(), capsule->getHalfHeight());
    const btVector3 local = q - axis_point;
    if (local.length2() > 0) n = at.getBasis() * local.normalized();
  }
  return n;
}

// A shadow ray that ignores the surface it starts on.
struct ShadowRay : btCollisionWorld::ClosestRayResultCallback {
  ShadowRay(const btVector3& from, const btVector3& to, const btCollisionObject* self)
      : ClosestRayResultCallback(from, to), self_(self) {
    m_collisionFilterMask = btBroadphaseProxy::AllFilter & ~kTubeGroup;  // the tube is glass
  }
  bool needsCollision(btBroadphaseProxy* proxy) const override {
    return proxy->m_clientObject != self_ && ClosestRayResultCallback::needsCollision(proxy);
  }
  const btCollisionObject* self_;
};

struct Camera {
  btVector3 eye{0.52f, -0.66f, 0.52f};
  btVector3 target{-0.08f, 0.0f, 0.10f};
  double fov_y = 0.62;  // radians, vertical
};

std::vector<std::uint8_t> render(Stack& env, int width, int height, const Camera& cam = {}) {
  RenderWorld rw(env);
  btCollisionWorld& world = rw.world();
  const btVector3 forward = (cam.target - cam.eye).normalized();
  const btVector3 right = forward.cross(btVector3(0, 0, 1)).normalized();
  const btVector3 up = right.cross(forward);
  const double half_h = std::tan(0.5 * cam.fov_y);
  const double half_w = half_h * width / height;
  const btVector3 light = btVector3(0.35f, -0.55f, 1.0f).normalized();
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) *
                                3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const double u = (2.0 * (x + 0.5) / width - 1) * half_w;
      const double v = (1 - 2.0 * (y + 0.5) / height) * half_h;
      const btVector3 dir =
          (forward + static_cast<btScalar>(u) * right + static_cast<btScalar>(v) * up).normalized();
      const btVector3 from = cam.eye, to = cam.eye + btScalar(4) * dir;
      btCollisionWorld::AllHitsRayResultCallback hits(from, to);
      hits.m_flags |= btTriangleRaycastCallback::kF_UseGjkConvexCastRaytest;
      world.rayTest(from, to, hits);
      // Hits front to back.
      std::vector<int> order(static_cast<std::size_t>(hits.m_hitFractions.size()));
      for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
      std::sort(order.begin(), order.end(),
                [&](int a, int b) { return hits.m_hitFractions[a] < hits.m_hitFractions[b]; });
      // Background: a vertical gradient.
      const double t = 0.5 * (dir.z() + 1);
      Colour background{0.93 - 0.25 * t, 0.95 - 0.18 * t, 0.98 - 0.05 * t};
      Colour acc{0, 0, 0};
      double transmit = 1;
      bool opaque = false;
      for (int i : order) {
        const btCollisionObject* object = hits.m_collisionObjects[i];
        const int material = object->getUserIndex();
        const btVector3 p = hits.m_hitPointWorld[i];
        btVector3 n = surface_normal(*object, p, hits.m_hitNormalWorld[i].normalized());
        if (n.dot(dir) > 0) n = -n;
        double shade = 0.35 + 0.65 * std::max<double>(0, n.dot(light));
        // Shadow: anything opaque (not the tube) between the point and the light.
        ShadowRay blocker(p, p + btScalar(2) * light, object);
        blocker.m_flags |= btTriangleRaycastCallback::kF_UseGjkConvexCastRaytest;
        world.rayTest(p, p + btScalar(2) * light, blocker);
        if (blocker.hasHit()) shade = 0.35 + 0.15 * std::max<double>(0, n.dot(light));
        const Colour c = kColours[static_cast<std::size_t>(material)];
        // The tube's rim (a wall's top face) is drawn opaque: it outlines the tube.
        const bool rim = material == kTube && n.z() > 0.9;
        const double alpha = material == kTube && !rim ? kTubeAlpha : 1.0;
        acc.r += transmit * alpha * shade * c.r;
        acc.g += transmit * alpha * shade * c.g;
        acc.b += transmit * alpha * shade * c.b;
        transmit *= 1 - alpha;
        if (alpha >= 1) {
          opaque = true;
          break;
        }
      }
      if (!opaque) {
        acc.r += transmit * background.r;
        acc.g += transmit * background.g;
        acc.b += transmit * background.b;
      }
      const std::size_t at = (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                              static_cast<std::size_t>(x)) *
                             3;
      rgb[at + 0] = static_cast<std::uint8_t>(std::clamp(acc.r, 0.0, 1.0) * 255 + 0.5);
      rgb[at + 1] = static_cast<std::uint8_t>(std::clamp(acc.g, 0.0, 1.0) * 255 + 0.5);
      rgb[at + 2] = static_cast<std::uint8_t>(std::clamp(acc.b, 0.0, 1.0) * 255 + 0.5);
    }
  }
  return rgb;
}

const char* segment_name(stack::ExpertSegment s) {
  switch (s) {
    case stack::ExpertSegment::above:
      return "above";
    case stack::ExpertSegment::lower:
      return "lower";
    case stack::ExpertSegment::close:
      return "close";
    case stack::ExpertSegment::raise:
      return "raise";
    case stack::ExpertSegment::over_pad:
      return "over_pad";
    case stack::ExpertSegment::release:
      return "release";
    case stack::ExpertSegment::done:
      return "done";
  }
  return "?";
}

// Metres rounded to 0.01 mm (keeps trajectory.json short).
double mm100(double x) { return std::round(x * 1e5) / 1e5; }

nlohmann::json state_json(const Stack& env, std::size_t t, double reward) {
  const stack::Scene& scene = env.scene();
  const btVector3 g = scene.tcp();
  const auto f = scene.fingers();
  nlohmann::json s;
  s["t"] = t;
  s["tcp"] = {mm100(g.x()), mm100(g.y()), mm100(g.z())};
  s["fingers"] = {mm100(f[0]), mm100(f[1])};
  nlohmann::json blocks = nlohmann::json::array();
  for (int b = 0; b < stack::kBlocks; ++b) {
    const btVector3 p = scene.block_position(b);
    blocks.push_back({mm100(p.x()), mm100(p.y()), mm100(p.z())});
  }
  s["blocks"] = blocks;
  s["reward"] = reward;
  s["progress"] = env.progress();
  s["segment"] = segment_name(env.expert_segment());
  return s;
}

/// Draws one episode of `env` (reset already, its first observation taken) with `next()` giving
/// each action and `after(action, step)` told of each step: PNG snapshots at the start, each
/// placed block, each carry (the expert's segments; with `carry_labels`) or every 16 steps (a
/// policy's), and the end, and DIR/trajectory.json. `about` goes into trajectory.json.
template <class Next, class After>
void draw_episode(Stack& env, const RenderOptions& o, nlohmann::json about, Next&& next,
                  After&& after, bool carry_labels) {
  const std::filesystem::path dir(o.out);
  std::filesystem::create_directories(dir);
  nlohmann::json frames = nlohmann::json::array();
  auto snapshot = [&](std::size_t t, const std::string& label) {
    char name[64];
    std::snprintf(name, sizeof name, "frame-%02zu-%s.png", t, label.c_str());
    const std::vector<std::uint8_t> rgb = render(env, o.width, o.height);
    const std::string path = (dir / name).string();
    if (stbi_write_png(path.c_str(), o.width, o.height, 3, rgb.data(), o.width * 3) == 0)
      throw Error("could not write " + path, "apes render");
    frames.push_back({{"t", t}, {"label", label}, {"file", name}});
    std::printf("  %s\n", path.c_str());
  };
  nlohmann::json steps = nlohmann::json::array();
  steps.push_back(state_json(env, 0, 0));
  std::printf("apes render: %s / %s, seed %llu, %dx%d%s\n", o.env.c_str(),
              Stack::task_name(env.task()).c_str(), static_cast<unsigned long long>(o.seed),
              o.width, o.height, o.policy.empty() ? "" : (", policy of " + o.policy).c_str());
  snapshot(0, "start");
  double ret = 0;
  std::size_t carried = 0;  // blocks lifted clear so far (including retries)
  for (std::size_t t = 1; t <= env.horizon(); ++t) {
    const stack::ExpertSegment before = env.expert_segment();
    const Stack::Action a = next();
    const auto s = env.step(a);
    after(a, s);
    ret += static_cast<double>(s.reward);
    steps.push_back(state_json(env, t, static_cast<double>(s.reward)));
    if (s.done()) {
      snapshot(t, "end");
      break;
    }
    if (s.reward > 0) snapshot(t, "placed-" + std::to_string(env.progress()));
    if (carry_labels && before != stack::ExpertSegment::over_pad &&
        env.expert_segment() == stack::ExpertSegment::over_pad)
      snapshot(t, "carry-" + std::to_string(++carried));
    if (!carry_labels && t % 16 == 0 && s.reward <= 0) snapshot(t, "step");
  }

  nlohmann::json& j = about;
  j["env"] = o.env;
  j["task"] = Stack::task_name(env.task());
  j["seed"] = o.seed;
  j["expert_noise"] = env.config().expert_noise;
  j["return"] = ret;
  j["success"] = env.success();
  j["length"] = env.time();
  j["block_masses"] = stack::kBlockMass;
  j["block_colours"] = {"red", "green", "blue", "yellow"};
  j["block_half_extent"] = stack::kBlockHalf;
  j["tube_inner_half"] = env.config().tube_inner_half;
  j["tube_height"] = env.config().tube_height;
  j["frames"] = frames;
  j["steps"] = steps;
  const std::filesystem::path traj = dir / "trajectory.json";
  std::ofstream(traj) << j.dump(1) << "\n";
  std::printf("  %s\nreturn %.0f, success %s, %zu steps\n", traj.string().c_str(), ret,
              env.success() ? "yes" : "no", env.time());
}

/// --policy RUNDIR: a stage-2 run's policy (a finished run's final modules, checkpoint/; an
/// unfinished run's last training state, state/), acting on the run's task with its environment
/// settings, sampled actions or (the run's eval_deterministic) argmax z and mean actions.
int render_policy(const RenderOptions& o) {
  const std::filesystem::path run_dir(o.policy);
  methods::Stage2Run run;
  try {
    run = methods::Stage2Run::read(run_dir, kStackName, o.from);
  } catch (const Error& e) {
    throw UsageError(std::string("--policy: not a stage-2 run of stack: ") + e.what());
  }
  const Stage2Config& cfg = run.config;
  if (!o.task.empty() && o.task != cfg.task)
    throw UsageError("--policy draws the run's own task " + cfg.task + "; leave out --task " +
                     o.task);
  if (!run.needs_stage1 && !o.from.empty())
    throw UsageError("--from: method " + run.method + " reuses no stage-1 modules; leave it out");
  // A finished run's final modules (checkpoint/, what its result.json evaluated); else the last
  // training state of a run that has not finished.
  const bool finished = std::filesystem::is_directory(run_dir / "checkpoint") &&
                        std::filesystem::exists(run_dir / "result.json");
  if (!finished && !std::filesystem::is_directory(run_dir / kStateFolder))
    throw UsageError(
        "--policy: the run has neither its final modules (" + (run_dir / "checkpoint").string() +
        " with result.json) nor a training state (" + (run_dir / kStateFolder).string() +
        "): it has not finished and was made with checkpoint_every 0, or its files "
        "were removed");
  // Nobody writes the run (or its stage-1 run) while its files are read.
  const FolderLock lock = FolderLock::shared(
      run_dir, kRunLockFile, "--policy: an apes process is writing this run; wait for it to end");
  FolderLock from_lock;
  if (run.needs_stage1 && std::filesystem::is_directory(run.from))
    from_lock = FolderLock::shared(run.from, kRunLockFile,
                                   "--policy: an apes process is writing the run's stage-1 run; "
                                   "wait for it to end");
  stack::StackConfig settings;
  try {
    settings = stack::config_from_json(run.info, run_dir);
  } catch (const Error& e) {
    throw UsageError(std::string("--policy: ") + e.what());
  }
  const Stack environment(settings);
  const std::string_view where_now =
      o.from.empty() ? "give where it is now with --from BCDIR" : "check --from";
  std::unique_ptr<methods::TrainedPolicy<Stack>> policy;
  try {
    // An unfinished run's last training state, held open while the policy loads from it.
    std::optional<io::Checkpoint> state;
    if (!finished) state.emplace(open_state(run_dir, transfer_detail::state_kind(o.env)));
    policy = methods::load_policy<Stack, paper::kStackDepth>(run, kStackName, environment,
                                                             where_now, state ? &*state : nullptr);
  } catch (const std::exception& e) {
    throw UsageError(std::string("--policy: cannot load the ") +
                     (finished ? "run's final modules: " : "training state: ") + e.what());
  }
  // One episode of the policy, acting as the run acted.
  data::Episode<Stack> ep;
  Rng rng(o.seed);
  Stack env = policy->begin_episode(ep, rng);
  nlohmann::json about = {{"policy",
                           {{"run", o.policy},
                            {"method", run.method},
                            {"env_steps", policy->env_steps()},
                            {"modules", finished ? "checkpoint" : "state"},
                            {"deterministic", cfg.eval_deterministic}}}};
  draw_episode(
      env, o, std::move(about), [&] { return policy->action(ep, cfg.eval_deterministic, rng); },
      [&](const Stack::Action& a, const auto& s) {
        ep.actions.push_back(a);
        ep.observations.push_back(s.observation);
      },
      false);
  return 0;
}

int run_render(const RenderOptions& o) {
  if (o.env != kStackName)
    throw UsageError("apes render draws --env stack only (got '" + o.env + "')");
  if (o.out.empty()) throw UsageError("--out DIR is required");
  check_stack_task_names();
  if (!o.policy.empty()) return render_policy(o);
  Stack env;
  const std::string task = resolve_task<Stack>(o.task, o.env);
  // The first episode of `apes expert` with the same task and seed.
  Rng rng(o.seed);
  select_task(env, task, rng);
  env.reset(rng);
  draw_episode(
      env, o, nlohmann::json::object(), [&] { return env.expert_action(rng); },
      [](const Stack::Action&, const auto&) {}, true);
  return 0;
}

void setup_render(CLI::App& app, Outcome& outcome) {
  CLI::App* cmd = app.add_subcommand("render",
                                     "Draw PNG snapshots of an episode of the Stack domain (the "
                                     "expert, or a trained policy) and record it.");
  auto opt = std::make_shared<RenderOptions>();
  cmd->add_option("--env", opt->env, "Environment (stack only)")->capture_default_str();
  cmd->add_option("--task", opt->task,
                  "Task: blocks-4 (default), source (one drawn from the seed), or " +
                      join(kStackSourceTaskNames));
  cmd->add_option("--seed", opt->seed, "Random seed (the expert's action noise)")
      ->check(whole_number())
      ->capture_default_str();
  cmd->add_option("--out", opt->out, "Output directory (created)")->required();
  cmd->add_option("--width", opt->width, "Image width in pixels")
      ->check(CLI::Range(16, 4096))
      ->capture_default_str();
  cmd->add_option("--height", opt->height, "Image height in pixels")
      ->check(CLI::Range(16, 4096))
      ->capture_default_str();
  cmd->add_option("--policy", opt->policy,
                  "Draw the trained policy of this stage-2 run on stack (a finished run's final "
                  "modules, else its last training state) instead of the expert, on the run's "
                  "task and settings");
  cmd->add_option("--from", opt->from,
                  "With --policy: the run's stage-1 run, if it is no longer where run.json says "
                  "(its checkpoint must be the one the run was trained from)");
  cmd->footer(
      "Writes DIR/frame-<step>-<label>.png (start, carry-k, placed-k, end) and\n"
      "DIR/trajectory.json (gripper, fingers and blocks per step; tools/stack_trajectory.py "
      "plots it).\n"
      "Example:\n"
      "  apes render --env stack --task blocks-4 --seed 1 --out runs/render\n"
      "  apes render --env stack --policy runs/stack/blocks-4/apes/seed-0 --out runs/render-apes");
  cmd->callback([opt, &outcome] { run("render", outcome, [&] { return run_render(*opt); }); });
}

const Registration register_render{"render", 15, &setup_render};

}  // namespace
}  // namespace apes::cli
