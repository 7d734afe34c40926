// Scene loader: a full scene gives the right values everywhere, omitted keys keep the structs'
// defaults, and every kind of error names the place, the key path, the value and what is allowed.
#include "config/scene_loader.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include "config/yaml_fields.hpp"

namespace kudaku::config {
namespace {

using core::Shape;
using core::Vec3;

// The message of the ConfigError that loading `yaml` throws; a test failure if none is thrown.
std::string error_of(const std::string& yaml, const std::vector<std::string>& overrides = {}) {
  try {
    load_scene_string(yaml, "test.yaml", overrides);
  } catch (const ConfigError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a ConfigError: " << e.what();
    return {};
  }
  ADD_FAILURE() << "no ConfigError for:\n" << yaml;
  return {};
}

// Every part must occur in the message (each reported separately when missing).
void expect_contains(const std::string& message, const std::vector<std::string>& parts) {
  for (const std::string& part : parts) {
    EXPECT_NE(message.find(part), std::string::npos)
        << "missing \"" << part << "\" in:\n  " << message;
  }
}

// A valid one-body scene to build error cases on.
const std::string kOneBody =
    "bodies:\n"
    "  - name: ball\n"
    "    shape: {sphere: {radius: 0.04}}\n";

void expect_material_eq(const core::Material& a, const core::Material& b) {
  EXPECT_EQ(a.mass_kg, b.mass_kg);
  EXPECT_EQ(a.k1_n_per_m, b.k1_n_per_m);
  EXPECT_EQ(a.k2_n_per_m, b.k2_n_per_m);
  EXPECT_EQ(a.gamma_ns_per_m, b.gamma_ns_per_m);
  EXPECT_EQ(a.yield_ratio, b.yield_ratio);
  EXPECT_EQ(a.break_ratio, b.break_ratio);
}

void expect_quat_near(const core::Quat& actual, const core::Quat& expected) {
  // q and -q are the same rotation.
  EXPECT_NEAR(std::abs(actual.dot(expected)), 1.0, 1e-12)
      << "got " << actual.coeffs().transpose() << ", expected " << expected.coeffs().transpose();
}

constexpr double kDeg = std::numbers::pi / 180.0;

// ---- a full valid scene -----------------------------------------------------------------------

const std::string kFull = R"(name: drop_test
dt: 0.0005
duration: 1.5
gravity: [0, 0, -9.81]
floor: {enabled: false, height: -0.25}
contact: {enabled: false, distance_ratio: 0.5, max_pairs_per_mass: 12, skin_ratio: 0.3, build_substeps: 6}
solver: {integrator: implicit, substeps: 5, substep_safety: 0.7, max_substeps: 20, max_iterations: 80,
         tolerance: 1.0e-6}
classifier:
  smash_max_largest_share: 0.4
  disunion_max_largest_share: 0.8
  crush_min_shape_change: 0.2
  stability_max_yielded: 0.02
materials:
  clay: {mass: 2.0e-4, k1: 50, k2: 0.5, gamma: 0.02, yield_ratio: 1.01, break_ratio: 1.02}
  soft: {k1: 10}
bodies:
  - name: ball
    material: clay
    spacing: 0.01
    shape: {sphere: {radius: 0.04, offset: [0.01, 0, 0]}}
    position: [0, 0, 0.05]
    rotation_deg: [90, 0, 0]
    velocity: [0, 0, -0.6]
    angular_velocity: [0, 0, 1]
  - name: block
    material: {k1: 100, yield_ratio: 1.2, break_ratio: 1.5}
    spacing: 0.02
    shape:
      difference:
        of:
          - box: {size: [0.2, 0.2, 0.1]}
          - cylinder: {radius: 0.02, length: 0.1, rotation_deg: [0, 90, 0]}
        offset: [0, 0, 0.01]
        rotation_deg: [0, 0, 45]
    position: [0, 0, -0.2]
    rotation_deg: [90, 0, 90]
    drive: {handle_fraction: 0.1, velocity: [0, 0, 0.5]}
  - name: bits
    shape:
      union:
        - {box: {masses: [3, 4, 5]}}
        - {capsule: {radius: 0.01, length: 0}}
)";

TEST(ConfigSceneLoader, FullSceneTopLevelValues) {
  const core::SceneDesc s = load_scene_string(kFull, "full.yaml");
  EXPECT_EQ(s.name, "drop_test");
  EXPECT_EQ(s.dt_s, 0.0005);
  EXPECT_EQ(s.duration_s, 1.5);
  EXPECT_EQ(s.gravity_m_per_s2, Vec3(0, 0, -9.81));
  EXPECT_FALSE(s.floor.enabled);
  EXPECT_EQ(s.floor.height_m, -0.25);
  EXPECT_FALSE(s.contact.enabled);
  EXPECT_EQ(s.contact.distance_ratio, 0.5);
  EXPECT_EQ(s.contact.max_pairs_per_mass, 12);
  EXPECT_EQ(s.contact.skin_ratio, 0.3);
  EXPECT_EQ(s.contact.build_substeps, 6);
  EXPECT_EQ(s.solver.integrator, core::Integrator::kImplicit);
  EXPECT_EQ(s.solver.substeps, 5);
  EXPECT_EQ(s.solver.substep_safety, 0.7);
  EXPECT_EQ(s.solver.max_substeps, 20);
  EXPECT_EQ(s.solver.max_iterations, 80);
  EXPECT_EQ(s.solver.tolerance, 1e-6);
  EXPECT_EQ(s.classifier.smash_max_largest_share, 0.4);
  EXPECT_EQ(s.classifier.disunion_max_largest_share, 0.8);
  EXPECT_EQ(s.classifier.crush_min_shape_change, 0.2);
  EXPECT_EQ(s.classifier.stability_max_yielded, 0.02);
  ASSERT_EQ(s.bodies.size(), 3u);
}

TEST(ConfigSceneLoader, FullSceneNamedMaterialAndPlacedSphere) {
  const core::SceneDesc s = load_scene_string(kFull, "full.yaml");
  ASSERT_EQ(s.bodies.size(), 3u);
  const core::BodyDesc& ball = s.bodies[0];
  EXPECT_EQ(ball.name, "ball");
  EXPECT_EQ(ball.material_name, "clay");
  expect_material_eq(ball.material, core::Material{2e-4, 50, 0.5, 0.02, 1.01, 1.02});
  EXPECT_EQ(ball.spacing_m, 0.01);
  EXPECT_EQ(ball.shape.kind, Shape::Kind::kSphere);
  EXPECT_EQ(ball.shape.radius_m, 0.04);
  EXPECT_EQ(ball.shape.offset_m, Vec3(0.01, 0, 0));
  expect_quat_near(ball.shape.rotation, core::Quat::Identity());
  EXPECT_EQ(ball.position_m, Vec3(0, 0, 0.05));
  expect_quat_near(ball.orientation, core::Quat(Eigen::AngleAxisd(90 * kDeg, Vec3::UnitX())));
  EXPECT_EQ(ball.velocity_m_per_s, Vec3(0, 0, -0.6));
  EXPECT_EQ(ball.angular_velocity_rad_per_s, Vec3(0, 0, 1));
  EXPECT_EQ(ball.drive_handle_fraction, core::BodyDesc{}.drive_handle_fraction);
}

TEST(ConfigSceneLoader, FullSceneInlineMaterialDifferenceAndDrive) {
  const core::SceneDesc s = load_scene_string(kFull, "full.yaml");
  ASSERT_EQ(s.bodies.size(), 3u);
  const core::BodyDesc& block = s.bodies[1];
  EXPECT_EQ(block.name, "block");
  EXPECT_EQ(block.material_name, "");
  core::Material expected;  // inline keys over the defaults
  expected.k1_n_per_m = 100;
  expected.yield_ratio = 1.2;
  expected.break_ratio = 1.5;
  expect_material_eq(block.material, expected);
  EXPECT_EQ(block.spacing_m, 0.02);
  const Shape& d = block.shape;
  EXPECT_EQ(d.kind, Shape::Kind::kDifference);
  EXPECT_EQ(d.offset_m, Vec3(0, 0, 0.01));
  expect_quat_near(d.rotation, core::Quat(Eigen::AngleAxisd(45 * kDeg, Vec3::UnitZ())));
  ASSERT_EQ(d.children.size(), 2u);
  EXPECT_EQ(d.children[0].kind, Shape::Kind::kBox);
  EXPECT_EQ(d.children[0].box_size_m, Vec3(0.2, 0.2, 0.1));
  EXPECT_EQ(d.children[0].box_masses, (std::array<int, 3>{0, 0, 0}));
  EXPECT_EQ(d.children[1].kind, Shape::Kind::kCylinder);
  EXPECT_EQ(d.children[1].radius_m, 0.02);
  EXPECT_EQ(d.children[1].length_m, 0.1);
  expect_quat_near(d.children[1].rotation,
                   core::Quat(Eigen::AngleAxisd(90 * kDeg, Vec3::UnitY())));
  EXPECT_EQ(block.position_m, Vec3(0, 0, -0.2));
  EXPECT_EQ(block.drive_handle_fraction, 0.1);
  EXPECT_EQ(block.drive_velocity_m_per_s, Vec3(0, 0, 0.5));
}

TEST(ConfigSceneLoader, ToolDriveDurationAndToolContactKeys) {
  const core::SceneDesc s = load_scene_string(R"(name: t
contact: {tool_distance_ratio: 0.9, tool_stiffness: 250, tool_damping: 0.1}
bodies:
  - name: probe
    shape: {capsule: {radius: 0.01, length: 0.04}}
    tool: {handle_fraction: 0.4, stiffness: 150, damping: 0.5, max_force: 3.3}
  - name: pusher
    shape: {sphere: {radius: 0.02}}
    drive: {handle_fraction: 0.5, velocity: [0, 0, -0.1], duration: 0.25}
)", "t.yaml");
  EXPECT_DOUBLE_EQ(s.contact.tool_distance_ratio, 0.9);
  EXPECT_DOUBLE_EQ(s.contact.tool_stiffness_n_per_m, 250);
  EXPECT_DOUBLE_EQ(s.contact.tool_damping_ns_per_m, 0.1);
  EXPECT_TRUE(s.contact.tool_surface);  // the default
  ASSERT_EQ(s.bodies.size(), 2u);
  EXPECT_TRUE(s.bodies[0].tool.enabled);
  EXPECT_DOUBLE_EQ(s.bodies[0].tool.handle_fraction, 0.4);
  EXPECT_DOUBLE_EQ(s.bodies[0].tool.stiffness_n_per_m, 150);
  EXPECT_DOUBLE_EQ(s.bodies[0].tool.damping_ns_per_m, 0.5);
  EXPECT_DOUBLE_EQ(s.bodies[0].tool.max_force_n, 3.3);
  EXPECT_DOUBLE_EQ(core::BodyDesc{}.tool.max_force_n, 0.0);  // no limit by default
  EXPECT_FALSE(s.bodies[1].tool.enabled);
  EXPECT_DOUBLE_EQ(s.bodies[1].drive_duration_s, 0.25);
  EXPECT_TRUE(std::isinf(core::BodyDesc{}.drive_duration_s));
}

TEST(ConfigSceneLoader, ToolErrors) {
  const std::string both = R"(bodies:
  - name: b
    shape: {sphere: {radius: 0.02}}
    drive: {handle_fraction: 0.5}
    tool: {}
)";
  expect_contains(error_of(both), {"test.yaml:5", "bodies[0].tool", "both a drive and a tool"});
  const std::string zero = R"(bodies:
  - name: b
    shape: {sphere: {radius: 0.02}}
    tool: {handle_fraction: 0}
)";
  expect_contains(error_of(zero), {"test.yaml:4", "bodies[0].tool.handle_fraction", "(0, 1]"});
  const std::string negative = R"(bodies:
  - name: b
    shape: {sphere: {radius: 0.02}}
    tool: {max_force: -1}
)";
  expect_contains(error_of(negative), {"test.yaml:4", "bodies[0].tool.max_force", "allowed"});
}

