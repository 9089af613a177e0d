#include "slam/testing/simulated_survey.h"

#include <fstream>
#include <iterator>
#include <system_error>

#include "ingest/bundle_reader.h"

namespace rfs::slam::testing {
namespace {

namespace fs = std::filesystem;

// Keeps the records in memory and moves every verified image out of the
// spool into `image_dir`, named by its SHA-256 (a frame store's layout).
class SurveySink : public ingest::MemorySink {
 public:
  explicit SurveySink(fs::path image_dir) : image_dir_(std::move(image_dir)) {}

  Status OnBlob(const std::string& member,
                const std::string& sha256,
                uint64_t /*size_bytes*/,
                const fs::path& spooled_file) override {
    const fs::path target = image_dir_ / sha256;
    std::error_code error;
    fs::rename(spooled_file, target, error);
    if (error) {
      return IoError("cannot move " + spooled_file.string() + " to " +
                     target.string() + ": " + error.message());
    }
    images[member] = target;
    return Status::Ok();
  }

  std::map<std::string, fs::path> images;

 private:
  fs::path image_dir_;
};

StatusOr<std::vector<uint8_t>> ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return IoError("cannot open " + path.string());
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  if (in.bad()) return IoError("cannot read " + path.string());
  return bytes;
}

}  // namespace

FrameLoader SimulatedSurvey::Loader() const {
  return [this](size_t /*index*/,
                const RgbdFrameRef& ref) -> StatusOr<EncodedRgbdFrame> {
    const auto rgb = images.find(ref.rgb_ref);
    const auto depth = images.find(ref.depth_ref);
    if (rgb == images.end() || depth == images.end()) {
      return NotFoundError("the bundle holds no " +
                           (rgb == images.end() ? ref.rgb_ref : ref.depth_ref));
    }
    EncodedRgbdFrame frame;
    RFS_ASSIGN_OR_RETURN(frame.rgb, ReadFile(rgb->second));
    RFS_ASSIGN_OR_RETURN(frame.depth, ReadFile(depth->second));
    return frame;
  };
}

StatusOr<SimulatedSurvey> SimulateSurvey(const sim::SimulationOptions& options,
                                         const fs::path& work_dir) {
  const fs::path bundle = work_dir / "survey.tar";
  RFS_ASSIGN_OR_RETURN(sim::SimulationResult simulated,
                       sim::Simulate(options, bundle));
  const fs::path spool = work_dir / "spool";
  const fs::path image_dir = work_dir / "images";
  fs::create_directories(spool);
  fs::create_directories(image_dir);
  SurveySink sink(image_dir);
  ingest::ValidationReport report;
  ingest::BundleReaderOptions reader_options;
  reader_options.spool_dir = spool;
  const auto stats = ingest::ReadBundle(bundle, reader_options, sink, report);
  std::error_code ignored;
  fs::remove(bundle, ignored);
  RFS_RETURN_IF_ERROR(stats);
  if (!report.ok()) return report.ToStatus();
  const ingest::Manifest& manifest = sink.manifest;
  if (!manifest.rgbd || !manifest.motion) {
    return FailedPreconditionError(
        "the simulated bundle has no RGB-D sensor or motion block");
  }
  SimulatedSurvey out;
  out.simulation = simulated.summary;
  out.survey.encoder = std::move(sink.Of<streams::Odometry>());
  out.survey.commands = std::move(sink.Of<streams::Commands>());
  out.survey.frames = std::move(sink.Of<streams::Frames>());
  out.survey.sensors.rgb_camera = manifest.rgbd->rgb;
  out.survey.sensors.depth_camera = manifest.rgbd->depth;
  out.survey.sensors.depth_scale_m_per_unit =
      manifest.rgbd->depth_scale_m_per_unit;
  out.survey.sensors.base_T_camera = manifest.rgbd->base_T_camera;
  out.survey.sensors.camera_T_depth = manifest.rgbd->camera_T_depth;
  out.ground_truth = std::move(sink.Of<streams::GroundTruth>());
  out.turn_speed_radps = manifest.motion->turn_speed_radps;
  out.images = std::move(sink.images);
  return out;
}

}  // namespace rfs::slam::testing
