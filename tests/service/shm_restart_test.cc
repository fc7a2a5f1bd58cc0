// A participant restarted after its predecessor was SIGKILLed hears the writers that outlived
// it, over shared memory, even when the predecessor died inside a sample (its transport's
// receive thread busy, so Fast DDS 2.9's port watchdog never sees it dead).
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "dds/endpoints.h"
#include "dds/participant.h"
#include "dds/take_next_valid.h"
#include "rdesignPubSubTypes.h"
#include "service/process.h"

namespace rdesign {
namespace {

using namespace std::chrono_literals;
namespace fdds = eprosima::fastdds::dds;
using testing::Process;
using testing::WaitUntil;

const std::string kPeer = std::string(RDESIGN_BINARY_DIR) + "/tests/shm_peer";

int TestDomain() { return 10 + static_cast<int>(getpid() % 200); }

std::map<std::string, std::string> ShmEnv() {
  return {{"RDESIGN_DOMAIN", std::to_string(TestDomain())},
          {"RDESIGN_DDS_PROFILE", "rdesign_shm"},
          {"RDESIGN_DDS_PROFILES_FILE",
           std::string(RDESIGN_SOURCE_DIR) + "/deploy/rdesign-dds-profiles.xml"}};
}

std::string TempPath(const std::string& name) {
  const std::string dir = "/tmp/rdesign-shm-restart-test-" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  return dir + "/" + name;
}


bool LogHas(const Process& process, const std::string& line) {
  return process.Log().find(line) != std::string::npos;
}

TEST(ShmRestartTest, APeerRestartedAfterDyingInsideASampleHearsTheWriterThatOutlivedIt) {
  Process first({kPeer, "block"}, ShmEnv(), TempPath("first.log"));
  ASSERT_TRUE(WaitUntil([&] { return LogHas(first, "ready"); }, 20s)) << first.Log();

  dds::DdsOptions options;
  options.domain = TestDomain();
  options.profile = "rdesign_shm";
  options.profiles_file = std::string(RDESIGN_SOURCE_DIR) + "/deploy/rdesign-dds-profiles.xml";
  auto participant = dds::Participant::Create(options, "outliving writer");
  ASSERT_TRUE(participant.ok()) << participant.status().ToString();
  fdds::Topic* topic =
      (*participant)->GetTopic(dds::kCancelTopic, dds::GuardedTypeSupport<idl::CancelPubSubType>());
  fdds::DataWriter* writer = (*participant)->CreateWriter(topic, "rdesign_cancel_writer", nullptr);
  ASSERT_NE(writer, nullptr);
  const auto matched = [&] {
    fdds::PublicationMatchedStatus status;
    writer->get_publication_matched_status(status);
    return status.current_count;
  };
  ASSERT_TRUE(WaitUntil([&] { return matched() == 1; }, 20s));
  idl::Cancel cancel;
  cancel.client_id("shm-restart-test");
  ASSERT_TRUE(WaitUntil(
      [&] {
        ++cancel.request_id();
        writer->write(&cancel);
        return LogHas(first, "blocking");
      },
      20s))
      << first.Log();

  first.Signal(SIGKILL);
  ASSERT_TRUE(first.Wait(10s));
  Process second({kPeer, "expect", "--timeout-s", "30"}, ShmEnv(), TempPath("second.log"));
  ASSERT_TRUE(WaitUntil([&] { return LogHas(second, "ready"); }, 20s)) << second.Log();
  // Written until the restarted peer has one (reliable, volatile: only what follows its match).
  EXPECT_TRUE(WaitUntil(
      [&] {
        ++cancel.request_id();
        writer->write(&cancel);
        return !second.running();
      },
      40s));
  const std::optional<int> exit_code = second.Wait(1s);
  ASSERT_TRUE(exit_code);
  EXPECT_EQ(*exit_code, 0) << "the restarted peer heard nothing: " << second.Log();
  (*participant)->DeleteWriter(writer);
}

}  // namespace
}  // namespace rdesign