TEST(ConfigSceneLoader, SolverIntegratorAndSubsteps) {
  const core::SceneDesc def = load_scene_string("bodies: [{name: b, shape: {sphere: {radius: 0.02}}}]\n", "t.yaml");
  EXPECT_EQ(def.solver.integrator, core::Integrator::kSymplectic);
  EXPECT_EQ(def.solver.substeps, 0);
  const core::SceneDesc s = load_scene_string("solver: {integrator: symplectic, substeps: 3}\nbodies: [{name: b, shape: {sphere: {radius: 0.02}}}]\n", "t.yaml");
  EXPECT_EQ(s.solver.integrator, core::Integrator::kSymplectic);
  EXPECT_EQ(s.solver.substeps, 3);
  expect_contains(error_of("solver: {integrator: rk4}\nbodies: [{name: b, shape: {sphere: {radius: 0.02}}}]\n"),
                  {"test.yaml:1", "solver.integrator", "rk4", "symplectic or implicit"});
  expect_contains(error_of("solver: {substeps: -1}\nbodies: [{name: b, shape: {sphere: {radius: 0.02}}}]\n"), {"solver.substeps", "[0, 1000]"});
  expect_contains(error_of("solver: {substep_safety: 0}\nbodies: [{name: b, shape: {sphere: {radius: 0.02}}}]\n"), {"solver.substep_safety", "(0, 1]"});
  expect_contains(error_of("solver: {max_substeps: 0}\nbodies: [{name: b, shape: {sphere: {radius: 0.02}}}]\n"), {"solver.max_substeps", "[1, 1000]"});
  expect_contains(error_of("contact: {skin_ratio: 3}\nbodies: [{name: b, shape: {sphere: {radius: 0.02}}}]\n"), {"contact.skin_ratio", "[0, 2]"});
  expect_contains(error_of("contact: {build_substeps: 0}\nbodies: [{name: b, shape: {sphere: {radius: 0.02}}}]\n"), {"contact.build_substeps", "[1, 16]"});
  expect_contains(error_of("contact: {build_substeps: 17}\nbodies: [{name: b, shape: {sphere: {radius: 0.02}}}]\n"), {"contact.build_substeps", "[1, 16]"});
  expect_contains(error_of("classifier: {crush_min_shape_change: -0.1}\nbodies: [{name: b, shape: {sphere: {radius: 0.02}}}]\n"),
                  {"classifier.crush_min_shape_change", "[0, 10]"});
}

