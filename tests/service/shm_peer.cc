// shm_peer: one rdesign participant (dds::Participant, the profile from the environment as the
// service reads it) with a reader on the cancel topic, for the shared-memory restart test.
//
//   shm_peer block    takes the first sample inside its listener and never returns from it:
//                     the transport's receive thread stays busy until the process is killed
//   shm_peer expect   exits 0 on the first sample, 3 after --timeout-s without one
//
// Prints "ready" on stdout once its reader exists.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <iostream>
#include <string>
#include <thread>

#include "dds/endpoints.h"
#include "dds/participant.h"
#include "dds/take_next_valid.h"
#include "rdesignPubSubTypes.h"

namespace {

namespace fdds = eprosima::fastdds::dds;

class Listener final : public fdds::DataReaderListener {
 public:
  explicit Listener(bool block) : block_(block) {}
  void on_data_available(fdds::DataReader* reader) override {
    rdesign::idl::Cancel cancel;
    fdds::SampleInfo info;
    if (!rdesign::dds::TakeNextValid(reader, &cancel, &info)) return;
    if (block_) {
      std::cout << "blocking" << std::endl;
      while (true) std::this_thread::sleep_for(std::chrono::hours(1));
    }
    received = true;
  }
  std::atomic<bool> received{false};

 private:
  const bool block_;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || (std::strcmp(argv[1], "block") != 0 && std::strcmp(argv[1], "expect") != 0)) {
    std::cerr << "usage: shm_peer block|expect [--timeout-s S]\n";
    return 2;
  }
  const bool block = std::strcmp(argv[1], "block") == 0;
  double timeout_s = 20;
  if (argc == 4 && std::strcmp(argv[2], "--timeout-s") == 0) timeout_s = std::atof(argv[3]);
  auto participant =
      rdesign::dds::Participant::Create(rdesign::dds::DdsOptions::FromEnvironment(), "shm_peer");
  if (!participant.ok()) {
    std::cerr << participant.status().ToString() << "\n";
    return 5;
  }
  fdds::Topic* topic =
      (*participant)
          ->GetTopic(rdesign::dds::kCancelTopic,
                     rdesign::dds::GuardedTypeSupport<rdesign::idl::CancelPubSubType>());
  Listener listener(block);
  fdds::DataReader* reader =
      (*participant)->CreateReader(topic, "rdesign_cancel_reader", &listener);
  if (reader == nullptr) return 4;
  std::cout << "ready" << std::endl;
  const auto end = std::chrono::steady_clock::now() +
                   std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                       std::chrono::duration<double>(timeout_s));
  while (std::chrono::steady_clock::now() < end) {
    if (listener.received) {
      std::cout << "received" << std::endl;
      (*participant)->DeleteReader(reader);
      return 0;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  (*participant)->DeleteReader(reader);
  return 3;
}
