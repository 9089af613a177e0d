#ifndef RFS_STORAGE_TESTING_SWIFT_SERVER_H_
#define RFS_STORAGE_TESTING_SWIFT_SERVER_H_

#include <sys/types.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/status.h"
#include "core/testing/test_env.h"
#include "storage/s3_client.h"

namespace rfs::storage::testing {

// A real S3 server for tests: OpenStack Swift with its s3api middleware (which
// checks SigV4 signatures and payload hashes) and tempauth, one replica on
// loopback, in a temporary folder of its own: memcached, the account,
// container and object servers and the proxy, each on a free port, each a
// child process stopped by the destructor (SIGTERM, SIGKILL after 5 s, then
// reaped), also when the test fails. The children get PR_SET_PDEATHSIG, so
// they die with the thread that started them if the test process crashes:
// call Start and StartObjectServer from a thread that outlives the server.
// Not thread-safe.
class SwiftServer {
 public:
  // tempauth's user "tester" of account "test"; in S3 terms the access key
  // is "test:tester" and the secret "testing".
  static constexpr char kAccessKey[] = "test:tester";
  static constexpr char kSecret[] = "testing";
  static constexpr char kRegion[] = "us-east-1";

  // Writes the configuration and rings, starts the processes and waits (up
  // to `timeout_s`) until the proxy's /healthcheck answers OK and a signed
  // bucket PUT succeeds. kFailedPrecondition naming the missing binary and
  // its package, or the process that did not come up with the end of its
  // log.
  static StatusOr<std::unique_ptr<SwiftServer>> Start(double timeout_s = 60);
  ~SwiftServer();
  SwiftServer(const SwiftServer&) = delete;
  SwiftServer& operator=(const SwiftServer&) = delete;

  // "http://127.0.0.1:PORT", the proxy.
  std::string endpoint_url() const;
  // Options for a client of `bucket` with the server's credentials and the
  // default retry policy.
  S3ClientOptions ClientOptions(const std::string& bucket) const;
  // Creates the bucket (kAlreadyExists when it exists).
  Status CreateBucket(const std::string& bucket) const;

  // Stops the object server (the proxy then answers 503 to object requests)
  // and starts it again on the same port, waiting until it accepts
  // connections.
  Status StopObjectServer();
  Status StartObjectServer();

  const std::filesystem::path& folder() const { return dir_.path(); }

 private:
  // One child process and where its output goes.
  struct Child {
    std::string name;
    pid_t pid = -1;
    std::filesystem::path log;
  };

  SwiftServer() = default;
  Status WriteConfiguration();
  Status BuildRings();
  Status Launch(const std::string& name,
                const std::vector<std::string>& argv,
                Child& child);
  Status WaitForPort(const Child& child, int port, double timeout_s);
  Status WaitForProxy(double timeout_s);
  std::vector<std::string> ServerArgv(const std::string& kind) const;

  rfs::testing::TempDir dir_;  // Declared first: removed after the stops.
  std::string user_;
  int memcached_port_ = 0;
  int account_port_ = 0;
  int container_port_ = 0;
  int object_port_ = 0;
  int proxy_port_ = 0;
  Child memcached_, account_, container_, object_, proxy_;
};

}  // namespace rfs::storage::testing

#endif  // RFS_STORAGE_TESTING_SWIFT_SERVER_H_
