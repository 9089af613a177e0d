#ifndef RFS_SLAM_VARIANT_H_
#define RFS_SLAM_VARIANT_H_

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/options.h"
#include "core/progress.h"
#include "core/records.h"
#include "core/rigid.h"
#include "core/sensors.h"
#include "core/status.h"
#include "core/time.h"

namespace rfs::slam {

// The SLAM variants a run names ("odometry", "rgbd+qr", ...), behind one small
// interface and a catalogue: a variant declares the survey streams it reads,
// its options (one description each, core/options.h) and a run function over
// typed inputs; the server only loads the inputs, runs and stores the result.

// A survey's record streams, as a variant asks for them: the streams of the
// stream table (core/streams.h, whose names SurveyStreamName gives) and the
// landmark registry.
enum class SurveyStream {
  kCommands,
  kOdometry,
  kOdometryPoses,
  kWheelEncoders,
  kFrames,
  kScans,
  kGroundTruth,
  kLandmarks,
};
std::string_view SurveyStreamName(SurveyStream stream);

// The survey as a variant reads it: its sensors, the small streams in memory
// and the RGB-D frames by reference (a 20-minute survey holds 6,000 frame
// pairs, a few GB decoded, so variants read them one at a time).
struct SurveyData {
  std::string id;  // For messages.
  std::optional<RgbdSensor> rgbd;
  std::optional<MotionSensor> motion;
  std::optional<LaserSensor> laser;
  std::optional<WheelSensor> wheels;
  std::optional<StartPose> start_pose;
  std::optional<GroundTruthInfo> groundtruth;
  std::vector<MotorCommand> commands;
  std::vector<OdometrySample> odometry;
  std::vector<OdometryPose> odometry_poses;
  std::vector<WheelEncoderSample> wheel_encoders;
  std::vector<RgbdFrameRef> frames;  // References are content hashes.
  std::vector<Scan2d> scans;
  std::vector<GroundTruthPose> ground_truth;
  // Printed side of each QR landmark whose size the registry knows, by id.
  std::map<int64_t, double> landmark_side_m;
  // The bytes of a frame's image by its reference; called from one thread
  // at a time.
  std::function<StatusOr<std::string>(const std::string& ref)> read_image;
};

// One pose of a result: the base in the run's frame, and what gave it
// ("tinyslam", "rgbd", "odometry-fallback", ...).
struct VariantPose {
  Time t;
  Rigid3d frame_T_base;
  std::string source;
};

// The artifact of an `rgbd` run holding its fused model: a binary PLY of
// coloured points in the map frame (rfsurvey export cloud reads it).
inline constexpr std::string_view kRgbdModelArtifact = "model.ply";

struct VariantArtifact {
  std::string name;  // "occupancy.png", "model.ply"
  std::string media_type;
  std::string bytes;
};

struct VariantResult {
  std::vector<VariantPose> map_poses;  // Strictly increasing times.
  // The building frame (registered variants, or a ground truth in it).
  std::vector<VariantPose> building_poses;
  std::vector<VariantArtifact> artifacts;
  std::string summary_json = "{}";  // A JSON object.
};

// What a run of a variant sees. The same survey, options and seed give the
// same result.
struct VariantInput {
  const SurveyData& survey;
  // The effective options, in the order of the variant's OptionList.
  const OptionValues& options;
  int64_t seed = 0;
  // The trajectory of the run a derived variant starts from (`+qr` with a
  // source_run); empty for the others.
  std::vector<VariantPose> source_map_poses;
  RunHooks hooks;
};

struct Variant {
  std::string name;
  std::string description;
  // The streams it reads; the loader may skip the others.
  std::vector<SurveyStream> inputs;
  OptionList options;
  // kCancelled when hooks.Cancelled() turned true; FailedPrecondition when the
  // survey lacks what the variant needs.
  std::function<StatusOr<VariantResult>(const VariantInput&)> run;
};

class VariantCatalog {
 public:
  // kAlreadyExists for a name taken; kInvalidArgument without a name or a
  // run function.
  Status Add(Variant variant);
  const Variant* Find(std::string_view name) const;
  std::vector<const Variant*> All() const;

 private:
  std::map<std::string, Variant, std::less<>> variants_;
};

// The variants of this build: odometry, odometry+bearing, groundtruth, rgbd,
// dpslam, graph, and the `+qr` of each SLAM one.
const VariantCatalog& BuiltInVariants();

}  // namespace rfs::slam

#endif  // RFS_SLAM_VARIANT_H_
