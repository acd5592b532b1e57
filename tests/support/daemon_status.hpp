#pragma once
// GetStatus of a test daemon in one call, for the tests that poll it (apart from daemon.hpp,
// which the benchmarks use without GoogleTest).

#include <gtest/gtest.h>

#include "tests/support/daemon.hpp"

namespace stevedore::testing {

/// GetStatus of `d`; a failed call is a test failure (and an empty status).
inline v1::ServiceStatus StatusOf(const Daemon& d) {
  grpc::ClientContext ctx;
  v1::ServiceStatus st;
  grpc::Status s = d.Stub()->GetStatus(&ctx, v1::GetStatusRequest(), &st);
  EXPECT_TRUE(s.ok()) << s.error_message();
  return st;
}

}  // namespace stevedore::testing