TEST(ConfigSceneLoader, CenterOfMassDrive) {
  const core::SceneDesc s = load_scene_string(R"(bodies:
  - name: d
    shape: {sphere: {radius: 0.02}}
    drive: {hold: center_of_mass, velocity: [0, 0, -0.3], duration: 0.15}
)", "t.yaml");
  ASSERT_EQ(s.bodies.size(), 1u);
  EXPECT_TRUE(s.bodies[0].drive_center_of_mass);
  EXPECT_EQ(s.bodies[0].drive_handle_fraction, 0.0);
  EXPECT_EQ(s.bodies[0].drive_velocity_m_per_s, Vec3(0, 0, -0.3));
  EXPECT_DOUBLE_EQ(s.bodies[0].drive_duration_s, 0.15);
  expect_contains(error_of(R"(bodies:
  - name: d
    shape: {sphere: {radius: 0.02}}
    drive: {hold: center_of_mass, handle_fraction: 0.5}
)"),
                  {"test.yaml:4", "bodies[0].drive.handle_fraction", "no handle_fraction"});
  expect_contains(error_of(R"(bodies:
  - name: d
    shape: {sphere: {radius: 0.02}}
    drive: {hold: hand}
)"),
                  {"bodies[0].drive.hold", "handle or center_of_mass"});
  expect_contains(error_of(R"(bodies:
  - name: d
    shape: {sphere: {radius: 0.02}}
    drive: {hold: center_of_mass}
    tool: {}
)"),
                  {"bodies[0].tool", "both a drive and a tool"});
}

