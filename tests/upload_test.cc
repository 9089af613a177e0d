// rfsurvey upload and its client library against the real server: a link
// that drops every few hundred kilobytes, ten concurrent uploads, the same
// bundle twice, TLS, an unreachable server, a bad bundle.
#include <arpa/inet.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <fstream>
#include <set>
#include <thread>

#include "server/upload/upload_client.h"
#include "storage/sha256.h"
#include "tests/testing/cutting_proxy.h"
#include "tests/testing/run_command.h"
#include "tests/testing/server_fixture.h"

namespace rfs {
namespace {

using ::testing::HasSubstr;
using testing::TestServer;

server::upload::UploadClientOptions Options(const std::string& url,
                                            const std::string& token) {
  server::upload::UploadClientOptions o;
  o.server_url = url;
  o.token = token;
  o.initial_backoff_s = 0.02;
  o.max_backoff_s = 0.2;
  o.give_up_after_s = 20;
  o.poll_interval_s = 0.05;
  o.ingest_timeout_s = 60;
  return o;
}

TEST(UploadTest, CliSurvivesALinkThatDropsEveryFewHundredKilobytes) {
  TestServer s;
  const auto bundle = testing::MakeBundle(s.tmp(), "flaky-1", 24);
  testing::CuttingProxy::Options cut;
  cut.min_cut_bytes = 256 << 10;
  cut.max_cut_bytes = 2 << 20;
  cut.seed = 20260101;
  testing::CuttingProxy proxy(s.port(), cut);
  const auto run =
      testing::RunUpload(bundle,
                         "http://127.0.0.1:" + std::to_string(proxy.port()),
                         s.tokens().upload,
                         {"--chunk-size",
                          "4MiB",
                          "--backoff-initial",
                          "0.02",
                          "--backoff-max",
                          "0.2",
                          "--give-up-after",
                          "30"},
                         std::chrono::seconds(120));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("ingested survey flaky-1"));
  EXPECT_THAT(run.err, HasSubstr("MB/s"));
  EXPECT_THAT(run.err, HasSubstr("ETA"));
  EXPECT_GE(proxy.cuts(), 20) << run.err;
  std::printf("%d cuts; %.1f MB forwarded for a %.1f MB bundle\n",
              proxy.cuts(),
              static_cast<double>(proxy.forwarded_bytes()) / 1e6,
              static_cast<double>(std::filesystem::file_size(bundle)) / 1e6);

