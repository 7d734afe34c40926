// Domain and Participant: configuration from config/cyclonedds.xml, from a string, from
// CYCLONEDDS_URI; and the init-phase error path (DdsError with Cyclone's text).
#include "fixture.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <optional>
#include <string>

namespace kudaku::dds::test {
namespace {

// A one-sample round trip on `p`, to show a configured domain actually carries data.
void expect_round_trip(const Participant& p) {
  const Topic<kudaku_SimStatus> topic(p);
  Writer<kudaku_SimStatus> writer(topic);
  Reader<kudaku_SimStatus> reader(topic);
  ASSERT_TRUE(writer.wait_for_readers(1, kWaitTimeout));
  kudaku_SimStatus s{};
  s.tick = 42;
  ASSERT_EQ(writer.write(s), DDS_RETCODE_OK);
  kudaku_SimStatus out{};
  ASSERT_TRUE(take_until(reader, [&] { return reader.take_latest(out) == 1; }, kWaitTimeout));
  EXPECT_EQ(out.tick, 42u);
}

TEST(DdsDomain, ProjectConfigFileLoads) {
  const Domain domain(id(TestDomain::kConfigFile), config_file_uri(KUDAKU_CYCLONEDDS_XML));
  const Participant p(domain);
  EXPECT_GT(p.handle(), 0);
  EXPECT_EQ(p.domain_id(), id(TestDomain::kConfigFile));
  expect_round_trip(p);
}

TEST(DdsDomain, LoopbackConfigStringLoads) {
  const Domain domain(id(TestDomain::kConfigString), loopback_config(100));
  const Participant p(domain);
  expect_round_trip(p);
}

TEST(DdsDomain, InvalidConfigThrowsDdsErrorWithRetcodeText) {
  const std::string bad =
      "<CycloneDDS><Domain id=\"any\"><General><NoSuchSetting>1</NoSuchSetting></General>"
      "</Domain></CycloneDDS>";
  try {
    const Domain domain(id(TestDomain::kInvalidConfig), bad);
    FAIL() << "an invalid configuration was accepted";
  } catch (const DdsError& e) {
    EXPECT_LT(e.code(), 0);
    EXPECT_EQ(e.call(), "dds_create_domain");
    const std::string what = e.what();
    EXPECT_NE(what.find("dds_create_domain"), std::string::npos) << what;
    EXPECT_NE(what.find(dds_strretcode(e.code())), std::string::npos) << what;
    EXPECT_NE(what.find("domain " + std::to_string(id(TestDomain::kInvalidConfig))),
              std::string::npos)
        << what;
  }
}

TEST(DdsDomain, MissingConfigFileThrowsDdsError) {
  EXPECT_THROW(Domain(id(TestDomain::kMissingConfigFile),
                      config_file_uri("/nonexistent/kudaku/cyclonedds.xml")),
               DdsError);
}

TEST(DdsDomain, SecondDomainWithSameIdIsPreconditionNotMet) {
  const Domain first(id(TestDomain::kDuplicateDomain), loopback_config());
  try {
    const Domain second(id(TestDomain::kDuplicateDomain), loopback_config());
    FAIL() << "a domain id was created twice";
  } catch (const DdsError& e) {
    EXPECT_EQ(e.code(), DDS_RETCODE_PRECONDITION_NOT_MET);
    EXPECT_NE(std::string(e.what()).find(dds_strretcode(DDS_RETCODE_PRECONDITION_NOT_MET)),
              std::string::npos);
  }
}

// Sets an environment variable for the life of the object, restoring the old value after.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::string& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    ::setenv(name, value.c_str(), 1);
  }
  ~ScopedEnv() {
    if (old_) {
      ::setenv(name_, old_->c_str(), 1);
    } else {
      ::unsetenv(name_);
    }
  }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  const char* name_;
  std::optional<std::string> old_;
};

// Without a Domain object, the participant's domain comes from CYCLONEDDS_URI: a broken value
// there makes participant creation fail (with the call named), a good one works.
TEST(DdsDomain, ParticipantWithoutDomainUsesCycloneDdsUri) {
  {
    const ScopedEnv env("CYCLONEDDS_URI", config_file_uri("/nonexistent/kudaku/cyclonedds.xml"));
    try {
      const Participant p(id(TestDomain::kEnvironmentConfig));
      FAIL() << "CYCLONEDDS_URI was not used";
    } catch (const DdsError& e) {
      EXPECT_EQ(e.call(), "dds_create_participant");
    }
  }
  const ScopedEnv env("CYCLONEDDS_URI", config_file_uri(KUDAKU_CYCLONEDDS_XML));
  const Participant p(id(TestDomain::kEnvironmentConfig));
  expect_round_trip(p);
}

TEST(DdsError, MessageNamesCallContextAndCode) {
  const DdsError e("dds_create_topic", DDS_RETCODE_BAD_PARAMETER, "kudaku/ToolCommand");
  EXPECT_EQ(std::string(e.what()), std::string("dds_create_topic(kudaku/ToolCommand): ") +
                                       dds_strretcode(DDS_RETCODE_BAD_PARAMETER) + " (" +
                                       std::to_string(DDS_RETCODE_BAD_PARAMETER) + ")");
  EXPECT_EQ(e.code(), DDS_RETCODE_BAD_PARAMETER);
}

TEST(DdsError, CheckPassesSuccessAndThrowsFailure) {
  EXPECT_EQ(check(5, "dds_take"), 5);
  EXPECT_THROW(check(DDS_RETCODE_TIMEOUT, "dds_waitset_wait"), DdsError);
  EXPECT_THROW(check_entity(0, "dds_create_reader"), DdsError);
  EXPECT_THROW(check_entity(DDS_RETCODE_OUT_OF_RESOURCES, "dds_create_reader"), DdsError);
}

}  // namespace
}  // namespace kudaku::dds::test
