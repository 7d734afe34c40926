// kudaku against Bullet's soft body on the identical lattice (Google Benchmark).
//
// Every variant steps the same body: the masses, springs and masses per point of a kudaku World
// built from one SceneDesc (a sphere of 381 masses, boxes of 2,548 and 4,913 masses at L = 1 cm),
// dropped with gravity from 5 mm above a floor at 0.6 m/s, dt = 1 ms, for an episode of 200 steps
// (impact, compression and rebound). One benchmark iteration is one whole episode, the world being
// rebuilt outside the timed region, so each variant averages over the same simulated motion; the
// `step_us` counter is the wall-clock time per step and `x_kudaku` its ratio to kudaku's World on
// the same lattice in the same run (above 1: slower than kudaku); `cpu_step_us` and
// `cpu_x_kudaku` the same from the thread's CPU time, steadier on a shared machine.
// `com_z_mm` and `min_z_mm` are the centre of mass and the lowest mass at the end of the episode;
// `lowest_z_mm` is the lowest any mass came over the whole episode, from one extra untimed episode
// per variant (the floor is at z = 0, so it shows whether and how far the body sank into it).
//
// Variants (docs/performance.md, "Against Bullet's soft body", says what each does not compute):
//   kudaku              World::step: spring law with plasticity and breaking, implicit Euler with
//                       preconditioned CG (tolerance 1e-4, at most 40 iterations), floor and
//                       mass-mass contact among surface masses, fragments.
//   kudaku_no_selfcontact  the same without mass-mass contact (contact.enabled = false), which
//                       none of the Bullet variants below computes either.
//   bullet_links/piter:N  btSoftBody in a btSoftRigidDynamicsWorld: each spring a position-based
//                       link, N Gauss-Seidel projections per step; floor as a static box.
//   bullet_implicit     btDeformableMultiBodyDynamicsWorld with btDeformableMassSpringForce
//                       (k = k1 [N/m], damping = gamma [N s/m] along the spring) and
//                       btDeformableGravityForce: backward Euler, one Newton iteration, Bullet's
//                       own CG settings (its iteration cap, tolerance at machine epsilon); floor
//                       contact of the nodes against the static box through Bullet's sparse
//                       signed-distance field, as velocity constraints projected inside its CG.
//   bullet_implicit_cg1e-4  the same with the CG stopped as kudaku's: relative residual 1e-4
//                       (in Bullet's preconditioned norm) or 40 iterations.
//                       Bullet's own CG stops when r.z < epsilon * min(1, z0.b), a squared norm:
//                       300 iterations at most, a relative residual of sqrt(1.2e-7) = 3.5e-4 in
//                       single precision (looser than 1e-4) and 1.5e-8 in double precision.
//                       `cg_iter_per_step` counts its iterations (one untimed episode).
//
// "Same stiffness" for the position-based links: a link's stiffness coefficient kLST is the
// share of a stretch one projection removes. It is set so that, after the step's N projections,
// an isolated link between two masses m removes the same share of its stretch as one implicit
// Euler step of kudaku's spring does: s = h^2 k / (m/2 + h^2 k), kLST = 1 - (1 - s)^(1/N)
// (k = 45 N/m, m = 1e-4 kg, h = 1 ms: s = 0.474; kLST = 0.474 at N = 1, 0.148 at N = 4).
#include <benchmark/benchmark.h>

#include <btBulletDynamicsCommon.h>
#include <BulletSoftBody/btDeformableBodySolver.h>
#include <BulletSoftBody/btDeformableGravityForce.h>
#include <BulletSoftBody/btDeformableMassSpringForce.h>
#include <BulletSoftBody/btDeformableMultiBodyConstraintSolver.h>
#include <BulletSoftBody/btDeformableMultiBodyDynamicsWorld.h>
#include <BulletSoftBody/btSoftBody.h>
#include <BulletSoftBody/btSoftBodyRigidBodyCollisionConfiguration.h>
#include <BulletSoftBody/btSoftRigidDynamicsWorld.h>
#include <LinearMath/btQuickprof.h>

#include <chrono>
#include <ctime>
#include <cmath>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <typeinfo>
#include <vector>

#include "core/world.hpp"