  ASSERT_TRUE(testing::DirectIngest(bundle, s.tmp() / "direct").ok());
  auto uploaded = testing::LoadSurvey(s.data_dir(), SurveyId("flaky-1"));
  auto reference = testing::LoadSurvey(s.tmp() / "direct", SurveyId("flaky-1"));
  ASSERT_TRUE(uploaded.ok()) << uploaded.status();
  ASSERT_TRUE(reference.ok()) << reference.status();
  EXPECT_EQ(*uploaded, *reference);
}

TEST(UploadTest, TenConcurrentUploadsIngestAndTheSameBundleTwiceIsOneSurvey) {
  TestServer s;
  std::vector<std::filesystem::path> bundles;
  for (int i = 0; i < 10; ++i) {
    bundles.push_back(testing::MakeBundle(s.tmp(),
                                          "many-" + std::to_string(i),
                                          1.5,
                                          static_cast<uint32_t>(i + 7)));
  }
  std::vector<server::upload::UploadResult> results(bundles.size());
  {
    std::vector<std::thread> threads;
    for (size_t i = 0; i < bundles.size(); ++i) {
      threads.emplace_back([&, i] {
        auto o = Options(s.url(), s.tokens().upload);
        o.chunk_bytes = 512 << 10;
        results[i] = server::upload::UploadBundle(bundles[i], o);
      });
    }
    for (auto& t : threads) t.join();
  }
  std::set<std::string> ids;
  for (size_t i = 0; i < results.size(); ++i) {
    ASSERT_TRUE(results[i].status.ok()) << i << ": " << results[i].status;
    EXPECT_EQ(results[i].survey_id, "many-" + std::to_string(i));
    EXPECT_FALSE(results[i].already_present);
    ids.insert(results[i].survey_id);
  }
  EXPECT_EQ(ids.size(), 10u);
  EXPECT_EQ(testing::SurveyCount(s.data_dir()), 10);

  // The same bundle again, twice at once: one survey, no new row.
  server::upload::UploadResult again[2];
  {
    std::thread a([&] {
      again[0] = server::upload::UploadBundle(
          bundles[3], Options(s.url(), s.tokens().upload));
    });
    std::thread b([&] {
      again[1] = server::upload::UploadBundle(
          bundles[3], Options(s.url(), s.tokens().upload));
    });
    a.join();
    b.join();
  }
  for (const auto& r : again) {
    ASSERT_TRUE(r.status.ok()) << r.status;
    EXPECT_EQ(r.survey_id, "many-3");
    EXPECT_TRUE(r.already_present);
  }
  EXPECT_EQ(testing::SurveyCount(s.data_dir()), 10);
  auto stored = testing::LoadSurvey(s.data_dir(), SurveyId("many-3"));
  ASSERT_TRUE(testing::DirectIngest(bundles[3], s.tmp() / "direct").ok());
  auto reference = testing::LoadSurvey(s.tmp() / "direct", SurveyId("many-3"));
  ASSERT_TRUE(stored.ok());
  ASSERT_TRUE(reference.ok());
  EXPECT_EQ(*stored, *reference);
}

TEST(UploadTest, AClientGoesOnWithAnUnfinishedUploadAndReportsConflicts) {
  TestServer s;
  const auto bundle = testing::MakeBundle(s.tmp(), "resume-1", 4);
  const std::string bytes = testing::ReadFile(bundle);
  {
    // An earlier client sent half and died.
    auto c = s.Client(s.tokens().upload);
    const std::string path =
        testing::CreateUpload(*c, bytes.size(), storage::Sha256Hex(bytes));
    ASSERT_EQ(
        testing::PatchChunk(
            *c, path, 0, std::string_view(bytes).substr(0, bytes.size() / 2))
            ->status,
        204);
  }
  const auto r =
      server::upload::UploadBundle(bundle, Options(s.url(), s.tokens().upload));
  ASSERT_TRUE(r.status.ok()) << r.status;
  EXPECT_TRUE(r.resumed);
  EXPECT_EQ(r.sent_bytes, bytes.size() - bytes.size() / 2);
  EXPECT_EQ(r.survey_id, "resume-1");
  // Another token's unfinished upload of the same bytes is not touched.
  auto other = s.Client(s.tokens().upload2);
  const std::string theirs =
      testing::CreateUpload(*other, bytes.size(), storage::Sha256Hex(bytes));
  const auto again =
      server::upload::UploadBundle(bundle, Options(s.url(), s.tokens().upload));
  ASSERT_TRUE(again.status.ok());
  EXPECT_FALSE(again.resumed);
  EXPECT_TRUE(again.already_present);
  EXPECT_EQ(testing::Body(other->Get(theirs))["offset"], 0);

  // The same survey id with other content: the ingest refuses it.
  std::filesystem::create_directories(s.tmp() / "other");
  const auto impostor =
      testing::MakeBundle(s.tmp() / "other", "resume-1", 1, 99);
  const auto conflict = server::upload::UploadBundle(
      impostor, Options(s.url(), s.tokens().upload));
  EXPECT_EQ(conflict.status.code(), StatusCode::kAlreadyExists)
      << conflict.status;
  EXPECT_THAT(conflict.status.message(), HasSubstr("conflict"));
}

TEST(UploadTest, HttpsWithAPrivateCertificate) {
  rfs::testing::TempDir certs;
  const auto cert = certs.path() / "cert.pem";
  const auto key = certs.path() / "key.pem";
  const auto made = testing::RunCommand({"/usr/bin/openssl",
                                         "req",
                                         "-x509",
                                         "-newkey",
                                         "rsa:2048",
                                         "-nodes",
                                         "-days",
                                         "2",
                                         "-subj",
                                         "/CN=127.0.0.1",
                                         "-addext",
                                         "subjectAltName=IP:127.0.0.1",
                                         "-keyout",
                                         key.string(),
                                         "-out",
                                         cert.string()});
  ASSERT_EQ(made.exit_code, 0) << made.err;
  TestServer s([&](server::ServerOptions& o) {
    o.http.tls_cert_file = cert.string();
    o.http.tls_key_file = key.string();
  });
  ASSERT_THAT(s.url(), HasSubstr("https://"));
  const auto bundle = testing::MakeBundle(s.tmp(), "tls-1", 1.0);
  auto o = Options(s.url(), s.tokens().upload);
  o.ca_cert_file = cert.string();
  const auto r = server::upload::UploadBundle(bundle, o);
  ASSERT_TRUE(r.status.ok()) << r.status;
  EXPECT_EQ(r.survey_id, "tls-1");
  // Without trusting the certificate the client refuses at once.
  auto untrusted = Options(s.url(), s.tokens().upload);
  const auto refused = server::upload::UploadBundle(bundle, untrusted);
  EXPECT_EQ(refused.status.code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(refused.status.message(), HasSubstr("not trusted"));
  // Plain HTTP gets nothing from a TLS port.
  httplib::Client plain("http://127.0.0.1:" + std::to_string(s.port()));
  plain.set_read_timeout(2, 0);
  auto res = plain.Get("/api/v1/health");
  EXPECT_TRUE(!res || res->status >= 400);
}

TEST(UploadTest, CliExitCodes) {
  TestServer s;
  const auto bundle = testing::MakeBundle(s.tmp(), "codes-1", 0.5);
  // Nothing listens there: unavailable (5) after the give-up time.
  int closed_port = 0;
  {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
    socklen_t len = sizeof(addr);
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
    closed_port = ntohs(addr.sin_port);
    ::close(fd);  // Bound, never listening: connections are refused.
  }
  auto down = testing::RunUpload(
      bundle,
      "http://127.0.0.1:" + std::to_string(closed_port),
      s.tokens().upload,
      {"--backoff-initial", "0.05", "--give-up-after", "0.5"},
      std::chrono::seconds(30));
  EXPECT_EQ(down.exit_code, 5) << down.err;
  // A token the server does not know.
  auto bad_token = testing::RunUpload(bundle, s.url(), "rfs_x");
  EXPECT_EQ(bad_token.exit_code, 1);
  EXPECT_THAT(bad_token.err, HasSubstr("401"));
  // A token without the upload scope.
  auto analyst = testing::RunUpload(bundle, s.url(), s.tokens().analyst);
  EXPECT_EQ(analyst.exit_code, 1);
  EXPECT_THAT(analyst.err, HasSubstr("forbidden"));
  // Bytes that are not a bundle: uploaded, then refused by the ingest (3).
  const auto junk = s.tmp() / "junk.tar";
  {
    std::ofstream out(junk, std::ios::binary);
    out << std::string(10'000, 'j');
  }
  auto invalid = testing::RunUpload(junk, s.url(), s.tokens().upload);
  EXPECT_EQ(invalid.exit_code, 3) << invalid.err;
  EXPECT_THAT(invalid.err, HasSubstr("invalid_bundle"));
}

}  // namespace
}  // namespace rfs
