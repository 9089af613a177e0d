// The tus 1.0 upload protocol through the real server (in this process, on
// an ephemeral port): each documented status and error code, and an upload
// whose survey matches a direct ingest.
#include <arpa/inet.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <openssl/evp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <thread>

#include "core/encoding.h"
#include "storage/sha256.h"
#include "tests/testing/run_command.h"
#include "tests/testing/server_fixture.h"

namespace rfs {
namespace {

using testing::Body;
using testing::CreateUpload;
using testing::ErrorCode;
using ::testing::HasSubstr;
using testing::PatchChunk;
using testing::TestServer;

const httplib::Headers kTus = {{"Tus-Resumable", "1.0.0"}};

std::string Sha1Header(std::string_view bytes) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EVP_Digest(bytes.data(), bytes.size(), md, &n, EVP_sha1(), nullptr);
  return "sha1 " + Base64Encode(std::string(reinterpret_cast<char*>(md), n));
}

int64_t HeadOffset(httplib::Client& c, const std::string& path) {
  auto res = c.Head(path, kTus);
  if (!res || res->status != 200) return -1;
  return std::stoll(res->get_header_value("Upload-Offset"));
}

class TusProtocolTest : public ::testing::Test {
 protected:
  void SetUp() override {
    bundle_ = testing::MakeBundle(tmp_.path(), "tus-1", 2.5);
    bytes_ = testing::ReadFile(bundle_);
    sha_ = storage::Sha256Hex(bytes_);
  }
  rfs::testing::TempDir tmp_;
  std::filesystem::path bundle_;
  std::string bytes_;
  std::string sha_;
};

TEST_F(TusProtocolTest, OptionsAnnouncesTheExtensionsAndAlgorithms) {
  TestServer s;
  auto c = s.Client(s.tokens().upload);
  auto res = c->Options("/api/v1/uploads");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 204);
  EXPECT_EQ(res->get_header_value("Tus-Version"), "1.0.0");
  EXPECT_EQ(res->get_header_value("Tus-Extension"),
            "creation,checksum,termination,expiration");
  EXPECT_EQ(res->get_header_value("Tus-Checksum-Algorithm"), "sha1,sha256");
  EXPECT_FALSE(res->get_header_value("Tus-Max-Size").empty());
}

TEST_F(TusProtocolTest, ChunkedUploadBecomesASurveyIdenticalToADirectIngest) {
  TestServer s;
  auto c = s.Client(s.tokens().upload);
  const std::string path = CreateUpload(*c, bytes_.size(), sha_);
  ASSERT_THAT(path, HasSubstr("/api/v1/uploads/"));
  auto head = c->Head(path, kTus);
  ASSERT_TRUE(head);
  EXPECT_EQ(head->status, 200);
  EXPECT_EQ(head->get_header_value("Upload-Offset"), "0");
  EXPECT_EQ(head->get_header_value("Upload-Length"),
            std::to_string(bytes_.size()));
  EXPECT_EQ(head->get_header_value("Cache-Control"), "no-store");
  EXPECT_THAT(head->get_header_value("Upload-Expires"), HasSubstr("GMT"));

  // Chunks with sha256, sha1 and no checksum.
  const size_t third = bytes_.size() / 3;
  auto r1 = PatchChunk(*c, path, 0, std::string_view(bytes_).substr(0, third));
  ASSERT_TRUE(r1);
  EXPECT_EQ(r1->status, 204);
  EXPECT_EQ(r1->get_header_value("Upload-Offset"), std::to_string(third));
  const std::string_view second = std::string_view(bytes_).substr(third, third);
  auto r2 = PatchChunk(*c, path, third, second, Sha1Header(second));
  ASSERT_TRUE(r2);
  EXPECT_EQ(r2->status, 204) << r2->body;
  auto r3 = PatchChunk(
      *c, path, 2 * third, std::string_view(bytes_).substr(2 * third), "");
  ASSERT_TRUE(r3);
  ASSERT_EQ(r3->status, 204) << r3->body;
  EXPECT_EQ(r3->get_header_value("Upload-Offset"),
            std::to_string(bytes_.size()));
  const std::string job = r3->get_header_value("Rfs-Job");
  ASSERT_FALSE(job.empty()) << "the final PATCH names the ingest job";

  const auto done = testing::WaitForUpload(*c, path, std::chrono::seconds(20));
  ASSERT_EQ(done.value("status", ""), "ingested") << done.dump(2);
  EXPECT_EQ(done["survey_id"], "tus-1");
  EXPECT_EQ(done["job"]["id"].get<int64_t>(), std::stoll(job));
  EXPECT_EQ(done["job"]["result"]["already_present"], false);

  auto direct = testing::DirectIngest(bundle_, tmp_.path() / "direct");
  ASSERT_TRUE(direct.ok()) << direct.status();
  auto uploaded = testing::LoadSurvey(s.data_dir(), SurveyId("tus-1"));
  auto reference =
      testing::LoadSurvey(tmp_.path() / "direct", SurveyId("tus-1"));
  ASSERT_TRUE(uploaded.ok()) << uploaded.status();
  ASSERT_TRUE(reference.ok());
  EXPECT_EQ(*uploaded, *reference);
  EXPECT_GT(uploaded->counts.Of("frames"), 0);
  // The spool file is gone once ingested.
  EXPECT_TRUE(std::filesystem::is_empty(s.data_dir() / "spool" / "uploads"));
}