namespace {

using kudaku::core::Index;
using kudaku::core::SceneDesc;
using kudaku::core::World;

constexpr int kEpisodeSteps = 200;
constexpr double kDt = 1e-3;             // [s]
constexpr double kGravity = -9.81;       // [m/s^2] along z
constexpr double kDropSpeed = 0.6;       // [m/s] downward at the start
constexpr double kSpacing = 0.01;        // L [m]
constexpr double kMargin = 0.5e-3;       // Bullet collision margin of the soft body [m]

enum class Lattice { kSphere381, kBox2548, kBox4913 };

const char* lattice_name(Lattice l) {
  switch (l) {
    case Lattice::kSphere381: return "sphere381";
    case Lattice::kBox2548: return "box2548";
    case Lattice::kBox4913: return "box4913";
  }
  return "?";
}

// The scene every variant simulates; kudaku builds the lattice from it and Bullet copies it.
SceneDesc make_scene(Lattice l, bool self_contact) {
  SceneDesc s;
  s.name = lattice_name(l);
  s.dt_s = kDt;
  s.duration_s = kEpisodeSteps * kDt;
  s.gravity_m_per_s2 = {0, 0, kGravity};
  s.floor.enabled = true;
  s.floor.height_m = 0.0;
  s.contact.enabled = self_contact;
  kudaku::core::BodyDesc b;
  b.name = "body";
  b.material.mass_kg = 1e-4;
  b.material.k1_n_per_m = 45.0;
  b.material.k2_n_per_m = 0.45;
  b.material.gamma_ns_per_m = 0.01;
  b.material.yield_ratio = 1.2;  // elastic over this episode: Bullet has no plasticity to compare
  b.material.break_ratio = 1.3;
  b.spacing_m = kSpacing;
  switch (l) {
    case Lattice::kSphere381: b.shape = kudaku::core::Shape::sphere(0.04); break;
    case Lattice::kBox2548: b.shape = kudaku::core::Shape::box_by_masses(14, 14, 13); break;
    case Lattice::kBox4913: b.shape = kudaku::core::Shape::box_by_masses(17, 17, 17); break;
  }
  b.velocity_m_per_s = {0, 0, -kDropSpeed};
  s.bodies.push_back(b);
  // Lift the body so that its lowest mass is 5 mm above the floor.
  World probe(s);
  double zmin = 1e9;
  for (const auto& p : probe.state().position_m) zmin = std::min(zmin, p.z());
  s.bodies[0].position_m.z() += 0.005 - zmin;
  return s;
}

// The lattice as plain arrays, from a kudaku World (world frame, at tick 0).
struct LatticeArrays {
  std::vector<btVector3> x;
  std::vector<btScalar> m;
  std::vector<std::pair<int, int>> springs;
};

LatticeArrays lattice_arrays(const World& w) {
  LatticeArrays a;
  const auto& model = w.model();
  for (Index i = 0; i < model.mass_count(); ++i) {
    const auto& p = w.state().position_m[i];
    a.x.emplace_back(btScalar(p.x()), btScalar(p.y()), btScalar(p.z()));
    a.m.push_back(btScalar(model.mass_kg[i]));
  }
  for (Index s = 0; s < model.spring_count(); ++s)
    a.springs.emplace_back(int(model.spring_a[s]), int(model.spring_b[s]));
  return a;
}

struct Episode {
  double step_us = 0;       // mean wall-clock time per step
  double cpu_step_us = 0;   // mean CPU time of this thread per step
  double com_z_mm = 0;      // centre of mass height at the end (a check that it simulated)
  double min_z_mm = 0;      // lowest mass at the end
};

// Lowest height [mm] any mass reached over one episode, measured on an extra, untimed episode;
// computed once per variant (key) and process, so repetitions do not repeat it.
template <class MakeWorld, class Step, class LowestMm>
double lowest_over_episode(const std::string& key, MakeWorld make_world, Step step,
                           LowestMm lowest_mm) {
  static std::map<std::string, double> cache;
  if (auto it = cache.find(key); it != cache.end()) return it->second;
  auto w = make_world();
  double lowest = lowest_mm(*w);
  for (int k = 0; k < kEpisodeSteps; ++k) {
    step(*w);
    lowest = std::min(lowest, lowest_mm(*w));
  }
  cache[key] = lowest;
  return lowest;
}

// Reference step time of kudaku per lattice, from the kudaku benchmark of this run.
// (wall-clock, CPU) microseconds per step.
std::map<std::string, std::pair<double, double>>& kudaku_reference() {
  static std::map<std::string, std::pair<double, double>> ref;
  return ref;
}

void finish(benchmark::State& state, const std::string& lattice, Index masses, Index springs,
            double total_steps, const Episode& last, double lowest_z_mm, bool is_kudaku) {
  state.counters["masses"] = double(masses);
  state.counters["springs"] = double(springs);
  const double per_step_us = total_steps > 0 ? last.step_us : 0;
  const double cpu_per_step_us = total_steps > 0 ? last.cpu_step_us : 0;
  state.counters["step_us"] = per_step_us;
  state.counters["cpu_step_us"] = cpu_per_step_us;
  state.counters["com_z_mm"] = last.com_z_mm;
  state.counters["min_z_mm"] = last.min_z_mm;
  state.counters["lowest_z_mm"] = lowest_z_mm;
  if (is_kudaku) {
    kudaku_reference()[lattice] = {per_step_us, cpu_per_step_us};
  } else if (auto it = kudaku_reference().find(lattice);
             it != kudaku_reference().end() && it->second.first > 0 && it->second.second > 0) {
    state.counters["x_kudaku"] = per_step_us / it->second.first;
    state.counters["cpu_x_kudaku"] = cpu_per_step_us / it->second.second;
  }
}

using Clock = std::chrono::steady_clock;

// CPU time of the calling thread [s]: on a shared machine it leaves out the time other processes
// held the core. Every variant here steps on this one thread.
double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// ---------------------------------------------------------------------------------------------
// kudaku

void BM_Kudaku(benchmark::State& state, Lattice l, bool self_contact) {
  const SceneDesc scene = make_scene(l, self_contact);
  const double lowest_z_mm = lowest_over_episode(
      std::string(lattice_name(l)) + (self_contact ? "/kudaku" : "/kudaku_no_selfcontact"),
      [&] { return std::make_unique<World>(scene); }, [](World& w) { w.step(); },
      [](const World& w) { return 1e3 * w.body_stats(0).bounds_min_m.z(); });
  double steps = 0, seconds = 0, cpu_seconds = 0;
  Episode last;
  Index masses = 0, springs = 0;
  for (auto _ : state) {
    state.PauseTiming();
    auto world = std::make_unique<World>(scene);
    masses = world->model().mass_count();
    springs = world->model().spring_count();
    state.ResumeTiming();
    const auto t0 = Clock::now();
    const double c0 = thread_cpu_s();
    for (int k = 0; k < kEpisodeSteps; ++k) world->step();
    cpu_seconds += thread_cpu_s() - c0;
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    steps += kEpisodeSteps;
    state.PauseTiming();
    const auto st = world->body_stats(0);
    last.com_z_mm = 1e3 * st.center_of_mass_m.z();
    last.min_z_mm = 1e3 * st.bounds_min_m.z();
    if (!world->all_finite()) state.SkipWithError("kudaku: state not finite");
    state.ResumeTiming();
  }
  last.step_us = steps > 0 ? 1e6 * seconds / steps : 0;
  last.cpu_step_us = steps > 0 ? 1e6 * cpu_seconds / steps : 0;
  // Only the full model is the reference of the ratios.
  finish(state, lattice_name(l), masses, springs, steps, last, lowest_z_mm, self_contact);
}

// ---------------------------------------------------------------------------------------------
// Bullet: position-based links (btSoftBody in a btSoftRigidDynamicsWorld)

struct BulletLinksWorld {
  btSoftBodyRigidBodyCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btSoftRigidDynamicsWorld world{&dispatcher, &broadphase, &solver, &config};
  // The floor: a static box whose top face is z = 0 (Bullet's soft-body contacts use a signed
  // distance of convex shapes; a btStaticPlaneShape is concave).
  btBoxShape floor_shape{btVector3(1, 1, 0.5)};
  btDefaultMotionState floor_motion{btTransform(btQuaternion::getIdentity(), btVector3(0, 0, -0.5))};
  std::unique_ptr<btRigidBody> floor;
  std::unique_ptr<btSoftBody> body;

