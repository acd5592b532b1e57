// Server reflection of the real stevedored on loopback, asked with a typed reflection client as
// grpcurl would: every service it lists must also be describable ("Symbol not found" for one
// makes `grpcurl describe` and `grpcurl ... grpc.health.v1.Health/Check` fail).

#include <google/protobuf/descriptor.pb.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "reflection_client.grpc.pb.h"
#include "tests/support/daemon.hpp"

namespace stevedore {
namespace {

namespace refl = grpc::reflection::v1alpha;

// One request per element on one stream, their replies in order.
std::vector<refl::ServerReflectionResponse> Ask(
    const testing::Daemon& d, const std::vector<refl::ServerReflectionRequest>& requests) {
  auto stub = refl::ServerReflection::NewStub(d.Channel());
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  auto stream = stub->ServerReflectionInfo(&ctx);
  std::vector<refl::ServerReflectionResponse> replies;
  for (const auto& r : requests) {
    if (!stream->Write(r)) break;
    refl::ServerReflectionResponse reply;
    if (!stream->Read(&reply)) break;
    replies.push_back(reply);
  }
  stream->WritesDone();
  EXPECT_TRUE(stream->Finish().ok());
  return replies;
}

// The services of the file descriptors in `reply`, fully qualified.
std::vector<std::string> DescribedServices(const refl::ServerReflectionResponse& reply) {
  std::vector<std::string> names;
  for (const std::string& bytes : reply.file_descriptor_response().file_descriptor_proto()) {
    google::protobuf::FileDescriptorProto file;
    EXPECT_TRUE(file.ParseFromString(bytes));
    for (const auto& s : file.service()) names.push_back(file.package() + "." + s.name());
  }
  return names;
}

TEST(Reflection, EveryListedServiceIsDescribed) {
  testing::Daemon d({});
  ASSERT_TRUE(d.running()) << d.Log();
  refl::ServerReflectionRequest list;
  list.set_list_services("");
  const auto listed = Ask(d, {list});
  ASSERT_EQ(listed.size(), 1u);
  std::vector<std::string> services;
  for (const auto& s : listed[0].list_services_response().service()) services.push_back(s.name());
  for (const char* want : {"stevedore.v1.Stevedore", "grpc.health.v1.Health",
                           "grpc.reflection.v1alpha.ServerReflection"})
    EXPECT_NE(std::find(services.begin(), services.end(), want), services.end()) << want;

  std::vector<refl::ServerReflectionRequest> describe;
  for (const std::string& s : services) {
    describe.emplace_back();
    describe.back().set_file_containing_symbol(s);
  }
  const auto described = Ask(d, describe);
  ASSERT_EQ(described.size(), services.size());
  for (size_t i = 0; i < services.size(); ++i) {
    EXPECT_FALSE(described[i].has_error_response())
        << services[i] << ": " << described[i].error_response().error_message();
    const auto names = DescribedServices(described[i]);
    EXPECT_NE(std::find(names.begin(), names.end(), services[i]), names.end()) << services[i];
  }
  EXPECT_EQ(d.Stop(), 0) << d.Log();
}

}  // namespace
}  // namespace stevedore