TEST(ConfigSceneLoader, RotationsAreAboutFixedXThenYThenZ) {
  const core::SceneDesc s = load_scene_string(kFull, "full.yaml");
  ASSERT_EQ(s.bodies.size(), 3u);
  // [90, 0, 90]: x by 90 deg, then the fixed z by 90 deg. y -> z -> z; x -> x -> y.
  const core::Quat& q = s.bodies[1].orientation;
  EXPECT_NEAR((q * Vec3::UnitY() - Vec3::UnitZ()).norm(), 0.0, 1e-12);
  EXPECT_NEAR((q * Vec3::UnitX() - Vec3::UnitY()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(q.norm(), 1.0, 1e-15);
}

TEST(ConfigSceneLoader, FullSceneUnionAndDefaultsForOmittedBodyKeys) {
  const core::SceneDesc s = load_scene_string(kFull, "full.yaml");
  ASSERT_EQ(s.bodies.size(), 3u);
  const core::BodyDesc& bits = s.bodies[2];
  const core::BodyDesc def;
  EXPECT_EQ(bits.material_name, def.material_name);
  expect_material_eq(bits.material, def.material);
  EXPECT_EQ(bits.spacing_m, def.spacing_m);
  EXPECT_EQ(bits.position_m, def.position_m);
  expect_quat_near(bits.orientation, def.orientation);
  EXPECT_EQ(bits.velocity_m_per_s, def.velocity_m_per_s);
  EXPECT_EQ(bits.angular_velocity_rad_per_s, def.angular_velocity_rad_per_s);
  EXPECT_EQ(bits.drive_handle_fraction, def.drive_handle_fraction);
  EXPECT_EQ(bits.drive_velocity_m_per_s, def.drive_velocity_m_per_s);
  const Shape& u = bits.shape;
  EXPECT_EQ(u.kind, Shape::Kind::kUnion);
  EXPECT_EQ(u.offset_m, Vec3::Zero());
  ASSERT_EQ(u.children.size(), 2u);
  EXPECT_EQ(u.children[0].kind, Shape::Kind::kBox);
  EXPECT_EQ(u.children[0].box_masses, (std::array<int, 3>{3, 4, 5}));
  EXPECT_EQ(u.children[1].kind, Shape::Kind::kCapsule);
  EXPECT_EQ(u.children[1].radius_m, 0.01);
  EXPECT_EQ(u.children[1].length_m, 0.0);
}

TEST(ConfigSceneLoader, OmittedTopLevelKeysKeepTheStructDefaults) {
  const core::SceneDesc s = load_scene_string(kOneBody, "min.yaml");
  const core::SceneDesc def;
  EXPECT_EQ(s.name, def.name);
  EXPECT_EQ(s.dt_s, def.dt_s);
  EXPECT_EQ(s.duration_s, def.duration_s);
  EXPECT_EQ(s.gravity_m_per_s2, def.gravity_m_per_s2);
  EXPECT_EQ(s.floor.enabled, def.floor.enabled);
  EXPECT_EQ(s.floor.height_m, def.floor.height_m);
  EXPECT_EQ(s.contact.enabled, def.contact.enabled);
  EXPECT_EQ(s.contact.distance_ratio, def.contact.distance_ratio);
  EXPECT_EQ(s.contact.max_pairs_per_mass, def.contact.max_pairs_per_mass);
  EXPECT_EQ(s.solver.max_iterations, def.solver.max_iterations);
  EXPECT_EQ(s.solver.tolerance, def.solver.tolerance);
  EXPECT_EQ(s.classifier.smash_max_largest_share, def.classifier.smash_max_largest_share);
  EXPECT_EQ(s.classifier.disunion_max_largest_share, def.classifier.disunion_max_largest_share);
  EXPECT_EQ(s.classifier.crush_min_shape_change, def.classifier.crush_min_shape_change);
  EXPECT_EQ(s.solver.integrator, def.solver.integrator);
  EXPECT_EQ(s.solver.substeps, def.solver.substeps);
  EXPECT_EQ(s.contact.skin_ratio, def.contact.skin_ratio);
  EXPECT_EQ(s.classifier.stability_max_yielded, def.classifier.stability_max_yielded);
  ASSERT_EQ(s.bodies.size(), 1u);
  expect_material_eq(s.bodies[0].material, core::Material{});
  // A partly given section keeps the defaults of the keys it leaves out.
  const core::SceneDesc p = load_scene_string("solver: {tolerance: 0.5}\n" + kOneBody, "p.yaml");
  EXPECT_EQ(p.solver.tolerance, 0.5);
  EXPECT_EQ(p.solver.max_iterations, def.solver.max_iterations);
}

// ---- errors -----------------------------------------------------------------------------------

TEST(ConfigSceneLoader, OutOfRangeNumberNamesLineColumnPathValueAndRange) {
  const std::string yaml =
      "dt: 0.001\n"
      "materials:\n"
      "  clay: {k1: -3}\n" +
      kOneBody;
  EXPECT_EQ(error_of(yaml),
            "test.yaml:3:14: materials.clay.k1 = -3: out of range, allowed (0, 1e9] N/m");
  expect_contains(error_of("contact: {tool_thickness_ratio: -0.1}\n" + kOneBody),
                  {"test.yaml:1:33:", "contact.tool_thickness_ratio = -0.1", "out of range, allowed [0, 1]"});
  expect_contains(error_of("contact: {tool_surface: 3}\n" + kOneBody), {"contact.tool_surface"});
  expect_contains(error_of("dt: 0.5\n" + kOneBody),
                  {"test.yaml:1:5:", "dt = 0.5", "out of range, allowed (0, 0.01] s"});
  expect_contains(error_of("solver: {max_iterations: 0}\n" + kOneBody),
                  {"test.yaml:1:26:", "solver.max_iterations = 0", "allowed [1, 100000]"});
}

TEST(ConfigSceneLoader, InlineMaterialErrorUsesTheBodyIndexPath) {
  const std::string yaml =
      "bodies:\n"
      "  - name: ball\n"
      "    material: {mass: 0}\n"
      "    shape: {sphere: {radius: 0.04}}\n";
  EXPECT_EQ(error_of(yaml),
            "test.yaml:3:22: bodies[0].material.mass = 0: out of range, allowed (0, 1000] kg");
}

TEST(ConfigSceneLoader, WrongTypeSaysWhatWasExpectedAndWhatCame) {
  expect_contains(error_of("dt: [1, 2]\n" + kOneBody),
                  {"test.yaml:1:5:", "dt = [1, 2]", "expected a number, got a sequence"});
  expect_contains(error_of("solver: {max_iterations: 2.5}\n" + kOneBody),
                  {"test.yaml:1:26:", "solver.max_iterations = 2.5", "expected an integer"});
  expect_contains(error_of("dt: \"0.001\"\n" + kOneBody),
                  {"test.yaml:1:5:", "expected a number, got a quoted string"});
  expect_contains(error_of("floor: {enabled: yes please}\n" + kOneBody),
                  {"test.yaml:1:18:", "floor.enabled = yes please", "expected true or false"});
  expect_contains(error_of("floor: 3\n" + kOneBody),
                  {"test.yaml:1:8:", "floor = 3", "expected a map"});
  expect_contains(error_of("gravity: [0, 0]\n" + kOneBody),
                  {"test.yaml:1:10:", "gravity = [0, 0]", "expected 3 numbers, got 2"});
  expect_contains(error_of("gravity: [0, 0, x]\n" + kOneBody),
                  {"test.yaml:1:17:", "gravity[2] = x", "expected a number"});
  expect_contains(error_of("dt:\n" + kOneBody), {"test.yaml:1:1:", "dt = null", "got no value"});
  expect_contains(error_of("floor: {height: nan}\n" + kOneBody),
                  {"test.yaml:1:17:", "floor.height = nan", "expected a finite number"});
  expect_contains(error_of("floor: {height: .inf}\n" + kOneBody),
                  {"test.yaml:1:17:", "floor.height = .inf", "expected a number"});
}

TEST(ConfigSceneLoader, UnknownTopLevelKeyListsAllowedKeysAndSuggests) {
  const std::string msg = error_of(kOneBody + "gravty: [0, 0, -9.81]\n");
  expect_contains(msg, {"test.yaml:4:1:", "gravty: unknown key", "did you mean 'gravity'?",
                        "allowed keys: name, dt, duration, gravity"});
}

TEST(ConfigSceneLoader, UnknownNestedKeys) {
  const std::string body_key =
      "bodies:\n"
      "  - name: ball\n"
      "    shape: {sphere: {radius: 0.04}}\n"
      "    velocty: [0, 0, 1]\n";
  expect_contains(error_of(body_key), {"test.yaml:4:5:", "bodies[0].velocty: unknown key",
                                       "did you mean 'velocity'?", "allowed keys: name, material"});
  const std::string shape_key =
      "bodies:\n"
      "  - name: ball\n"
      "    shape: {sphere: {radius: 0.04, radios: 1}}\n";
  expect_contains(error_of(shape_key),
                  {"test.yaml:3:36:", "bodies[0].shape.sphere.radios: unknown key",
                   "allowed keys: radius, offset, rotation_deg"});
  const std::string kind =
      "bodies:\n"
      "  - name: ball\n"
      "    shape: {shpere: {radius: 0.04}}\n";
  expect_contains(error_of(kind), {"test.yaml:3:13:", "bodies[0].shape.shpere: unknown key",
                                   "did you mean 'sphere'?"});
  expect_contains(error_of("solver: {max_iteration: 3}\n" + kOneBody),
                  {"test.yaml:1:10:", "solver.max_iteration", "did you mean 'max_iterations'?"});
}

TEST(ConfigSceneLoader, MissingRequiredKeys) {
  EXPECT_EQ(error_of("name: x\ndt: 0.001\n"), "test.yaml:1:1: missing required key 'bodies'");
  const std::string no_shape =
      "bodies:\n"
      "  - name: ball\n"
      "    spacing: 0.01\n";
  EXPECT_EQ(error_of(no_shape), "test.yaml:2:5: bodies[0]: missing required key 'shape'");
  const std::string no_name =
      "bodies:\n"
      "  - name: ball\n"
      "    shape: {sphere: {radius: 0.04}}\n"
      "  - shape: {sphere: {radius: 0.04}}\n";
  EXPECT_EQ(error_of(no_name), "test.yaml:4:5: bodies[1]: missing required key 'name'");
  const std::string no_radius =
      "bodies:\n"
      "  - name: ball\n"
      "    shape: {sphere: {offset: [0, 0, 0]}}\n";
  expect_contains(error_of(no_radius),
                  {"test.yaml:3:21:", "bodies[0].shape.sphere: missing required key 'radius'"});
  expect_contains(error_of("bodies: []\n"),
                  {"test.yaml:1:9:", "bodies = []", "expected at least 1 element, got 0"});
}

TEST(ConfigSceneLoader, UnknownMaterialListsTheDefinedOnes) {
  const std::string yaml =
      "materials:\n"
      "  clay: {}\n"
      "  rubber: {k1: 100}\n"
      "bodies:\n"
      "  - name: ball\n"
      "    material: steel\n"
      "    shape: {sphere: {radius: 0.04}}\n";
  EXPECT_EQ(error_of(yaml),
            "test.yaml:6:15: bodies[0].material = steel: unknown material; defined materials: "
            "clay, rubber");
}

TEST(ConfigSceneLoader, DuplicateBodyName) {
  const std::string yaml =
      "bodies:\n"
      "  - name: ball\n"
      "    shape: {sphere: {radius: 0.04}}\n"
      "  - name: ball\n"
      "    shape: {sphere: {radius: 0.04}}\n";
  EXPECT_EQ(error_of(yaml),
            "test.yaml:4:11: bodies[1].name = ball: duplicate body name, also used by bodies[0] "
            "at test.yaml:2:11");
}

TEST(ConfigSceneLoader, BreakRatioMustExceedYieldRatio) {
  const std::string yaml =
      "materials:\n"
      "  clay: {yield_ratio: 1.2, break_ratio: 1.1}\n" +
      kOneBody;
  EXPECT_EQ(error_of(yaml),
            "test.yaml:2:41: materials.clay.break_ratio = 1.1: out of range, allowed "
            "(yield_ratio, 100] = (1.2, 100] (yield_ratio = 1.2 at test.yaml:2:23)");
  // With break_ratio left at its default, the yield_ratio that was written is blamed.
  const std::string msg = error_of("materials:\n  clay: {yield_ratio: 5}\n" + kOneBody);
  expect_contains(msg, {"test.yaml:2:23:", "materials.clay.yield_ratio = 5",
                        "allowed (1, break_ratio) = (1, ", "the default"});
  expect_contains(error_of("materials:\n  clay: {k1: 10, k2: 20}\n" + kOneBody),
                  {"test.yaml:2:22:", "materials.clay.k2 = 20", "allowed [0, k1] = [0, 10] N/m"});
  expect_contains(error_of("classifier: {smash_max_largest_share: 0.6, "
                           "disunion_max_largest_share: 0.5}\n" +
                           kOneBody),
                  {"classifier.disunion_max_largest_share = 0.5",
                   "allowed [smash_max_largest_share, 1] = [0.6, 1]"});
}

// Friction (docs/scenes.md, "Materials"): both coefficients in [0, 5], dynamic at most static, in
// a material of either kind; each refusal names the key path, the value and the allowed range.
TEST(ConfigSceneLoader, FrictionKeysAreReadInEitherKindOfMaterial) {
  const core::SceneDesc s = load_scene_string(
      "materials:\n"
      "  rubber: {k1: 100, friction_static: 0.9, friction_dynamic: 0.7}\n"
      "  steel: {youngs_modulus: 2e5, density: 1000, friction_static: 0.3, friction_dynamic: 0.2}\n"
      "bodies:\n"
      "  - {name: a, material: rubber, shape: {sphere: {radius: 0.04}}}\n"
      "  - {name: b, material: steel, shape: {sphere: {radius: 0.04}}, position: [1, 0, 0]}\n"
      "  - {name: c, shape: {sphere: {radius: 0.04}}, position: [2, 0, 0]}\n",
      "f.yaml");
  EXPECT_EQ(s.bodies[0].material.friction_static, 0.9);
  EXPECT_EQ(s.bodies[0].material.friction_dynamic, 0.7);
  EXPECT_EQ(s.bodies[0].material.k1_n_per_m, 100.0);
  EXPECT_EQ(s.bodies[1].material.friction_static, 0.3);
  EXPECT_EQ(s.bodies[1].material.friction_dynamic, 0.2);
  EXPECT_EQ(s.bodies[2].material.friction_static, 0.0);  // the default: frictionless
  EXPECT_EQ(s.bodies[2].material.friction_dynamic, 0.0);
  // An override reaches them as every material key.
  const core::SceneDesc o = load_scene_string(
      "materials:\n  rubber: {k1: 100}\nbodies:\n  - {name: a, material: rubber, shape: {sphere: {radius: 0.04}}}\n",
      "o.yaml", {"materials.rubber.friction_static=0.5", "materials.rubber.friction_dynamic=0.5"});
  EXPECT_EQ(o.bodies[0].material.friction_static, 0.5);
  EXPECT_EQ(o.bodies[0].material.friction_dynamic, 0.5);
}

TEST(ConfigSceneLoader, FrictionRefusesNegativeValues) {
  expect_contains(error_of("materials:\n  clay: {friction_static: -0.1}\n" + kOneBody),
                  {"test.yaml:2:27:", "materials.clay.friction_static = -0.1", "out of range, allowed [0, 5]"});
  expect_contains(error_of("materials:\n  clay: {friction_static: 0.5, friction_dynamic: -0.2}\n" + kOneBody),
                  {"materials.clay.friction_dynamic = -0.2", "out of range, allowed [0, 5]"});
}

TEST(ConfigSceneLoader, FrictionRefusesNaNAndInfinity) {
  expect_contains(error_of("materials:\n  clay: {friction_static: nan}\n" + kOneBody),
                  {"test.yaml:2:27:", "materials.clay.friction_static = nan", "expected a finite number"});
  expect_contains(error_of("materials:\n  clay: {friction_dynamic: .inf}\n" + kOneBody),
                  {"materials.clay.friction_dynamic = .inf", "expected a number"});
}

TEST(ConfigSceneLoader, FrictionRefusesAbsurdlyLargeValues) {
  expect_contains(error_of("materials:\n  clay: {friction_static: 50, friction_dynamic: 40}\n" + kOneBody),
                  {"materials.clay.friction_static = 50", "out of range, allowed [0, 5]"});
}

TEST(ConfigSceneLoader, FrictionRefusesDynamicAboveStatic) {
  EXPECT_EQ(error_of("materials:\n  clay: {friction_static: 0.3, friction_dynamic: 0.5}\n" + kOneBody),
            "test.yaml:2:50: materials.clay.friction_dynamic = 0.5: out of range, allowed "
            "[0, friction_static] = [0, 0.3] (friction_static = 0.3 at test.yaml:2:27)");
  // Dynamic alone, with static left at its default 0.
  expect_contains(error_of("materials:\n  clay: {friction_dynamic: 0.2}\n" + kOneBody),
                  {"materials.clay.friction_dynamic = 0.2", "[0, friction_static] = [0, 0]", "the default"});
  // In a body's inline material, and in a material in physical units.
  expect_contains(error_of("bodies:\n  - name: ball\n    material: {friction_static: 0.1, friction_dynamic: 0.2}\n"
                           "    shape: {sphere: {radius: 0.04}}\n"),
                  {"bodies[0].material.friction_dynamic = 0.2", "[0, friction_static] = [0, 0.1]"});
  expect_contains(error_of("materials:\n  steel: {youngs_modulus: 2e5, density: 1000, friction_static: 0.1, "
                           "friction_dynamic: 0.2}\n" + kOneBody),
                  {"materials.steel.friction_dynamic = 0.2", "[0, friction_static] = [0, 0.1]"});
}

TEST(ConfigSceneLoader, BoxTakesExactlyOneOfMassesAndSize) {
  const std::string both =
      "bodies:\n"
      "  - name: ball\n"
      "    shape: {box: {masses: [3, 3, 3], size: [0.1, 0.1, 0.1]}}\n";
  expect_contains(error_of(both), {"test.yaml:3:18:", "bodies[0].shape.box = {masses: [3, 3, 3]",
                                   "give either masses or size, not both"});
  const std::string neither =
      "bodies:\n"
      "  - name: ball\n"
      "    shape: {box: {offset: [0, 0, 0]}}\n";
  expect_contains(error_of(neither), {"test.yaml:3:18:", "missing masses [nx, ny, nz] or size"});
  const std::string bad_count =
      "bodies:\n"
      "  - name: ball\n"
      "    shape: {box: {masses: [3, 0, 3]}}\n";
  EXPECT_EQ(error_of(bad_count), "test.yaml:3:31: bodies[0].shape.box.masses[1] = 0: out of "
                                 "range, allowed [1, 1000] masses");
}

TEST(ConfigSceneLoader, ShapeStructureErrors) {
  const std::string two_kinds =
      "bodies:\n"
      "  - name: ball\n"
      "    shape: {sphere: {radius: 1}, box: {masses: [1, 1, 1]}}\n";
  expect_contains(error_of(two_kinds),
                  {"test.yaml:3:12:", "bodies[0].shape", "a shape has exactly one kind, got 2"});
  const std::string short_difference =
      "bodies:\n"
      "  - name: ball\n"
      "    shape: {difference: [{sphere: {radius: 0.04}}]}\n";
  expect_contains(error_of(short_difference),
                  {"test.yaml:3:25:", "bodies[0].shape.difference",
                   "expected at least 2 elements, got 1"});
  const std::string deep_error =
      "bodies:\n"
      "  - name: ball\n"
      "    shape:\n"
      "      union:\n"
      "        of:\n"
      "          - sphere: {radius: 0.04}\n"
      "          - cylinder: {radius: 0.02, length: 0}\n";
  EXPECT_EQ(error_of(deep_error), "test.yaml:7:46: bodies[0].shape.union.of[1].cylinder.length = "
                                  "0: out of range, allowed (0, 10] m");
}

TEST(ConfigSceneLoader, SyntaxErrorNamesTheLine) {
  const std::string yaml =
      "name: x\n"
      "bodies:\n"
      "  - name: ball\n"
      "    shape: {sphere: {radius: 0.04}\n"
      "    velocity: [0, 0, 1]\n";
  const std::string msg = error_of(yaml);
  expect_contains(msg, {"test.yaml:", "YAML syntax error"});
  // The unclosed flow map opened on line 4; yaml-cpp notices it there or on the next line.
  EXPECT_TRUE(msg.rfind("test.yaml:4:", 0) == 0 || msg.rfind("test.yaml:5:", 0) == 0) << msg;
  expect_contains(error_of("name: x\n  bad indent: 1\n" + kOneBody),
                  {"test.yaml:2:", "YAML syntax error"});
  expect_contains(error_of(kOneBody + "---\nname: y\n"), {"test.yaml:5:", "second YAML document"});
}

// Found by tests/fuzz/fuzz_scene (regressions/fuzz_scene): yaml-cpp 0.7's LoadAll never returns
// on a ',' where a document's node may stand; the loader must refuse such a text, not hang.
TEST(ConfigSceneLoader, AStrayCommaIsRefusedNotAHang) {
  for (const std::string& yaml : {std::string(","), std::string(",'"), std::string("\"a\" ,"),
                                  std::string("&x ,"), std::string("# c\n  , x"),
                                  kOneBody + "---\n,"}) {
    const std::string msg = error_of(yaml);
    EXPECT_EQ(msg.rfind("test.yaml:", 0), 0u) << yaml << ": " << msg;
  }
}

TEST(ConfigSceneLoader, DuplicateKeyInAMap) {
  expect_contains(error_of("dt: 0.001\n" + kOneBody + "dt: 0.002\n"),
                  {"test.yaml:5:1:", "dt: duplicate key, first given at test.yaml:1:5"});
}

TEST(ConfigSceneLoader, TooLargeSceneIsRefusedBeforeBuilding) {
  const std::string yaml =
      "bodies:\n"
      "  - name: ball\n"
      "    spacing: 1.0e-3\n"
      "    shape: {sphere: {radius: 1}}\n";
  expect_contains(error_of(yaml), {"test.yaml:3:14:", "bodies[0].spacing = 1.0e-3",
                                   "scene too large", "limit is 2000000"});
  // 120^3 = 1.7e6 masses is fine alone; twice that is not (counted over the whole scene).
  const std::string one = "  - name: a\n    shape: {box: {masses: [120, 120, 120]}}\n";
  EXPECT_NO_THROW(load_scene_string("bodies:\n" + one, "t.yaml"));
  const std::string two = "  - name: b\n    shape: {box: {masses: [120, 120, 120]}}\n";
  expect_contains(error_of("bodies:\n" + one + two),
                  {"test.yaml:5:12:", "bodies[1].shape", "scene too large"});
}

// ---- files ------------------------------------------------------------------------------------

class ConfigSceneFile : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = ::testing::TempDir() + "kudaku_scene_" + std::to_string(::getpid()) + ".yaml";
  }
  void TearDown() override { std::remove(path_.c_str()); }
  void write(const std::string& text) { std::ofstream(path_) << text; }
  std::string path_;
};

