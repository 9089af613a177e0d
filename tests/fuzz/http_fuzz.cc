// libFuzzer target for the server's request handling: raw request bytes
// through the connection front's head checks, cpp-httplib's parser and
// router, authentication and every route's handler, as one connection of a
// real server in this process (ServeBuffered: no sockets, no threads). The
// server's data directory holds a survey, a fingerprint map and a token of
// every scope; its job workers do not run. In an input, $ADMIN, $UPLOAD,
// $ANALYST and $LOCATE stand for those tokens and $MAP for the map's id, so
// that seeds reach the routes behind authentication.
//
// Beyond memory errors (ASan/UBSan), the target checks what every answer
// must be: a status line, a JSON body for every error, never a 500 (each
// 500 is an error path the server did not foresee).
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include "server/server.h"
#include "server/testing/seeded_data_dir.h"

namespace {

namespace fs = std::filesystem;

struct Env {
  fs::path dir;
  rfs::server::testing::SeededDataDir seeded;
  std::unique_ptr<rfs::server::Server> server;
};

[[noreturn]] void Die(const std::string& why) {
  std::fprintf(stderr, "http_fuzz: %s\n", why.c_str());
  std::abort();
}

Env* MakeEnv() {
  auto* env = new Env;
  env->dir = fs::temp_directory_path() /
             ("rfs-http-fuzz-" + std::to_string(::getpid()));
  fs::remove_all(env->dir);
  auto seeded = rfs::server::testing::SeedDataDir(env->dir / "data", {40});
  if (!seeded.ok()) Die(seeded.status().ToString());
  env->seeded = std::move(*seeded);
  rfs::server::ServerOptions o;
  o.store.data = env->dir / "data";
  o.http.port = 0;
  o.http.workers = 1;
  o.job_workers = 0;
  o.access_log = "";
  o.fsync_chunks = false;
  auto server = rfs::server::Server::Create(o);
  if (!server.ok()) Die(server.status().ToString());
  env->server = std::move(*server);
  if (const auto s = env->server->Start(); !s.ok()) Die(s.ToString());
  std::atexit([] {
    std::error_code ec;
    fs::remove_all(fs::temp_directory_path() /
                       ("rfs-http-fuzz-" + std::to_string(::getpid())),
                   ec);
  });
  return env;
}

void Substitute(std::string& s, const std::string& name, const std::string& v) {
  for (size_t at = s.find(name); at != std::string::npos;
       at = s.find(name, at + v.size())) {
    s.replace(at, name.size(), v);
  }
}

// Every answer in `out`: a status line; an error status is JSON (its body
// is not sent to a HEAD); nothing is a 500.
void CheckAnswers(const std::string& out, const std::string& in) {
  for (size_t at = out.find("HTTP/1.1 "); at != std::string::npos;
       at = out.find("\r\nHTTP/1.1 ", at + 1)) {
    if (out.compare(at, 2, "\r\n") == 0) at += 2;
    const int status = std::atoi(out.c_str() + at + 9);
    if (status < 100 || status > 599) Die("a malformed status line");
    if (status == 500) {
      Die("a 500 for:\n" + in.substr(0, 2000) + "\nanswer:\n" +
          out.substr(at, 2000));
    }
    const size_t head_end = out.find("\r\n\r\n", at);
    if (head_end == std::string::npos) Die("an answer without a whole head");
    if (status >= 400 &&
        out.substr(at, head_end - at).find("Content-Type: application/json") ==
            std::string::npos) {
      Die("an error that is not JSON for:\n" + in.substr(0, 2000));
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static Env* env = MakeEnv();
  std::string in(reinterpret_cast<const char*>(data), size);
  Substitute(in, "$ADMIN", env->seeded.admin_token);
  Substitute(in, "$UPLOAD", env->seeded.upload_token);
  Substitute(in, "$ANALYST", env->seeded.analyst_token);
  Substitute(in, "$LOCATE", env->seeded.locate_token);
  Substitute(in, "$MAP", env->seeded.map_ids.front());
  const std::string out = env->server->ServeBuffered(in);
  CheckAnswers(out, in);
  return 0;
}
