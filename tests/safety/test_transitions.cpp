// No force the device did not cause (docs/safety.md, "Transitions"): after a new owner engages,
// a watchdog trip, RESUME, RESET, LOAD_SCENE, a server start or a jump, the tool is re-anchored
// and the force ramps in from zero. The aims, asserted here tick by tick at the device (the force
// it renders: ToolFeedback.force when the feedback names its writer):
//   device in free space:  |F| <= 0.05 N at every tick after the transition;
//   device in contact:     |F| <= the steady contact force at that pose + 0.1 N.
// The steady force is measured the way a person gets there: a fresh server, the device lowered
// slowly to the pose and held until the force settles.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "server_rig.hpp"
#include "test_domains.hpp"

namespace kudaku::test {
namespace {

constexpr std::uint32_t kTool = 1;
constexpr double kTouchZ = 0.059;       // poke: tool origin height where its tip meets the block
constexpr double kFreeSpaceAimN = 0.05;
constexpr double kContactMarginN = 0.1;

// The poke scene with a ten times stiffer block and a stylus that stays elastic, so a press of a
// few millimetres gives about a newton and the same pose gives the same force (no plastic set).
const char* const kStiffScene = R"(name: stiff_poke
dt: 0.001
floor: {enabled: true, height: 0.0}
materials:
  block: {mass: 1.0e-4, k1: 450, k2: 4.5, gamma: 0.01, yield_ratio: 3.0, break_ratio: 5.0}
  stylus: {mass: 1.0e-4, k1: 2000, k2: 20, gamma: 0.01, yield_ratio: 3.0, break_ratio: 5.0}
bodies:
  - name: block
    material: block
    spacing: 0.01
    shape: {box: {masses: [6, 6, 4]}}
    position: [0, 0, 0.0081650]
  - name: tool
    material: stylus
    spacing: 0.01
    shape: {capsule: {radius: 0.01, length: 0.04}}
    position: [0.0021, -0.0013, 0.07]
    tool: {handle_fraction: 0.3, stiffness: 300, damping: 1.0}
)";

Vec3d start_of(const ServerRig& r) {
  const core::Vec3 p = r.loop->world().state().tool_target_position_m[0];
  return {p.x(), p.y(), p.z()};
}

// The largest force the device renders over `ticks` ticks while it sends `pose` each tick.
double hold(ServerRig& r, TestDevice& d, const Vec3d& pose, int ticks, const Quat4d& q = kIdentity,
            kudaku_ToolFeedback* last = nullptr) {
  double worst = 0;
  for (int k = 0; k < ticks; ++k) {
    d.send(pose, true, q);
    const kudaku_ToolFeedback fb = r.tick(d);
    worst = std::max(worst, d.rendered(fb));
    if (last != nullptr) *last = fb;
  }
  return worst;
}

// Claims the tool where it is and waits for the full force (and the owner's GUID).
void engage(ServerRig& r, TestDevice& d, const Vec3d& p) {
  for (int k = 0; k < 3000; ++k) {
    d.send(p);
    const kudaku_ToolFeedback fb = r.tick(d);
    if (owned_by(fb, d.guid) && !(fb.flags & kudaku_TOOL_FLAG_ENGAGING)) return;
  }
  FAIL() << "never engaged";
}

// Lowers the device at 0.05 m/s to `z`.
void lower(ServerRig& r, TestDevice& d, Vec3d& p, double z) {
  while (p[2] > z) {
    p[2] = std::max(z, p[2] - 0.05e-3);
    d.send(p);
    r.tick(d);
  }
}

// The steady force at the device pose `z` below the scene's tool pose: a fresh server, the tool
// engaged where it is, lowered slowly, held 2 s; the mean of the last 200 ticks.
double steady_force(dds_domainid_t domain, const std::vector<std::string>& sets, const char* scene,
                    double z) {
  ServerRig r(domain, sets, scene);
  TestDevice d(r.domain, kTool);
  Vec3d p = start_of(r);
  engage(r, d, p);
  lower(r, d, p, z);
  hold(r, d, p, 1800);
  double sum = 0;
  for (int k = 0; k < 200; ++k) {
    d.send(p);
    sum += d.rendered(r.tick(d));
  }
  return sum / 200;
}

kudaku_SimControlReply control(ServerRig& r, TestOperator& op, kudaku_ControlCommand c,
                               TestDevice& d, const Vec3d& p, double& worst,
                               const std::string& arg = "") {
  return r.await(op, op.send(c, arg), [&] {
    d.send(p);
    worst = std::max(worst, d.rendered(d.feedback_of(r.loop->world().state().tick)));
  });
}

TEST(Transitions, AFirstPoseFarFromTheScenesToolPoseGivesNoForceInFreeSpace) {
  ServerRig r(id(Domain::kFirstPoseFar));
  TestDevice d(r.domain, kTool);
  const Vec3d s = start_of(r);
  const Vec3d far{s[0] + 0.05, s[1], s[2]};  // 5 cm to the side, well clear of the block
  const double worst = hold(r, d, far, 3000);
  EXPECT_LE(worst, kFreeSpaceAimN);
  const core::Vec3 target = r.loop->world().state().tool_target_position_m[0];
  EXPECT_NEAR(target.x(), far[0], 1e-9);  // and the tool did get to the device
  std::printf("first pose 5 cm away: max |F| %.4f N\n", worst);
}

TEST(Transitions, PressPauseLiftResumeGivesNoKick) {
  ServerRig r(id(Domain::kPauseLiftResume));
  TestDevice d(r.domain, kTool);
  TestOperator op(r.domain);
  Vec3d p = start_of(r);
  engage(r, d, p);
  lower(r, d, p, kTouchZ - 0.004);
  double pressed = hold(r, d, p, 300);
  ASSERT_GT(pressed, 0.03);
  double worst_pause = 0;
  ASSERT_TRUE(control(r, op, kudaku_CONTROL_PAUSE, d, p, worst_pause).ok);
  // Paused: the force ramps to zero and stays there; the person lifts the device 3 cm.
  double paused_max_late = 0;
  for (int k = 0; k < 600; ++k) {
    if (k < 300) p[2] += 0.1e-3;
    d.send(p);
    const kudaku_ToolFeedback fb = r.tick(d);
    EXPECT_TRUE(fb.flags & kudaku_TOOL_FLAG_HOLD) << k;
    if (k >= 20) paused_max_late = std::max(paused_max_late, d.rendered(fb));
  }
  EXPECT_EQ(paused_max_late, 0.0);
  double worst = 0;
  ASSERT_TRUE(control(r, op, kudaku_CONTROL_RESUME, d, p, worst).ok);
  worst = std::max(worst, hold(r, d, p, 3000));
  EXPECT_LE(worst, kFreeSpaceAimN);
  std::printf("pressed %.3f N; after resume 3 cm above: max |F| %.4f N\n", pressed, worst);
}

TEST(Transitions, ADeviceBackAfterASecondOfSilence40MillimetresAwayFeelsNoStep) {
  ServerRig r(id(Domain::kReconnectFar));
  TestDevice d(r.domain, kTool);
  Vec3d p = start_of(r);
  engage(r, d, p);
  for (int k = 0; k < 1000; ++k) r.tick();  // silent: the watchdog trips, the tool is released
  EXPECT_EQ(r.loop->watchdog_events(), 1u);
  const Vec3d back{p[0] + 0.04, p[1], p[2]};
  const double worst = hold(r, d, back, 3000);
  EXPECT_LE(worst, kFreeSpaceAimN);
  std::printf("back after 1 s, 40 mm away: max |F| %.4f N\n", worst);
}

TEST(Transitions, AJumpInFreeSpaceGivesNoForce) {
  ServerRig r(id(Domain::kJumpFreeSpace));
  TestDevice d(r.domain, kTool);
  Vec3d p = start_of(r);
  engage(r, d, p);
  const Vec3d jumped{p[0] + 0.03, p[1], p[2] + 0.01};  // 32 mm in one tick (2 mm is the limit)
  const double worst = hold(r, d, jumped, 3000);
  EXPECT_LE(worst, kFreeSpaceAimN);
  EXPECT_EQ(r.loop->tool(kTool)->validator.count(haptics::Verdict::kJump), 1u);
  std::printf("3 cm jump in free space: max |F| %.4f N\n", worst);
}

TEST(Transitions, ATurnJumpInFreeSpaceGivesNoForce) {
  ServerRig r(id(Domain::kTurnJump));
  TestDevice d(r.domain, kTool);
  Vec3d p = start_of(r);
  engage(r, d, p);
  const double half = 0.5;  // a 1 rad turn about x in one tick (0.02 rad is the limit)
  const Quat4d turned{std::cos(half), std::sin(half), 0, 0};
  const double worst = hold(r, d, p, 3000, turned);
  EXPECT_LE(worst, kFreeSpaceAimN);
  EXPECT_EQ(r.loop->tool(kTool)->validator.count(haptics::Verdict::kJump), 1u);
  const core::Quat q = r.loop->world().state().tool_target_orientation[0];
  EXPECT_NEAR(std::abs(q.w()), std::cos(half), 1e-6);  // the tool did turn with the device
  std::printf("1 rad turn jump in free space: max |F| %.4f N\n", worst);
}

// The contact cases, for two device profiles (touch: 300 N/m coupling; falcon: 600 N/m), compare
// with the steady force at 5 mm below first contact, measured first on the test's own domain (a
// rig of its own, gone before the test's rig starts).
class ContactTransitions : public ::testing::TestWithParam<const char*> {
 protected:
  // The test's domain: the touch ones, or the falcon ones 4 further on.
  dds_domainid_t domain(Domain touch) const {
    return id(touch) + (std::string(GetParam()) == "falcon" ? 4 : 0);
  }
  std::vector<std::string> sets() const { return {std::string("device.profile=") + GetParam()}; }
  void measure(Domain d) {
    steady_ = steady_force(domain(d), sets(), kStiffScene, kTouchZ - 0.005);
    std::printf("%s: steady force 5 mm into the stiff block: %.3f N\n", GetParam(), steady_);
  }
  double steady_ = 0;
};
static_assert(static_cast<int>(Domain::kJumpIntoContactFalcon) - static_cast<int>(Domain::kJumpIntoContact) == 4);

TEST_P(ContactTransitions, AJumpIntoContactNeverExceedsTheSteadyForce) {
  measure(Domain::kJumpIntoContact);
  ASSERT_GT(steady_, 0.2);
  ServerRig r(domain(Domain::kJumpIntoContact), sets(), kStiffScene);
  TestDevice d(r.domain, kTool);
  Vec3d p = start_of(r);
  engage(r, d, p);
  const Vec3d in{p[0], p[1], kTouchZ - 0.005};  // 16 mm down in one tick, into the block
  kudaku_ToolFeedback last{};
  const double worst = hold(r, d, in, 4000, kIdentity, &last);
  EXPECT_LE(worst, steady_ + kContactMarginN);
  EXPECT_NEAR(d.rendered(last), steady_, 0.1);  // and it does end at the steady force
  std::printf("jump 16 mm into contact: max |F| %.3f N (steady %.3f N)\n", worst, steady_);
}

TEST_P(ContactTransitions, ResetWhilePressingNeverExceedsTheSteadyForce) {
  measure(Domain::kResetWhilePressing);
  ServerRig r(domain(Domain::kResetWhilePressing), sets(), kStiffScene);
  TestDevice d(r.domain, kTool);
  TestOperator op(r.domain);
  Vec3d p = start_of(r);
  engage(r, d, p);
  lower(r, d, p, kTouchZ - 0.005);
  const double before = hold(r, d, p, 1000);
  double worst = 0;
  ASSERT_TRUE(control(r, op, kudaku_CONTROL_RESET, d, p, worst).ok);
  const double reset_worst = worst;
  worst = std::max(worst, hold(r, d, p, 4000));
  EXPECT_LE(worst, std::max(before, steady_) + kContactMarginN);
  std::printf("reset while pressing: max |F| %.3f N (%.3f N until the reply; steady %.3f N)\n",
              worst, reset_worst, steady_);
}

TEST_P(ContactTransitions, LoadSceneWhilePressingNeverExceedsTheSteadyForce) {
  measure(Domain::kLoadWhilePressing);
  ServerRig r(domain(Domain::kLoadWhilePressing), sets(), kStiffScene);
  TestDevice d(r.domain, kTool);
  TestOperator op(r.domain);
  Vec3d p = start_of(r);
  engage(r, d, p);
  lower(r, d, p, kTouchZ - 0.005);
  const double before = hold(r, d, p, 1000);
  double worst = 0;
  const kudaku_SimControlReply reply = control(r, op, kudaku_CONTROL_LOAD_SCENE, d, p, worst, "scene");
  ASSERT_TRUE(reply.ok) << reply.message;
  EXPECT_EQ(reply.generation, 1u);
  worst = std::max(worst, hold(r, d, p, 4000));
  EXPECT_LE(worst, std::max(before, steady_) + kContactMarginN);
  std::printf("load while pressing: max |F| %.3f N (steady %.3f N)\n", worst, steady_);
}

TEST_P(ContactTransitions, AServerStartWithTheDeviceInContactNeverExceedsTheSteadyForce) {
  // The device is already 5 mm into the block when the server starts: its first command claims
  // the tool there.
  measure(Domain::kClaimInContact);
  ServerRig r(domain(Domain::kClaimInContact), sets(), kStiffScene);
  TestDevice d(r.domain, kTool);
  const Vec3d s = start_of(r);
  const Vec3d in{s[0], s[1], kTouchZ - 0.005};
  const double worst = hold(r, d, in, 4000);
  EXPECT_LE(worst, steady_ + kContactMarginN);
  std::printf("server start in contact: max |F| %.3f N (steady %.3f N)\n", worst, steady_);
}

INSTANTIATE_TEST_SUITE_P(Profiles, ContactTransitions, ::testing::Values("touch", "falcon"),
                         [](const ::testing::TestParamInfo<const char*>& i) { return std::string(i.param); });

}  // namespace
}  // namespace kudaku::test