TEST_F(ConfigSceneFile, LoadsAFileAndNamesItInErrors) {
  write("name: from_file\n" + kOneBody);
  EXPECT_EQ(load_scene_file(path_).name, "from_file");
  write("name: from_file\n" + kOneBody + "dt: -1\n");
  try {
    load_scene_file(path_);
    FAIL() << "no ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), path_ + ":5:5: dt = -1: out of range, allowed (0, 0.01] s");
  }
}

TEST_F(ConfigSceneFile, UnreadableFileNamesThePathAndTheReason) {
  const std::string missing = path_ + ".does-not-exist";
  try {
    load_scene_file(missing);
    FAIL() << "no ConfigError";
  } catch (const ConfigError& e) {
    expect_contains(e.what(), {missing, "cannot open", "No such file or directory"});
  }
  try {
    load_scene_file(::testing::TempDir());  // a directory opens but cannot be read
    FAIL() << "no ConfigError";
  } catch (const ConfigError& e) {
    expect_contains(e.what(), {"cannot read", "Is a directory"});
  }
}

// ---- --set overrides --------------------------------------------------------------------------

TEST(ConfigSceneOverrides, ChangeTheRightValues) {
  const core::SceneDesc s = load_scene_string(
      kFull, "full.yaml",
      {"bodies.ball.velocity=[0, 0, -1]", "bodies.1.position=[0,0,0.1]",
       "materials.clay.yield_ratio=1.015", "solver.max_iterations=90",
       "classifier.crush_min_shape_change=0.4", "bodies.bits.shape={box: {masses: [3,3,3]}}",
       "bodies.block.material.k1=200", "name = renamed"});
  ASSERT_EQ(s.bodies.size(), 3u);
  EXPECT_EQ(s.bodies[0].velocity_m_per_s, Vec3(0, 0, -1));
  EXPECT_EQ(s.bodies[1].position_m, Vec3(0, 0, 0.1));
  EXPECT_EQ(s.bodies[0].material.yield_ratio, 1.015);
  EXPECT_EQ(s.bodies[0].material.break_ratio, 1.02);  // the rest of the material is untouched
  EXPECT_EQ(s.solver.max_iterations, 90);
  EXPECT_EQ(s.solver.tolerance, 1e-6);
  EXPECT_EQ(s.classifier.crush_min_shape_change, 0.4);
  EXPECT_EQ(s.bodies[2].shape.kind, Shape::Kind::kBox);
  EXPECT_EQ(s.bodies[2].shape.box_masses, (std::array<int, 3>{3, 3, 3}));
  EXPECT_EQ(s.bodies[1].material.k1_n_per_m, 200);
  EXPECT_EQ(s.name, "renamed");
  // Untouched values stay as in the file.
  EXPECT_EQ(s.bodies[0].position_m, Vec3(0, 0, 0.05));
  EXPECT_EQ(s.dt_s, 0.0005);
}

