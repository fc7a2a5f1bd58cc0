// The options the CLIs (rdesign, rdesign-load) and rdesignd share: a wrong value is refused
// naming its flag, never replaced by a default (no DDS participant is made here).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <limits>

#include "common/service_client.h"
#include "dds/dds_options.h"
#include "design_service.h"

namespace rdesign {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name); old != nullptr) old_ = old, had_ = true;
    setenv(name, value, 1);
  }
  ~ScopedEnv() { had_ ? setenv(name_, old_.c_str(), 1) : unsetenv(name_); }

 private:
  const char* name_;
  std::string old_;
  bool had_ = false;
};

TEST(DdsOptions, DomainsFromZeroTo232AreAcceptedAndOthersRefusedAtTheDomainFlag) {
  dds::DdsOptions options;
  for (int domain : {0, 1, 117, dds::DdsOptions::kMaxDomain}) {
    options.domain = domain;
    EXPECT_TRUE(options.Validate().ok()) << domain;
  }
  for (int domain : {-1, dds::DdsOptions::kMaxDomain + 1, 1000}) {
    options.domain = domain;
    const Status status = options.Validate();
    EXPECT_EQ(status.code(), StatusCode::kInvalidArgument) << domain;
    EXPECT_EQ(status.field_path(), "--domain");
    EXPECT_NE(status.message().find(std::to_string(domain)), std::string::npos);
  }
}

TEST(DdsOptions, AnRdesignDomainThatIsNotAnIntegerIsRefusedNotReadAsZero) {
  for (const char* text : {"abc", "7x", "", " 3", "99999999999999999999"}) {
    ScopedEnv env("RDESIGN_DOMAIN", text);
    const dds::DdsOptions options = dds::DdsOptions::FromEnvironment();
    if (*text == 0) {  // unset-like: the default
      EXPECT_TRUE(options.Validate().ok());
      continue;
    }
    const Status status = options.Validate();
    EXPECT_EQ(status.code(), StatusCode::kInvalidArgument) << text;
    EXPECT_EQ(status.field_path(), "--domain");
    EXPECT_NE(status.message().find("RDESIGN_DOMAIN"), std::string::npos) << status.ToString();
  }
  ScopedEnv good("RDESIGN_DOMAIN", "42");
  const dds::DdsOptions options = dds::DdsOptions::FromEnvironment();
  EXPECT_TRUE(options.Validate().ok());
  EXPECT_EQ(options.domain, 42);
}

TEST(ClientOptions, ABadFailoverTimeoutIsRefusedNamingItsFlag) {
  client::ClientOptions options;
  options.dds.domain = 3;
  options.dds.invalid_domain_text.clear();
  EXPECT_TRUE(options.Validate().ok());
  for (double bad : {-1.0, kNaN, kInf}) {
    options.failover_timeout_s = bad;
    const Status status = options.Validate();
    EXPECT_EQ(status.code(), StatusCode::kInvalidArgument) << bad;
    EXPECT_EQ(status.field_path(), "--failover-timeout");
  }
  options.failover_timeout_s = 0;  // 0: do not wait
  EXPECT_TRUE(options.Validate().ok());
  options.dds.domain = 500;
  EXPECT_EQ(options.Validate().field_path(), "--domain");
}

TEST(ClientOptions, CreateRefusesInvalidOptionsBeforeMakingAParticipant) {
  client::ClientOptions options;
  options.dds.invalid_domain_text.clear();
  options.failover_timeout_s = kNaN;
  auto client = client::ServiceClient::Create(options);
  ASSERT_FALSE(client.ok());
  EXPECT_EQ(client.status().field_path(), "--failover-timeout");
}

TEST(CallOptions, NegativeOrNonFiniteDeadlinesAndTimeoutsAreRefusedNamingTheirFlags) {
  client::CallOptions call;
  EXPECT_TRUE(call.Validate().ok());
  for (double bad : {-1.0, kNaN, kInf}) {
    call = {};
    call.deadline_ms = bad;
    EXPECT_EQ(call.Validate().field_path(), "--deadline-ms") << bad;
    call = {};
    call.timeout_s = bad;
    EXPECT_EQ(call.Validate().field_path(), "--timeout") << bad;
  }
}

TEST(ServiceOptions, NaNOrNegativeDurationsAndABadDomainAreRefusedNamingTheirFlags) {
  service::ServiceOptions options;
  options.dds.domain = 5;
  options.dds.invalid_domain_text.clear();
  ASSERT_TRUE(options.Validate().ok()) << options.Validate().ToString();
  service::ServiceOptions bad = options;
  bad.drain_timeout_s = kNaN;
  EXPECT_EQ(bad.Validate().field_path(), "--drain-timeout");
  bad = options;
  bad.client_route_idle_s = kNaN;
  EXPECT_EQ(bad.Validate().field_path(), "--client-route-idle-s");
  bad = options;
  bad.default_deadline_ms = -1;
  EXPECT_EQ(bad.Validate().field_path(), "--default-deadline-ms");
  bad = options;
  bad.status_period_ms = kNaN;
  EXPECT_EQ(bad.Validate().field_path(), "--status-period-ms");
  bad = options;
  bad.dds.domain = 233;
  EXPECT_EQ(bad.Validate().field_path(), "--domain");
}

}  // namespace
}  // namespace rdesign