TEST_F(TusProtocolTest, WrongOffsetIs409AndChangesNothing) {
  TestServer s;
  auto c = s.Client(s.tokens().upload);
  const std::string path = CreateUpload(*c, bytes_.size(), sha_);
  ASSERT_EQ(
      PatchChunk(*c, path, 0, std::string_view(bytes_).substr(0, 1000))->status,
      204);
  auto res =
      PatchChunk(*c, path, 500, std::string_view(bytes_).substr(500, 1000));
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 409);
  EXPECT_EQ(ErrorCode(res), "offset_mismatch");
  EXPECT_EQ(Body(res)["error"]["details"]["expected"], 1000);
  EXPECT_EQ(HeadOffset(*c, path), 1000);
  // The connection stays usable after the refused body.
  EXPECT_EQ(
      PatchChunk(*c, path, 1000, std::string_view(bytes_).substr(1000, 10))
          ->status,
      204);
}

TEST_F(TusProtocolTest, WrongChecksumIs460AndTheChunkIsDiscarded) {
  TestServer s;
  auto c = s.Client(s.tokens().upload);
  const std::string path = CreateUpload(*c, bytes_.size(), sha_);
  const std::string chunk = bytes_.substr(0, 4096);
  std::string corrupted = chunk;
  corrupted[100] ^= 1;
  httplib::Headers h = kTus;
  h.emplace("Upload-Offset", "0");
  h.emplace("Upload-Checksum", Sha1Header(chunk));
  auto res = c->Patch(path, h, corrupted, "application/offset+octet-stream");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 460);
  EXPECT_EQ(ErrorCode(res), "checksum_mismatch");
  EXPECT_EQ(Body(res)["error"]["details"]["scope"], "chunk");
  EXPECT_EQ(HeadOffset(*c, path), 0);
  const auto part = s.data_dir() / "spool" / "uploads" /
                    (path.substr(path.rfind('/') + 1) + ".part");
  EXPECT_EQ(std::filesystem::file_size(part), 0u) << "nothing of it is kept";
  EXPECT_EQ(PatchChunk(*c, path, 0, chunk)->status, 204);

  h.erase("Upload-Checksum");
  h.emplace("Upload-Checksum", "md5 AAAA");
  h.erase("Upload-Offset");
  h.emplace("Upload-Offset", "4096");
  auto unsupported = c->Patch(path, h, "x", "application/offset+octet-stream");
  EXPECT_EQ(unsupported->status, 400);
  EXPECT_EQ(ErrorCode(unsupported), "invalid_argument");
}

TEST_F(TusProtocolTest, UnknownUploadsAre404) {
  TestServer s;
  auto c = s.Client(s.tokens().upload);
  const std::string unknown = "/api/v1/uploads/" + std::string(32, 'a');
  auto head = c->Head(unknown, kTus);
  EXPECT_EQ(head->status, 404);
  auto patch = PatchChunk(*c, unknown, 0, "abc");
  EXPECT_EQ(patch->status, 404);
  EXPECT_EQ(ErrorCode(patch), "not_found");
  EXPECT_EQ(c->Get("/api/v1/uploads/not-an-id")->status, 404);
  EXPECT_EQ(ErrorCode(c->Delete(unknown, kTus)), "not_found");
  // Another uploader's upload looks the same as a missing one.
  const std::string mine = CreateUpload(*c, bytes_.size(), sha_);
  auto other = s.Client(s.tokens().upload2);
  EXPECT_EQ(other->Head(mine, kTus)->status, 404);
  EXPECT_EQ(s.Client(s.tokens().analyst)->Head(mine, kTus)->status, 200);
}

