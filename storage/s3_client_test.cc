#include "storage/s3_client.h"

#include <arpa/inet.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdlib>

namespace rfs::storage {
namespace {

using ::testing::HasSubstr;

S3ClientOptions ValidOptions() {
  S3ClientOptions options;
  options.endpoint_url = "http://127.0.0.1:9";
  options.bucket = "frames";
  options.credentials = {"test:tester", "testing"};
  return options;
}

TEST(S3ClientOptionsTest, BadFieldsAreNamed) {
  EXPECT_TRUE(ValidOptions().Validate().ok());
  const auto message = [](auto change) {
    S3ClientOptions options = ValidOptions();
    change(options);
    const Status status = options.Validate();
    EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
    return status.message();
  };
  EXPECT_THAT(message([](auto& o) { o.endpoint_url = "127.0.0.1:9"; }),
              HasSubstr("endpoint_url"));
  EXPECT_THAT(message([](auto& o) { o.endpoint_url = "http://h:9/path"; }),
              HasSubstr("without a path"));
  EXPECT_THAT(message([](auto& o) { o.bucket = "Frames"; }),
              HasSubstr("bucket = 'Frames'"));
  EXPECT_THAT(message([](auto& o) { o.region = ""; }), HasSubstr("region"));
  EXPECT_THAT(message([](auto& o) { o.part_size_bytes = 5'000'000; }),
              HasSubstr("part_size_bytes = '5000000'"));
  EXPECT_THAT(message([](auto& o) { o.list_max_keys = 1001; }),
              HasSubstr("list_max_keys"));
  EXPECT_THAT(message([](auto& o) { o.retry.max_attempts = 0; }),
              HasSubstr("max_attempts"));
  EXPECT_THAT(message([](auto& o) { o.credentials.secret_access_key = ""; }),
              HasSubstr("credentials"));
}

TEST(S3ClientOptionsTest, CredentialsComeFromTheAwsVariables) {
  ::setenv("AWS_ACCESS_KEY_ID", "test:tester", 1);
  ::setenv("AWS_SECRET_ACCESS_KEY", "testing", 1);
  auto credentials = S3CredentialsFromEnvironment();
  ASSERT_TRUE(credentials.ok()) << credentials.status();
  EXPECT_EQ(credentials->access_key_id, "test:tester");
  EXPECT_EQ(credentials->secret_access_key, "testing");
  ::unsetenv("AWS_SECRET_ACCESS_KEY");
  const Status missing = S3CredentialsFromEnvironment().status();
  EXPECT_EQ(missing.code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(missing.message(), HasSubstr("AWS_SECRET_ACCESS_KEY"));
  ::unsetenv("AWS_ACCESS_KEY_ID");
}

TEST(S3RetryPolicyTest, WaitsGrowAreCappedAndRepeatWithTheSeed) {
  const S3RetryPolicy policy{.max_attempts = 8,
                             .initial_backoff_s = 0.1,
                             .backoff_multiplier = 2,
                             .max_backoff_s = 0.5,
                             .seed = 11};
  std::mt19937_64 a(policy.seed), b(policy.seed), other(policy.seed + 1);
  const double nominal_s[] = {0.1, 0.2, 0.4, 0.5, 0.5};
  bool differs = false;
  for (int attempt = 2; attempt <= 6; ++attempt) {
    const double wait_s = RetryWaitS(policy, attempt, a);
    EXPECT_EQ(wait_s, RetryWaitS(policy, attempt, b)) << attempt;
    EXPECT_GE(wait_s, nominal_s[attempt - 2] / 2) << attempt;
    EXPECT_LE(wait_s, nominal_s[attempt - 2]) << attempt;
    differs |= wait_s != RetryWaitS(policy, attempt, other);
  }
  EXPECT_TRUE(differs) << "another seed, other waits";
}

// A loopback port nothing listens on: bound, read back and closed.
int ClosedPort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof(addr);
  ::bind(fd, reinterpret_cast<sockaddr*>(&addr), len);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  ::close(fd);
  return ntohs(addr.sin_port);
}

TEST(S3ClientTest, RefusedConnectionsAreRetriedThenUnavailable) {
  S3ClientOptions options = ValidOptions();
  options.endpoint_url = "http://127.0.0.1:" + std::to_string(ClosedPort());
  options.retry.max_attempts = 3;
  options.retry.initial_backoff_s = 0.001;
  auto client = S3Client::Create(options);
  ASSERT_TRUE(client.ok()) << client.status();
  const Status put = (*client)->PutObject("a/b", "bytes");
  EXPECT_EQ(put.code(), StatusCode::kIoError) << put;
  EXPECT_THAT(put.message(), HasSubstr("object store unavailable: PUT"));
  EXPECT_THAT(put.message(), HasSubstr("(3 attempts)"));
  EXPECT_EQ(put.context(), options.endpoint_url + "/frames/a/b");
}

}  // namespace
}  // namespace rfs::storage