TEST(ConfigSceneOverrides, ApplyInOrderAndCreateMissingMaps) {
  const core::SceneDesc s = load_scene_string(
      kOneBody, "min.yaml",
      {"dt=0.002", "dt=0.003", "floor.height=0.5", "materials.steel.k1=1000",
       "bodies.ball.material=steel"});
  EXPECT_EQ(s.dt_s, 0.003);
  EXPECT_EQ(s.floor.height_m, 0.5);
  EXPECT_EQ(s.floor.enabled, core::FloorDesc{}.enabled);
  ASSERT_EQ(s.bodies.size(), 1u);
  EXPECT_EQ(s.bodies[0].material_name, "steel");
  EXPECT_EQ(s.bodies[0].material.k1_n_per_m, 1000);
  // An empty document takes overrides too.
  const core::SceneDesc e = load_scene_string(
      "", "empty.yaml", {"bodies=[{name: a, shape: {sphere: {radius: 0.02}}}]"});
  ASSERT_EQ(e.bodies.size(), 1u);
  EXPECT_EQ(e.bodies[0].shape.radius_m, 0.02);
}

TEST(ConfigSceneOverrides, BadValueErrorsNameTheOverride) {
  EXPECT_EQ(error_of(kOneBody, {"bodies.ball.velocity=[0,0]"}),
            "--set bodies.ball.velocity: bodies[0].velocity = [0, 0]: expected 3 numbers, got 2");
  EXPECT_EQ(error_of(kOneBody, {"bodies.0.shape={box: {masses: [3,0,3]}}"}),
            "--set bodies.0.shape: bodies[0].shape.box.masses[1] = 0: out of range, allowed "
            "[1, 1000] masses");
  EXPECT_EQ(error_of(kOneBody, {"solver.max_iterations=0"}),
            "--set solver.max_iterations: solver.max_iterations = 0: out of range, allowed "
            "[1, 100000]");
  // A key an override adds is checked like any other.
  expect_contains(error_of(kOneBody, {"solver.max_iteration=5"}),
                  {"--set solver.max_iteration: solver.max_iteration: unknown key",
                   "did you mean 'max_iterations'?"});
  // A file value that an override makes invalid: the message points at both.
  expect_contains(error_of("materials:\n  clay: {break_ratio: 1.2}\n" + kOneBody,
                           {"materials.clay.yield_ratio=1.5"}),
                  {"test.yaml:2:23: materials.clay.break_ratio = 1.2",
                   "(yield_ratio = 1.5 at --set materials.clay.yield_ratio)"});
}