TEST_F(TusProtocolTest, ExpiredUploadsAre410AndCleanedUp) {
  TestServer s([](server::ServerOptions& o) {
    o.upload_lifetime_s = 0.3;
    o.upload_sweep_s = 0.1;
  });
  auto c = s.Client(s.tokens().upload);
  const std::string path = CreateUpload(*c, bytes_.size(), sha_);
  ASSERT_EQ(
      PatchChunk(*c, path, 0, std::string_view(bytes_).substr(0, 100))->status,
      204);
  const auto part = s.data_dir() / "spool" / "uploads" /
                    (path.substr(path.rfind('/') + 1) + ".part");
  ASSERT_TRUE(std::filesystem::exists(part));
  // The sweeper deletes the bytes once the lifetime is over.
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (std::filesystem::exists(part) &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_FALSE(std::filesystem::exists(part)) << "the sweeper deleted it";
  auto head = c->Head(path, kTus);
  EXPECT_EQ(head->status, 410);
  auto patch =
      PatchChunk(*c, path, 100, std::string_view(bytes_).substr(100, 10));
  EXPECT_EQ(patch->status, 410);
  EXPECT_EQ(ErrorCode(patch), "upload_expired");
  EXPECT_EQ(Body(c->Get(path))["state"], "expired");
}

TEST_F(TusProtocolTest, OversizedUploadsAndChunksAre413) {
  TestServer s([](server::ServerOptions& o) {
    o.max_upload_bytes = 1 << 20;
    o.http.max_stream_bytes = 64 << 10;
  });
  auto c = s.Client(s.tokens().upload);
  httplib::Headers h = kTus;
  h.emplace("Upload-Length", std::to_string((1 << 20) + 1));
  h.emplace("Upload-Metadata",
            "filename YS50YXI=,sha256 " + Base64Encode(sha_));
  auto create = c->Post("/api/v1/uploads", h, "", "text/plain");
  EXPECT_EQ(create->status, 413);
  EXPECT_EQ(ErrorCode(create), "payload_too_large");

  const std::string path = CreateUpload(*c, 100'000, sha_);
  auto big = PatchChunk(*c, path, 0, std::string(70'000, 'x'));
  ASSERT_TRUE(big);
  EXPECT_EQ(big->status, 413);
  EXPECT_EQ(ErrorCode(big), "payload_too_large");
  auto c2 = s.Client(s.tokens().upload);
  const std::string small = CreateUpload(*c2, 10, sha_);
  auto past_end = PatchChunk(*c2, small, 0, std::string(11, 'x'));
  EXPECT_EQ(past_end->status, 413);
  EXPECT_EQ(HeadOffset(*c2, small), 0);
}

TEST_F(TusProtocolTest, MalformedRequestsGetTheirStatus) {
  TestServer s;
  auto c = s.Client(s.tokens().upload);
  // No Tus-Resumable: 412.
  auto no_version =
      c->Post("/api/v1/uploads", {{"Upload-Length", "10"}}, "", "text/plain");
  EXPECT_EQ(no_version->status, 412);
  EXPECT_EQ(ErrorCode(no_version), "unsupported_tus_version");
  EXPECT_EQ(no_version->get_header_value("Tus-Version"), "1.0.0");
  // Metadata without the bundle's SHA-256: 400.
  httplib::Headers h = kTus;
  h.emplace("Upload-Length", "10");
  h.emplace("Upload-Metadata", "filename YS50YXI=");
  auto no_sha = c->Post("/api/v1/uploads", h, "", "text/plain");
  EXPECT_EQ(no_sha->status, 400);
  EXPECT_EQ(Body(no_sha)["error"]["details"]["key"], "sha256");
  h.erase("Upload-Metadata");
  h.emplace("Upload-Metadata", "filename !!!");
  EXPECT_EQ(c->Post("/api/v1/uploads", h, "", "text/plain")->status, 400);
  httplib::Headers defer = kTus;
  defer.emplace("Upload-Defer-Length", "1");
  EXPECT_EQ(c->Post("/api/v1/uploads", defer, "", "text/plain")->status, 400);
  // A PATCH that is not application/offset+octet-stream: 415.
  const std::string path = CreateUpload(*c, 10, sha_);
  httplib::Headers p = kTus;
  p.emplace("Upload-Offset", "0");
  auto wrong_type = c->Patch(path, p, "abc", "application/json");
  EXPECT_EQ(wrong_type->status, 415);
  EXPECT_EQ(ErrorCode(wrong_type), "unsupported_media_type");
}

// Opens a raw connection and starts a PATCH whose body never finishes.
int StartSlowPatch(int port,
                   const std::string& path,
                   const std::string& token) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<uint16_t>(port));
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    return -1;
  }
  const std::string head =
      "PATCH " + path +
      " HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " + token +
      "\r\nTus-Resumable: 1.0.0\r\nUpload-Offset: 0\r\nContent-Type: "
      "application/offset+octet-stream\r\nContent-Length: 1000\r\n\r\n" +
      std::string(10, 'x');
  (void)::send(fd, head.data(), head.size(), MSG_NOSIGNAL);
  return fd;
}

TEST_F(TusProtocolTest, ASecondConcurrentWriterGets423) {
  TestServer s;
  auto c = s.Client(s.tokens().upload);
  const std::string path = CreateUpload(*c, bytes_.size(), sha_);
  const int slow = StartSlowPatch(s.port(), path, s.tokens().upload);
  ASSERT_GE(slow, 0);
  int status = 0;
  for (int i = 0; i < 200 && status != 423; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    status = PatchChunk(*c, path, 0, "abc")->status;
  }
  EXPECT_EQ(status, 423);
  auto locked = PatchChunk(*c, path, 0, "abc");
  EXPECT_EQ(ErrorCode(locked), "upload_locked");
  EXPECT_EQ(c->Delete(path, kTus)->status, 423);
  // HEAD still answers while the writer holds the upload.
  EXPECT_EQ(HeadOffset(*c, path), 0);
  // The first writer's connection drops: its 10 bytes are kept (no checksum)
  // and the upload is free again.
  ::close(slow);
  int64_t offset = -1;
  for (int i = 0; i < 200 && offset != 10; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    offset = HeadOffset(*c, path);
  }
  EXPECT_EQ(offset, 10);
  EXPECT_EQ(PatchChunk(*c, path, 10, "abc")->status, 204);
}

TEST_F(TusProtocolTest, TerminationDeletesAnUnfinishedUpload) {
  TestServer s;
  auto c = s.Client(s.tokens().upload);
  const std::string path = CreateUpload(*c, bytes_.size(), sha_);
  ASSERT_EQ(PatchChunk(*c, path, 0, "abc")->status, 204);
  auto del = c->Delete(path, kTus);
  EXPECT_EQ(del->status, 204);
  EXPECT_EQ(c->Head(path, kTus)->status, 404);
  EXPECT_TRUE(std::filesystem::is_empty(s.data_dir() / "spool" / "uploads"));
}

TEST_F(TusProtocolTest, AWholeBundleThatDoesNotMatchItsSha256Fails) {
  TestServer s;
  auto c = s.Client(s.tokens().upload);
  const std::string path = CreateUpload(*c, 100, std::string(64, 'e'));
  auto res = PatchChunk(*c, path, 0, std::string(100, 'z'));
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 460);
  EXPECT_EQ(ErrorCode(res), "checksum_mismatch");
  EXPECT_EQ(Body(res)["error"]["details"]["scope"], "upload");
  auto head = c->Head(path, kTus);
  EXPECT_EQ(head->status, 410);
  auto patch = PatchChunk(*c, path, 100, "");
  EXPECT_EQ(ErrorCode(patch), "upload_failed");
  const auto body = Body(c->Get(path));
  EXPECT_EQ(body["state"], "failed");
  EXPECT_EQ(body["error"]["code"], "checksum_mismatch");
  EXPECT_EQ(testing::SurveyCount(s.data_dir()), 0);
}

TEST_F(TusProtocolTest, ACompleteUploadCannotBeTerminatedOrExtended) {
  TestServer s;
  auto c = s.Client(s.tokens().upload);
  const std::string path = CreateUpload(*c, bytes_.size(), sha_);
  ASSERT_EQ(PatchChunk(*c, path, 0, bytes_)->status, 204);
  auto del = c->Delete(path, kTus);
  EXPECT_EQ(del->status, 409);
  EXPECT_EQ(ErrorCode(del), "conflict");
  auto more = PatchChunk(*c, path, 5, "x");
  EXPECT_EQ(more->status, 409);
  EXPECT_EQ(HeadOffset(*c, path), static_cast<int64_t>(bytes_.size()));
  EXPECT_EQ(
      testing::WaitForUpload(*c, path, std::chrono::seconds(20))["status"],
      "ingested");
}

}  // namespace
}  // namespace rfs
