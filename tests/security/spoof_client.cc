// spoof_client: a client that puts ANOTHER client's id in its request header, for the security
// test of "each certificate reads only its own replies". Its reply reader sits in a partition
// its own certificate may read (rdesign.client.OWN) but, like a real client, filters on the
// header's client id; it sends one request as client ID and reports whether any reply reached
// it. With the signed grants the service's reply for ID goes to rdesign.client.ID, where this
// participant cannot have a reader, so nothing comes (and the service holds the reply: its
// writer never matches a reader of the requesting participant).
//
//   spoof_client --profile P --kind K --request FILE --client-id ID --own-id OWN
//                [--instance I] [--request-id N] [--wait-s W]
//   (profiles file and domain from RDESIGN_DDS_PROFILES_FILE / FASTRTPS_DEFAULT_PROFILES_FILE
//   and RDESIGN_DOMAIN, as for the real clients)
//
// Prints "spoof_client: sent request_id=N as client_id=ID" once sent. Exit codes: 0 a reply
// reached this participant (printed); 3 none within W seconds; 4 its endpoints were refused or
// never matched the service; 5 no participant; 2 usage.
#include <chrono>
#include <iostream>
#include <random>
#include <string>
#include <thread>

#include "dds/dds_options.h"
#include "dds/endpoints.h"
#include "dds/participant.h"
#include "rdesign/io/json_cursor.h"

namespace {

struct Args {
  std::string profile;
  std::string kind;
  std::string request_path;
  std::string client_id;
  std::string own_id;
  std::string instance;
  std::uint64_t request_id = 0;
  double wait_s = 8;
};

bool Parse(int argc, char** argv, Args* args) {
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    const std::string value = argv[i + 1];
    if (flag == "--profile") {
      args->profile = value;
    } else if (flag == "--kind") {
      args->kind = value;
    } else if (flag == "--request") {
      args->request_path = value;
    } else if (flag == "--client-id") {
      args->client_id = value;
    } else if (flag == "--own-id") {
      args->own_id = value;
    } else if (flag == "--instance") {
      args->instance = value;
    } else if (flag == "--request-id") {
      args->request_id = std::stoull(value);
    } else if (flag == "--wait-s") {
      args->wait_s = std::stod(value);
    } else {
      return false;
    }
  }
  return argc % 2 == 1 && !args->kind.empty() && !args->request_path.empty() &&
         !args->client_id.empty() && !args->own_id.empty();
}

}  // namespace

int main(int argc, char** argv) {
  namespace dds = rdesign::dds;
  Args args;
  if (!Parse(argc, argv, &args)) {
    std::cerr << "usage: spoof_client --profile P --kind K --request FILE --client-id ID "
                 "--own-id OWN [--instance I] [--request-id N] [--wait-s W]\n";
    return 2;
  }
  auto request = rdesign::io::ReadJsonFile(args.request_path);
  if (!request.ok()) {
    std::cerr << "spoof_client: " << request.status().ToString() << "\n";
    return 2;
  }
  dds::DdsOptions options = dds::DdsOptions::FromEnvironment();
  if (!args.profile.empty()) options.profile = args.profile;
  auto participant = dds::Participant::Create(options, "spoof_client " + args.own_id);
  if (!participant.ok()) {
    std::cout << "spoof_client: " << participant.status().ToString() << std::endl;
    return 5;
  }
  auto* subscriber = (*participant)->CreateSubscriber(dds::ClientPartition(args.own_id));
  auto endpoint =
      subscriber == nullptr
          ? rdesign::StatusOr<std::unique_ptr<dds::ClientEndpoint>>(
                rdesign::Unavailable("reply subscriber refused"))
          : dds::MakeClientEndpoint(**participant, args.kind, args.client_id, subscriber, [] {});
  if (!endpoint.ok()) {
    std::cout << "spoof_client: endpoints refused: " << endpoint.status().ToString() << std::endl;
    return 4;
  }
  const auto deadline = [](double seconds) {
    return std::chrono::steady_clock::now() +
           std::chrono::milliseconds(static_cast<std::int64_t>(seconds * 1000));
  };
  // The service's request reader must have matched, or the request would go nowhere and the
  // test would pass for the wrong reason.
  const auto match_by = deadline(20);
  while ((*endpoint)->request_matches().count() == 0 &&
         std::chrono::steady_clock::now() < match_by) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if ((*endpoint)->request_matches().count() == 0) {
    std::cout << "spoof_client: the request writer matched no service" << std::endl;
    return 4;
  }
  if (args.request_id == 0) args.request_id = (std::random_device{}() << 16) + 7;
  rdesign::idl::RequestHeader header;
  header.client_id(args.client_id);
  header.request_id(args.request_id);
  header.target_instance(args.instance);
  header.kind(args.kind);
  header.attempt(1);
  auto sent = (*endpoint)->SendRequest(header, *request);
  if (!sent.ok()) {
    std::cout << "spoof_client: " << sent.status().ToString() << std::endl;
    return 4;
  }
  std::cout << "spoof_client: sent request_id=" << args.request_id
            << " as client_id=" << args.client_id << std::endl;
  const auto reply_by = deadline(args.wait_s);
  while (std::chrono::steady_clock::now() < reply_by) {
    dds::ReceivedReply reply;
    if ((*endpoint)->TakeReply(&reply)) {
      std::cout << "spoof_client: reply received for client_id=" << reply.header.client_id()
                << " request_id=" << reply.header.request_id() << std::endl;
      return 0;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::cout << "spoof_client: no reply within " << args.wait_s << " s" << std::endl;
  return 3;
}
