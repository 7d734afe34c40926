#include <gtest/gtest.h>

#include "haptics/device_profile.hpp"

namespace kudaku::haptics {
namespace {

TEST(DeviceProfile, BuiltinsHaveTheVendorsPeakForces) {
  EXPECT_DOUBLE_EQ(builtin_profile("touch")->max_force_n, 3.3);
  EXPECT_DOUBLE_EQ(builtin_profile("omni")->max_force_n, 3.3);
  EXPECT_DOUBLE_EQ(builtin_profile("falcon")->max_force_n, 8.0);
  EXPECT_DOUBLE_EQ(builtin_profile("omega")->max_force_n, 12.0);
  EXPECT_DOUBLE_EQ(builtin_profile("none")->max_force_n, 0.0);
  EXPECT_FALSE(builtin_profile("phantom").has_value());
  for (const std::string& n : builtin_profile_names()) {
    const auto p = builtin_profile(n);
    ASSERT_TRUE(p.has_value()) << n;
    EXPECT_EQ(p->name, n);
    EXPECT_GT(p->coupling_stiffness_n_per_m, 0.0);
    EXPECT_GT(p->max_tool_speed_m_per_s, 0.0);
  }
}

}  // namespace
}  // namespace kudaku::haptics
