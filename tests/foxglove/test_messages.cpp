// The Foxglove messages' CDR (client_examples/foxglove/messages.hpp): the bytes of a small
// message computed by hand from the XCDR1 rules, round trips of every member kudaku uses, and
// malformed input (cut anywhere, wrong header, bad boolean or enum, absurd counts) refused
// with a reason. That the layout is Foxglove's is checked by tests/recording
// (check_foxglove.cjs, with Foxglove's own decoder and published definitions).
#include "foxglove/messages.hpp"

#include <gtest/gtest.h>

#include <cstring>

namespace kudaku::foxglove {
namespace {

SceneUpdate sample_update() {
  SceneUpdate u;
  u.deletions.push_back({{12, 34}, DeletionType::kAll, ""});
  u.deletions.push_back({{5, 6}, DeletionType::kMatchingId, "body_3"});
  SceneEntity e;
  e.timestamp = {1'700'000'000, 123'456'789};
  e.frame_id = "world";
  e.id = "body_1";
  e.lifetime = {-2, 7};
  e.frame_locked = true;
  e.metadata = {{"name", "block"}, {"tick", "42"}, {"", ""}};
  ArrowPrimitive a;
  a.pose.position = {0.1, -0.2, 0.3};
  a.pose.orientation = {0.0, -0.5, 0.5, 0.70710678};
  a.shaft_length = 0.03;
  a.shaft_diameter = 0.001;
  a.head_length = 0.005;
  a.head_diameter = 0.0025;
  a.color = {1.0, 0.85, 0.1, 1.0};
  e.arrows.push_back(a);
  for (int i = 0; i < 3; ++i) {
    SpherePrimitive s;
    s.pose.position = {0.01 * i, 1e-9 * i, -3.5};
    s.size = {0.002, 0.002, 0.002};
    s.color = {0.85, 0.87, 0.9, 0.5};
    e.spheres.push_back(s);
  }
  LinePrimitive l;
  l.type = LineType::kLineList;
  l.thickness = 2;
  l.scale_invariant = true;
  l.points = {{0, 0, 0}, {1, 2, 3}, {4.5, -6.25, 1e-300}};
  l.color = {0, 0.78, 0.82, 1};
  l.colors = {{0.1, 0.2, 0.3, 0.4}};
  l.indices = {0, 1, 1, 2, 2, 0};
  e.lines.push_back(l);
  e.lines.push_back(LinePrimitive{});
  u.entities.push_back(e);
  u.entities.push_back(SceneEntity{});
  return u;
}

void expect_equal(const Pose& a, const Pose& b) {
  EXPECT_EQ(a.position.x, b.position.x);
  EXPECT_EQ(a.position.y, b.position.y);
  EXPECT_EQ(a.position.z, b.position.z);
  EXPECT_EQ(a.orientation.x, b.orientation.x);
  EXPECT_EQ(a.orientation.y, b.orientation.y);
  EXPECT_EQ(a.orientation.z, b.orientation.z);
  EXPECT_EQ(a.orientation.w, b.orientation.w);
}
void expect_equal(const Color& a, const Color& b) {
  EXPECT_EQ(a.r, b.r);
  EXPECT_EQ(a.g, b.g);
  EXPECT_EQ(a.b, b.b);
  EXPECT_EQ(a.a, b.a);
}

TEST(FoxgloveMessages, FrameTransformBytesFollowXcdr1Alignment) {
  FrameTransform t;
  t.timestamp = {0x01020304, 0x05060708};
  t.parent_frame_id = "world";  // 4 + 6 bytes: ends at body offset 18
  t.child_frame_id = "t";       // aligned to 20: 4 + 2 bytes, ends at 26
  t.translation = {1.0, 2.0, 3.0};  // aligned to 32
  t.rotation = {0.0, 0.0, 0.0, 1.0};
  std::vector<std::uint8_t> b;
  encode(t, b);
  ASSERT_EQ(b.size(), 4u + 32 + 7 * 8);
  const std::uint8_t head[] = {0x00, 0x01, 0x00, 0x00,  // plain CDR, little-endian
                               0x04, 0x03, 0x02, 0x01, 0x08, 0x07, 0x06, 0x05,  // sec, nsec
                               6,    0,    0,    0,    'w',  'o',  'r',  'l',  'd', 0,
                               0,    0,                                        // pad to 20
                               2,    0,    0,    0,    't',  0,
                               0,    0,    0,    0,    0,    0};               // pad to 32
  ASSERT_EQ(sizeof head, 36u);
  EXPECT_EQ(std::memcmp(b.data(), head, sizeof head), 0);
  double x = 0, w = 0;
  std::memcpy(&x, b.data() + 36, 8);
  std::memcpy(&w, b.data() + 36 + 6 * 8, 8);
  EXPECT_EQ(x, 1.0);
  EXPECT_EQ(w, 1.0);
}

TEST(FoxgloveMessages, SceneUpdateRoundTripsEveryMember) {
  const SceneUpdate u = sample_update();
  std::vector<std::uint8_t> bytes;
  encode(u, bytes);
  SceneUpdate d;
  std::string error;
  ASSERT_TRUE(decode(bytes, d, error)) << error;
  ASSERT_EQ(d.deletions.size(), 2u);
  EXPECT_EQ(d.deletions[0].type, DeletionType::kAll);
  EXPECT_EQ(d.deletions[0].timestamp.sec, 12u);
  EXPECT_EQ(d.deletions[1].id, "body_3");
  ASSERT_EQ(d.entities.size(), 2u);
  const SceneEntity& e = d.entities[0];
  const SceneEntity& o = u.entities[0];
  EXPECT_EQ(e.timestamp.sec, o.timestamp.sec);
  EXPECT_EQ(e.timestamp.nsec, o.timestamp.nsec);
  EXPECT_EQ(e.frame_id, "world");
  EXPECT_EQ(e.id, "body_1");
  EXPECT_EQ(e.lifetime.sec, -2);
  EXPECT_EQ(e.lifetime.nsec, 7u);
  EXPECT_TRUE(e.frame_locked);
  ASSERT_EQ(e.metadata.size(), 3u);
  EXPECT_EQ(metadata_value(e, "tick"), "42");
  EXPECT_EQ(metadata_value(e, "missing"), "");
  ASSERT_EQ(e.arrows.size(), 1u);
  expect_equal(e.arrows[0].pose, o.arrows[0].pose);
  EXPECT_EQ(e.arrows[0].shaft_length, 0.03);
  EXPECT_EQ(e.arrows[0].head_diameter, 0.0025);
  expect_equal(e.arrows[0].color, o.arrows[0].color);
  ASSERT_EQ(e.spheres.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    expect_equal(e.spheres[i].pose, o.spheres[i].pose);
    EXPECT_EQ(e.spheres[i].size.y, 0.002);
    expect_equal(e.spheres[i].color, o.spheres[i].color);
  }
  ASSERT_EQ(e.lines.size(), 2u);
  EXPECT_EQ(e.lines[0].type, LineType::kLineList);
  EXPECT_EQ(e.lines[0].thickness, 2.0);
  EXPECT_TRUE(e.lines[0].scale_invariant);
  ASSERT_EQ(e.lines[0].points.size(), 3u);
  EXPECT_EQ(e.lines[0].points[2].z, 1e-300);
  EXPECT_EQ(e.lines[0].points[2].y, -6.25);
  expect_equal(e.lines[0].color, o.lines[0].color);
  ASSERT_EQ(e.lines[0].colors.size(), 1u);
  expect_equal(e.lines[0].colors[0], o.lines[0].colors[0]);
  EXPECT_EQ(e.lines[0].indices, o.lines[0].indices);
  EXPECT_TRUE(e.lines[1].points.empty());
  EXPECT_EQ(e.other_primitives, 0u);
  EXPECT_TRUE(d.entities[1].id.empty());
}

TEST(FoxgloveMessages, FrameTransformRoundTrips) {
  FrameTransform t;
  t.timestamp = time_from_ns(1'765'000'000'123'456'789);
  t.parent_frame_id = "world";
  t.child_frame_id = "tool_1";
  t.translation = {0.0021, -0.0013, 0.07};
  t.rotation = {0.1, 0.2, 0.3, 0.927};
  std::vector<std::uint8_t> bytes;
  encode(t, bytes);
  FrameTransform d;
  std::string error;
  ASSERT_TRUE(decode(bytes, d, error)) << error;
  EXPECT_EQ(time_to_ns(d.timestamp), 1'765'000'000'123'456'789);
  EXPECT_EQ(d.parent_frame_id, "world");
  EXPECT_EQ(d.child_frame_id, "tool_1");
  EXPECT_EQ(d.translation.z, 0.07);
  EXPECT_EQ(d.rotation.w, 0.927);
}

TEST(FoxgloveMessages, TimeFromNanoseconds) {
  EXPECT_EQ(time_from_ns(-5).sec, 0u);
  EXPECT_EQ(time_from_ns(1'999'999'999).sec, 1u);
  EXPECT_EQ(time_from_ns(1'999'999'999).nsec, 999'999'999u);
  EXPECT_EQ(time_from_ns(std::int64_t{1} << 62).sec, 0xffffffffu);  // clamped, not wrapped
}

TEST(FoxgloveMessages, EveryCutIsRefusedWithAReason) {
  std::vector<std::uint8_t> bytes;
  encode(sample_update(), bytes);
  // Cutting at most 7 bytes off the end may leave a message that ends in padding only when
  // the last member is padding; here the last member is a count, so every cut must fail.
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    SceneUpdate d;
    d.entities.resize(1);
    d.entities[0].id = "untouched";
    std::string error;
    ASSERT_FALSE(decode(std::span(bytes.data(), n), d, error)) << n;
    EXPECT_FALSE(error.empty()) << n;
    ASSERT_EQ(d.entities.size(), 1u) << "a failed decode leaves the message as it was";
    EXPECT_EQ(d.entities[0].id, "untouched");
  }
  FrameTransform t;
  std::vector<std::uint8_t> tb;
  encode(t, tb);
  for (std::size_t n = 0; n < tb.size(); ++n) {
    std::string error;
    EXPECT_FALSE(decode(std::span(tb.data(), n), t, error)) << n;
  }
}

TEST(FoxgloveMessages, MalformedValuesAreRefused) {
  std::string error;
  SceneUpdate d;
  // XCDR2 header: not what these messages are written in.
  std::vector<std::uint8_t> b = {0x00, 0x09, 0x00, 0x00, 0, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_FALSE(decode(b, d, error));
  EXPECT_NE(error.find("encapsulation"), std::string::npos) << error;
  // Empty update: two zero counts; then with 8 junk bytes after it.
  b = {0x00, 0x01, 0x00, 0x00, 0, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_TRUE(decode(b, d, error)) << error;
  b.insert(b.end(), 8, 0);
  EXPECT_FALSE(decode(b, d, error));
  EXPECT_NE(error.find("after the end"), std::string::npos) << error;
  // A count of 4 billion deletions in a 12-byte message: refused before allocating.
  b = {0x00, 0x01, 0x00, 0x00, 0xff, 0xff, 0xff, 0xff, 0, 0, 0, 0};
  EXPECT_FALSE(decode(b, d, error));
  EXPECT_NE(error.find("does not fit"), std::string::npos) << error;

  // A deletion whose type is 2 (only 0 and 1 exist), and one whose id lacks its NUL.
  SceneUpdate u;
  u.deletions.push_back({{1, 2}, DeletionType::kAll, "ab"});
  std::vector<std::uint8_t> ok;
  encode(u, ok);
  b = ok;
  b[4 + 4 + 8] = 2;  // count, timestamp, then the type
  EXPECT_FALSE(decode(b, d, error));
  EXPECT_NE(error.find("SceneEntityDeletionType"), std::string::npos) << error;
  b = ok;
  b[4 + 22] = 'x';  // count 4, timestamp 8, type 4, id length 4, 'a' 'b', then the NUL
  EXPECT_FALSE(decode(b, d, error));
  EXPECT_NE(error.find("NUL"), std::string::npos) << error;

  // A boolean byte that is neither 0 nor 1 (frame_locked of an empty entity).
  SceneUpdate one;
  one.entities.push_back(SceneEntity{});
  encode(one, ok);
  b = ok;
  // deletions count 4, entities count 4, timestamp 8, frame_id "" (4 + NUL, pad to 24), id ""
  // (4 + NUL, pad to 32), lifetime 8: frame_locked at body offset 40.
  b[4 + 40] = 2;
  EXPECT_FALSE(decode(b, d, error));
  EXPECT_NE(error.find("boolean"), std::string::npos) << error;
}

}  // namespace
}  // namespace kudaku::foxglove
