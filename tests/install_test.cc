// Installing rfsurvey as an operator would: `cmake --install` into a
// temporary prefix, and the Debian package built by CPack (scripts/package)
// extracted with dpkg-deb. Each installed binary runs from another working
// directory, serves its own copy of the viewer (not the build tree's) and
// answers /healthz without a token; the package declares a Debian package
// for every shared library the binary needs. (An install into a clean
// Debian 12 root is scripts/check-package-debootstrap: it downloads too much
// for every test run.)
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <csignal>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>

#include "server/http/httplib_include.h"
#include "tests/testing/run_command.h"
#include "tests/testing/server_fixture.h"
#include "tests/testing/server_process.h"

namespace rfs {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::RunCommand;

// The installed tree's config with the data directory moved under `tmp`
// (the service's /var/lib/rfsurvey is not ours to write) and a free port.
fs::path TestConfig(const fs::path& installed, const fs::path& tmp) {
  std::string text = testing::ReadFile(installed);
  EXPECT_THAT(text, HasSubstr("data = \"/var/lib/rfsurvey\"\n"));
  text = std::regex_replace(text,
                            std::regex("data = \"/var/lib/rfsurvey\""),
                            "data = \"" + (tmp / "data").string() + "\"");
  text += "listen = \"127.0.0.1:0\"\naccess-log = \"off\"\n";
  const fs::path out = tmp / "serve.toml";
  std::ofstream(out) << text;
  return out;
}

// Runs the installed `bin` from `tmp`: version, config check, then serve
// from the installed example config; the viewer must be the installed one.
void ExpectInstalledBinaryServes(const fs::path& bin,
                                 const fs::path& config,
                                 const fs::path& web,
                                 const fs::path& tmp) {
  ASSERT_EQ(::chdir(tmp.c_str()), 0);
  auto r = RunCommand({bin.string(), "--version"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("rfsurvey 0."));
  const fs::path ours = TestConfig(config, tmp);
  r = RunCommand({bin.string(), "config", "check", ours.string()});
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;

  // A marker in the installed index.html shows which viewer is served.
  {
    std::ofstream(web / "app" / "index.html", std::ios::app)
        << "<!-- installed copy -->\n";
  }
  const fs::path log = tmp / "serve.log";
  auto server = testing::ServerProcess::Launch(
      {bin.string(), "serve", "--config", ours.string()}, log);
  ASSERT_NE(server, nullptr) << testing::ReadFile(log);
  httplib::Client c(server->url());
  auto live = c.Get("/healthz");
  ASSERT_TRUE(live);
  EXPECT_EQ(live->status, 200);
  EXPECT_EQ(c.Get("/readyz")->status, 200);
  auto index = c.Get("/");
  ASSERT_TRUE(index);
  EXPECT_EQ(index->status, 200);
  EXPECT_THAT(index->body, HasSubstr("<!-- installed copy -->"));
  for (const char* asset : {"/web/app.js",
                            "/web/style.css",
                            "/web/vendor/leaflet/leaflet.js",
                            "/web/vendor/leaflet/leaflet.css",
                            "/web/vendor/leaflet/images/layers.png"}) {
    auto res = c.Get(asset);
    ASSERT_TRUE(res) << asset;
    EXPECT_EQ(res->status, 200) << asset;
  }
  EXPECT_TRUE(fs::exists(tmp / "data" / "rfsurvey.db"));
  server->Signal(SIGTERM);
  EXPECT_EQ(server->Wait(std::chrono::seconds(20)), 0)
      << testing::ReadFile(log);
  ASSERT_EQ(::chdir("/"), 0);
}

TEST(InstallTest, PrefixInstallRunsFromAnotherDirectory) {
  testing::TempDir tmp;
  const fs::path prefix = tmp.path() / "prefix";
  auto r = RunCommand({RFS_CMAKE_COMMAND,
                       "--install",
                       RFS_BUILD_DIR,
                       "--prefix",
                       prefix.string()},
                      std::chrono::seconds(120));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  for (const char* file : {"bin/rfsurvey",
                           "share/rfsurvey/web/app/index.html",
                           "share/rfsurvey/web/vendor/leaflet/leaflet.js",
                           "share/doc/rfsurvey/README.md",
                           "share/doc/rfsurvey/api.md",
                           "share/doc/rfsurvey/examples/serve.toml",
                           "etc/rfsurvey/serve.toml",
                           "lib/systemd/system/rfsurvey.service",
                           "lib/systemd/system/rfsurvey@.service"}) {
    EXPECT_TRUE(fs::exists(prefix / file)) << file;
  }
  const std::string unit =
      testing::ReadFile(prefix / "lib/systemd/system/rfsurvey.service");
  EXPECT_THAT(unit,
              HasSubstr("ExecStart=" + (prefix / "bin/rfsurvey").string() +
                        " serve --config " +
                        (prefix / "etc/rfsurvey/serve.toml").string()));
  EXPECT_THAT(unit, HasSubstr("Type=notify"));
  // Moved elsewhere: the binary finds its viewer relative to itself.
  const fs::path moved = tmp.path() / "moved";
  fs::rename(prefix, moved);
  ExpectInstalledBinaryServes(moved / "bin/rfsurvey",
                              moved / "etc/rfsurvey/serve.toml",
                              moved / "share/rfsurvey/web",
                              tmp.path());
}

// The Depends: field as package names, alternatives included.
std::set<std::string> DependedPackages(const std::string& control) {
  std::set<std::string> names;
  std::smatch m;
  if (!std::regex_search(control, m, std::regex(R"(\n Depends: ([^\n]*))"))) {
    return names;
  }
  const std::string field = m[1];
  const std::regex name(R"((?:^|[,|]\s*)([a-z0-9][a-z0-9+.-]+))");
  for (auto it = std::sregex_iterator(field.begin(), field.end(), name);
       it != std::sregex_iterator();
       ++it) {
    names.insert((*it)[1]);
  }
  return names;
}

// `package` and the virtual packages it provides (libspdlog1.10 provides
// libspdlog1.10-fmt9, the name its shlibs file gives).
std::set<std::string> PackageAndProvides(const std::string& package) {
  std::set<std::string> names = {package};
  auto r = RunCommand({"/usr/bin/dpkg-query", "-W", "-f=${Provides}", package});
  const std::regex name(R"(([a-z0-9][a-z0-9+.-]+)(?:\s*\([^)]*\))?)");
  for (auto it = std::sregex_iterator(r.out.begin(), r.out.end(), name);
       it != std::sregex_iterator();
       ++it) {
    names.insert((*it)[1]);
  }
  return names;
}

// The Debian package that ships each library `binary` links directly.
std::map<std::string, std::string> LibraryPackages(const fs::path& binary) {
  std::map<std::string, std::string> out;
  auto needed = RunCommand({"/usr/bin/objdump", "-p", binary.string()});
  auto resolved = RunCommand({"/usr/bin/ldd", binary.string()});
  std::map<std::string, std::string> paths;
  std::istringstream lines(resolved.out);
  const std::regex arrow(R"(^\s*(\S+) => (/\S+))");
  const std::regex bare(R"(^\s*(/\S+) \()");  // The dynamic loader.
  for (std::string line; std::getline(lines, line);) {
    std::smatch m;
    if (std::regex_search(line, m, arrow)) {
      paths[m[1]] = m[2];
    } else if (std::regex_search(line, m, bare)) {
      paths[fs::path(std::string(m[1])).filename().string()] = m[1];
    }
  }
  std::istringstream dyn(needed.out);
  const std::regex needed_line(R"(^\s*NEEDED\s+(\S+))");
  for (std::string line; std::getline(dyn, line);) {
    std::smatch m;
    if (!std::regex_search(line, m, needed_line)) continue;
    const std::string soname = m[1];
    if (!paths.contains(soname)) {
      ADD_FAILURE() << soname << " does not resolve on this machine";
      continue;
    }
    // dpkg knows a file by the path its package ships it at: the loader's
    // (/lib on a merged /usr) or the link's target.
    auto owner = RunCommand({"/usr/bin/dpkg-query", "-S", paths[soname]});
    if (owner.exit_code != 0) {
      owner = RunCommand(
          {"/usr/bin/dpkg-query", "-S", fs::canonical(paths[soname]).string()});
    }
    out[soname] = owner.out.substr(0, owner.out.find(':'));
  }
  return out;
}

TEST(PackageTest, DebDeclaresItsLibrariesAndRunsFromItsExtractedTree) {
  testing::TempDir tmp;
  auto r = RunCommand({RFS_CPACK_COMMAND,
                       "-G",
                       "DEB",
                       "--config",
                       std::string(RFS_BUILD_DIR) + "/CPackConfig.cmake",
                       "-B",
                       (tmp.path() / "out").string()},
                      std::chrono::seconds(300));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const fs::path deb =
      tmp.path() / "out" / ("rfsurvey_" RFS_VERSION "_amd64.deb");
  ASSERT_TRUE(fs::exists(deb)) << r.out;

  r = RunCommand({"/usr/bin/dpkg-deb", "-I", deb.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string control = r.out;
  EXPECT_THAT(control, HasSubstr(" Package: rfsurvey\n"));
  EXPECT_THAT(control, HasSubstr(" Version: " RFS_VERSION "\n"));
  EXPECT_THAT(control, HasSubstr(" Architecture: amd64\n"));
  for (const char* script : {"postinst", "prerm", "postrm", "conffiles"}) {
    EXPECT_THAT(control, HasSubstr(script)) << script;
  }
  const std::set<std::string> depends = DependedPackages(control);
  EXPECT_TRUE(depends.contains("adduser"));
  // dpkg-shlibdeps, not a hand list: every library the binary links comes
  // from a package that Depends names (with the version it was built on).
  const fs::path root = tmp.path() / "root";
  r = RunCommand({"/usr/bin/dpkg-deb", "-x", deb.string(), root.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto libraries = LibraryPackages(root / "usr/bin/rfsurvey");
  EXPECT_GT(libraries.size(), 20u);
  for (const auto& [soname, package] : libraries) {
    bool declared = false;
    for (const std::string& name : PackageAndProvides(package)) {
      declared = declared || depends.contains(name);
    }
    EXPECT_TRUE(declared) << soname << " comes from " << package
                          << ", which Depends does not name";
  }
  EXPECT_EQ(
      testing::ReadFile(root / "usr/share/doc/rfsurvey/examples/serve.toml"),
      testing::ReadFile(root / "etc/rfsurvey/serve.toml"));
  const std::string unit =
      testing::ReadFile(root / "usr/lib/systemd/system/rfsurvey.service");
  for (const char* line : {"Type=notify",
                           "User=rfsurvey",
                           "StateDirectory=rfsurvey",
                           "ProtectSystem=strict",
                           "NoNewPrivileges=yes",
                           "PrivateTmp=yes",
                           "ExecReload=/bin/kill -HUP $MAINPID",
                           "ExecStart=/usr/bin/rfsurvey serve --config "
                           "/etc/rfsurvey/serve.toml"}) {
    EXPECT_THAT(unit, HasSubstr(std::string(line) + "\n")) << line;
  }
  if (fs::exists("/usr/bin/systemd-analyze")) {
    // The unit as systemd reads it, with the binary where it was extracted.
    const fs::path units = tmp.path() / "units";
    fs::create_directories(units);
    std::ofstream(units / "rfsurvey.service")
        << std::regex_replace(unit,
                              std::regex("/usr/bin/rfsurvey"),
                              (root / "usr/bin/rfsurvey").string());
    r = RunCommand({"/usr/bin/systemd-analyze",
                    "verify",
                    (units / "rfsurvey.service").string()});
    EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
    EXPECT_EQ(r.err, "");
  }
  ExpectInstalledBinaryServes(root / "usr/bin/rfsurvey",
                              root / "etc/rfsurvey/serve.toml",
                              root / "usr/share/rfsurvey/web",
                              tmp.path());
}

}  // namespace
}  // namespace rfs