TEST(ConfigSceneOverrides, PathNotFound) {
  EXPECT_EQ(error_of(kOneBody, {"bodies.rock.velocity=[0,0,1]"}),
            "--set bodies.rock.velocity=[0,0,1]: no element of bodies is named 'rock'; names: "
            "ball");
  EXPECT_EQ(error_of(kOneBody, {"bodies.3.position=[0,0,0]"}),
            "--set bodies.3.position=[0,0,0]: index 3 out of range: bodies has 1 element");
  expect_contains(error_of(kOneBody, {"bodies.ball.name.first=x"}),
                  {"--set bodies.ball.name.first=x", "bodies.ball.name holds a scalar"});
}

TEST(ConfigSceneOverrides, MalformedOverrides) {
  expect_contains(error_of(kOneBody, {"solver.max_iterations"}),
                  {"--set solver.max_iterations", "malformed override, expected PATH=VALUE"});
  expect_contains(error_of(kOneBody, {"solver..tolerance=1"}),
                  {"--set solver..tolerance=1", "empty part"});
  expect_contains(error_of(kOneBody, {"gravity=[0, 0"}),
                  {"--set gravity=[0, 0", "VALUE is not valid YAML"});
}

// ---- help and the generic reader ----------------------------------------------------------------

TEST(ConfigSceneHelp, ListsEveryPathWithRangeAndDefault) {
  const std::vector<std::string> help = scene_paths_help();
  const auto line_of = [&](const std::string& path) {
    for (const std::string& l : help) {
      if (l.rfind(path + " ", 0) == 0) return l;
    }
    ADD_FAILURE() << "no help line for " << path;
    return std::string();
  };
  // Defaults are printed from the structs, whatever they currently are.
  const auto def = [](double v) { return "default " + format_number(v, 6); };
  expect_contains(line_of("dt"), {"[s]", "(0, 0.01]", def(core::SceneDesc{}.dt_s)});
  expect_contains(line_of("materials.NAME.k1"),
                  {"[N/m]", "(0, 1e9]", def(core::Material{}.k1_n_per_m)});
  expect_contains(line_of("solver.max_iterations"),
                  {"[1, 100000]", def(core::SolverDesc{}.max_iterations)});
  expect_contains(line_of("solver.tolerance"), {"(0, 1)", def(core::SolverDesc{}.tolerance)});
  expect_contains(line_of("bodies.NAME.shape.sphere.radius"), {"[m]", "(0, 10]", "required"});
  expect_contains(line_of("bodies.NAME.spacing"), {"[m]", "[1e-4, 1]"});
  expect_contains(line_of("floor.height"), {"[m]", "finite"});
  for (const std::string p : {"name", "duration", "gravity", "floor.enabled", "floor.height",
                              "contact.enabled", "contact.distance_ratio",
                              "contact.max_pairs_per_mass", "solver.tolerance",
                              "classifier.smash_max_largest_share",
                              "classifier.disunion_max_largest_share",
                              "classifier.crush_min_shape_change", "solver.integrator", "solver.substeps",
                              "solver.substep_safety", "solver.max_substeps", "contact.skin_ratio",
                              "contact.build_substeps",
                              "bodies.NAME.drive.hold",
                              "classifier.stability_max_yielded", "bodies.NAME.material.k2",
                              "bodies.NAME.position", "bodies.NAME.drive.velocity"}) {
    EXPECT_FALSE(line_of(p).empty()) << p;
  }
}

