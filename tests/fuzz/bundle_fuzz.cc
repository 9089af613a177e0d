// libFuzzer target for the bundle parsers: manifest.json, every CSV stream and
// landmarks.json, through the same ReadBundle path an upload takes. The first
// input byte picks the member, the rest is its content; the member is packed
// with a consistent manifest into a tar on tmpfs.
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/qr_landmark.h"
#include "core/streams.h"
#include "ingest/bundle_format.h"
#include "ingest/bundle_reader.h"
#include "ingest/manifest.h"
#include "ingest/testing/tar_builder.h"

namespace {

const std::string& TarPath() {
  static const std::string path = [] {
    const char* shm = "/dev/shm";
    const std::string dir =
        std::filesystem::is_directory(shm)
            ? shm
            : std::filesystem::temp_directory_path().string();
    return dir + "/rfs-fuzz-" + std::to_string(getpid()) + ".tar";
  }();
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rfs::ingest;
  if (size == 0) return 0;
  namespace streams = rfs::streams;
  // In the order the seeds' first byte was chosen for.
  static constexpr std::string_view kMembers[] = {
      streams::Odometry::kMember,
      streams::OdometryPoses::kMember,
      streams::Commands::kMember,
      streams::Frames::kMember,
      streams::Wifi::kMember,
      streams::Sonar::kMember,
      streams::WheelEncoders::kMember,
      streams::Scans::kMember,
      streams::GroundTruth::kMember,
      kLandmarksMember,
  };
  const std::string content(reinterpret_cast<const char*>(data) + 1, size - 1);
  const uint8_t selector = data[0] % 12;

  if (selector == 10) {
    ValidationReport report;
    auto m = ParseManifest(content, report);
    if (m.ok()) {
      ValidationReport again;
      // What we write we must read back.
      if (!ParseManifest(ManifestToJson(*m), again).ok()) std::abort();
    }
    return 0;
  }
  if (selector == 11) {
    auto l = rfs::ParseQrLandmark(content);
    if (l.ok() && !rfs::ParseQrLandmark(rfs::FormatQrLandmark(*l)).ok())
      std::abort();
    return 0;
  }
  const std::string member(kMembers[selector]);
  testing::TarBuilder tar;
  tar.File("manifest.json", testing::ManifestFor("fuzz", {{member, content}}));
  tar.File(member, content);
  if (!tar.Write(TarPath()).ok()) return 0;
  BundleReaderOptions options;
  options.limits.max_csv_line_bytes = 4096;
  MemorySink sink;
  ValidationReport report;
  (void)ReadBundle(TarPath(), options, sink, report);
  return 0;
}