  BulletLinksWorld(const LatticeArrays& a, int piterations) {
    const btVector3 g(0, 0, btScalar(kGravity));
    world.setGravity(g);
    btSoftBodyWorldInfo& info = world.getWorldInfo();
    info.m_gravity = g;
    info.air_density = 0;
    info.m_sparsesdf.Initialize();
    floor = std::make_unique<btRigidBody>(
        btRigidBody::btRigidBodyConstructionInfo(0, &floor_motion, &floor_shape));
    world.addRigidBody(floor.get());

    body = std::make_unique<btSoftBody>(&info, int(a.x.size()), a.x.data(), a.m.data());
    // Same stiffness in the sense of the header comment.
    const double h2k = kDt * kDt * 45.0, s = h2k / (0.5 * 1e-4 + h2k);
    const double klst = 1 - std::pow(1 - s, 1.0 / piterations);
    btSoftBody::Material* mat = body->m_materials[0];
    mat->m_kLST = btScalar(klst);
    for (const auto& [i, j] : a.springs) body->appendLink(i, j, mat);
    body->resetLinkRestLengths();
    body->m_cfg.piterations = piterations;
    body->m_cfg.viterations = 0;
    body->m_cfg.diterations = 0;
    body->m_cfg.kDP = 0;    // no velocity damping (kudaku's dashpot has no counterpart here)
    body->m_cfg.kDF = 0;    // frictionless floor, as kudaku's
    body->m_cfg.collisions = btSoftBody::fCollision::SDF_RS;
    body->getCollisionShape()->setMargin(btScalar(kMargin));
    body->setVelocity(btVector3(0, 0, btScalar(-kDropSpeed)));
    world.addSoftBody(body.get());
  }
  ~BulletLinksWorld() {
    world.removeSoftBody(body.get());
    world.removeRigidBody(floor.get());
  }
  void step() { world.stepSimulation(btScalar(kDt), 0); }
};

// ---------------------------------------------------------------------------------------------
// Bullet: implicit mass-spring forces (btDeformableMultiBodyDynamicsWorld)

// Gives access to the CG of Bullet's deformable solver, to stop it as kudaku's CG stops.
class CappedDeformableSolver : public btDeformableBodySolver {
 public:
  void cap_cg(int max_iterations, double relative_tolerance) {
    m_cg.m_maxIterations = max_iterations;
    // Bullet compares r.z (a squared, preconditioned norm) with tolerance * its start value.
    m_cg.m_tolerance = btScalar(relative_tolerance * relative_tolerance);
  }
};

struct BulletImplicitWorld {
  btSoftBodyRigidBodyCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  CappedDeformableSolver body_solver;
  btDeformableMultiBodyConstraintSolver solver;
  // The forces outlive the world that points to them.
  btDeformableMassSpringForce springs_force{btScalar(45.0), btScalar(0.01), true, btScalar(45.0)};
  btDeformableGravityForce gravity_force{btVector3(0, 0, btScalar(kGravity))};
  std::unique_ptr<btDeformableMultiBodyDynamicsWorld> world;
  // The floor: a static box whose top face is z = 0 (Bullet's soft-body contacts use a signed
  // distance of convex shapes; a btStaticPlaneShape is concave).
  btBoxShape floor_shape{btVector3(1, 1, 0.5)};
  btDefaultMotionState floor_motion{btTransform(btQuaternion::getIdentity(), btVector3(0, 0, -0.5))};
  std::unique_ptr<btRigidBody> floor;
  std::unique_ptr<btSoftBody> body;