TEST(ConfigYamlFields, ReusableForOtherFiles) {
  // A server.yaml-like file read with the same reader: no scene knowledge involved.
  Document doc = Document::parse("port: 7400\nlog: {level: debug, rate: 2.5}\n", "server.yaml");
  doc.apply_override("log.rate=3");
  const MapFields m = doc.root().map({"port", "log"});
  int port = 0;
  EXPECT_TRUE(m.read("port", port, IntRange{1, 65535}));
  EXPECT_EQ(port, 7400);
  const MapFields log = m.require("log").map({"level", "rate"});
  std::string level;
  EXPECT_TRUE(log.read("level", level));
  EXPECT_EQ(level, "debug");
  double rate = 0;
  EXPECT_TRUE(log.read("rate", rate, Range::open_closed(0, 10), "Hz"));
  EXPECT_EQ(rate, 3.0);
  EXPECT_EQ(log.get("rate").where(), "--set log.rate");
  EXPECT_EQ(log.get("level").where(), "server.yaml:2:14");
  double untouched = 7;
  EXPECT_FALSE(log.read("missing", untouched, Range::finite()));
  EXPECT_EQ(untouched, 7);
  try {
    m.get("port").integer(IntRange{1, 1024});
    FAIL() << "no ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), "server.yaml:1:7: port = 7400: out of range, allowed [1, 1024]");
  }
  EXPECT_EQ(Range::closed_open(1e-4, 1e9).str(), "[1e-4, 1e9)");
  EXPECT_EQ(format_number(0.1), "0.1");
}

TEST(ConfigYamlFields, AssigningFieldsDoesNotWriteIntoTheDocument) {
  // yaml-cpp's Node::operator= writes through; a Field must rebind instead.
  Document doc = Document::parse("a: 1\nb: 2\n", "t.yaml");
  const MapFields m = doc.root().map({"a", "b"});
  Field f = m.get("a");
  f = m.get("b");
  EXPECT_EQ(f.integer(IntRange{0, 9}), 2);
  EXPECT_EQ(m.get("a").integer(IntRange{0, 9}), 1);
  EXPECT_EQ(doc.root().map({"a", "b"}).get("a").integer(IntRange{0, 9}), 1);
}

}  // namespace
}  // namespace kudaku::config