  BulletImplicitWorld(const LatticeArrays& a, bool capped) {
    solver.setDeformableSolver(&body_solver);
    world = std::make_unique<btDeformableMultiBodyDynamicsWorld>(&dispatcher, &broadphase, &solver,
                                                                 &config, &body_solver);
    const btVector3 g(0, 0, btScalar(kGravity));
    world->setGravity(g);
    btSoftBodyWorldInfo& info = world->getWorldInfo();
    info.m_gravity = g;
    info.air_density = 0;
    // The floor's signed distance is sampled on a sparse grid and interpolated trilinearly; the
    // grid's voxel size (0.25 m) does not matter for a flat face far from the box's edges, where
    // the distance is linear and the interpolation exact. (Initialize() sets that voxel size,
    // replacing the 5 mm the deformable world's constructor chose.)
    info.m_sparsesdf.Initialize();
    info.m_sparsesdf.setDefaultVoxelsz(btScalar(0.25));
    info.m_sparsesdf.Reset();
    world->setImplicit(true);
    world->setLineSearch(false);
    body_solver.setImplicit(true);
    // Contacts by projection inside Bullet's CG. Without it Bullet 3.24 solves with its
    // conjugate-residual method, whose absolute tolerance (1e-8) the small velocity changes of
    // these 0.1 g masses never exceed: the step then leaves every velocity unchanged (measured:
    // no gravity, no spring force).
    world->setUseProjection(true);
    body_solver.m_useProjection = true;
    if (capped) body_solver.cap_cg(40, 1e-4);
    floor = std::make_unique<btRigidBody>(
        btRigidBody::btRigidBodyConstructionInfo(0, &floor_motion, &floor_shape));
    world->addRigidBody(floor.get());

    body = std::make_unique<btSoftBody>(&info, int(a.x.size()), a.x.data(), a.m.data());
    for (const auto& [i, j] : a.springs) body->appendLink(i, j);
    body->resetLinkRestLengths();
    body->m_cfg.kDF = 0;  // frictionless floor, as kudaku's
    body->m_cfg.kDP = 0;
    // Rigid-versus-deformable contact for the deformable world (SDF_RD) and, within it, contact of
    // the nodes with the rigid body's signed distance (SDF_RDN). SDF_RD alone selects the
    // deformable handler but generates no node contact at all: the body then falls through.
    // (Face contacts, SDF_RDF, need triangles; this lattice has only nodes and links.)
    body->m_cfg.collisions = btSoftBody::fCollision::SDF_RD | btSoftBody::fCollision::SDF_RDN;
    body->getCollisionShape()->setMargin(btScalar(kMargin));
    body->setVelocity(btVector3(0, 0, btScalar(-kDropSpeed)));
    world->addSoftBody(body.get());
    world->addForce(body.get(), &springs_force);
    world->addForce(body.get(), &gravity_force);
  }
  ~BulletImplicitWorld() {
    world->removeSoftBodyForce(body.get());
    world->removeSoftBody(body.get());
    world->removeRigidBody(floor.get());
  }
  void step() { world->stepSimulation(btScalar(kDt), 0); }
};

Episode bullet_state(const btSoftBody& b) {
  Episode e;
  double mz = 0, m = 0, zmin = 1e9;
  for (int i = 0; i < b.m_nodes.size(); ++i) {
    const auto& n = b.m_nodes[i];
    const double mass = n.m_im > 0 ? 1.0 / double(n.m_im) : 0.0;
    mz += mass * double(n.m_x.z());
    m += mass;
    zmin = std::min(zmin, double(n.m_x.z()));
  }
  e.com_z_mm = m > 0 ? 1e3 * mz / m : 0;
  e.min_z_mm = 1e3 * zmin;
  return e;
}

template <class BulletWorld, class... Args>
void run_bullet(benchmark::State& state, Lattice l, Args... args) {
  const SceneDesc scene = make_scene(l, true);
  const World reference(scene);
  const LatticeArrays a = lattice_arrays(reference);
  std::string key = std::string(lattice_name(l)) + "/" + typeid(BulletWorld).name();
  ((key += "/" + std::to_string(args)), ...);
  const double lowest_z_mm = lowest_over_episode(
      key, [&] { return std::make_unique<BulletWorld>(a, args...); },
      [](BulletWorld& w) { w.step(); },
      [](const BulletWorld& w) { return bullet_state(*w.body).min_z_mm; });
  double steps = 0, seconds = 0, cpu_seconds = 0;
  Episode last;
  for (auto _ : state) {
    state.PauseTiming();
    auto w = std::make_unique<BulletWorld>(a, args...);
    state.ResumeTiming();
    const auto t0 = Clock::now();
    const double c0 = thread_cpu_s();
    for (int k = 0; k < kEpisodeSteps; ++k) w->step();
    cpu_seconds += thread_cpu_s() - c0;
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    steps += kEpisodeSteps;
    state.PauseTiming();
    last = bullet_state(*w->body);
    if (!std::isfinite(last.com_z_mm)) state.SkipWithError("Bullet: state not finite");
    w.reset();
    state.ResumeTiming();
  }
  last.step_us = steps > 0 ? 1e6 * seconds / steps : 0;
  last.cpu_step_us = steps > 0 ? 1e6 * cpu_seconds / steps : 0;
  finish(state, lattice_name(l), Index(a.x.size()), Index(a.springs.size()), steps, last,
         lowest_z_mm, false);
}

void BM_BulletLinks(benchmark::State& state, Lattice l, int piterations) {
  run_bullet<BulletLinksWorld>(state, l, piterations);
}
// Bullet's CG iterations per step, averaged over one untimed episode, counted through Bullet's
// profiling zones: its CG ("CGSolve") does one matrix product ("multiply") before the loop and
// one per iteration. Computed once per variant and process.
int g_cg_solves = 0, g_cg_products = 0;
std::vector<std::string> g_zones;
void count_zone_enter(const char* name) {
  const std::string n(name);
  if (n == "CGSolve") ++g_cg_solves;
  if (n == "multiply" && !g_zones.empty() && g_zones.back() == "CGSolve") ++g_cg_products;
  g_zones.push_back(n);
}
void count_zone_leave() {
  if (!g_zones.empty()) g_zones.pop_back();
}

double cg_iterations_per_step(Lattice l, bool capped) {
  static std::map<std::pair<Lattice, bool>, double> cache;
  if (auto it = cache.find({l, capped}); it != cache.end()) return it->second;
  const World reference(make_scene(l, true));
  const LatticeArrays a = lattice_arrays(reference);
  BulletImplicitWorld w(a, capped);
  btEnterProfileZoneFunc* const enter = btGetCurrentEnterProfileZoneFunc();
  btLeaveProfileZoneFunc* const leave = btGetCurrentLeaveProfileZoneFunc();
  g_cg_solves = g_cg_products = 0;
  g_zones.clear();
  btSetCustomEnterProfileZoneFunc(count_zone_enter);
  btSetCustomLeaveProfileZoneFunc(count_zone_leave);
  for (int k = 0; k < kEpisodeSteps; ++k) w.step();
  btSetCustomEnterProfileZoneFunc(enter);
  btSetCustomLeaveProfileZoneFunc(leave);
  const double per_step = double(g_cg_products - g_cg_solves) / kEpisodeSteps;
  cache[{l, capped}] = per_step;
  return per_step;
}

void BM_BulletImplicit(benchmark::State& state, Lattice l, bool capped) {
  const double cg_iterations = cg_iterations_per_step(l, capped);
  run_bullet<BulletImplicitWorld>(state, l, capped);
  state.counters["cg_iter_per_step"] = cg_iterations;
}

// kudaku first on each lattice: the Bullet ratios refer to its time in the same run.
#define KUDAKU_BULLET_SET(L, NAME)                                                                 \
  BENCHMARK_CAPTURE(BM_Kudaku, NAME/kudaku, L, true)->Unit(benchmark::kMicrosecond)->UseRealTime(); \
  BENCHMARK_CAPTURE(BM_Kudaku, NAME/kudaku_no_selfcontact, L, false)                              \
      ->Unit(benchmark::kMicrosecond)->UseRealTime();                                              \
  BENCHMARK_CAPTURE(BM_BulletLinks, NAME/bullet_links/piter:1, L, 1)                              \
      ->Unit(benchmark::kMicrosecond)->UseRealTime();                                              \
  BENCHMARK_CAPTURE(BM_BulletLinks, NAME/bullet_links/piter:4, L, 4)                              \
      ->Unit(benchmark::kMicrosecond)->UseRealTime();                                              \
  BENCHMARK_CAPTURE(BM_BulletImplicit, NAME/bullet_implicit, L, false)                            \
      ->Unit(benchmark::kMicrosecond)->UseRealTime();                                              \
  BENCHMARK_CAPTURE(BM_BulletImplicit, NAME/bullet_implicit_cg1e-4, L, true)                      \
      ->Unit(benchmark::kMicrosecond)->UseRealTime();

KUDAKU_BULLET_SET(Lattice::kSphere381, sphere381)
KUDAKU_BULLET_SET(Lattice::kBox2548, box2548)
KUDAKU_BULLET_SET(Lattice::kBox4913, box4913)

}  // namespace

BENCHMARK_MAIN();
