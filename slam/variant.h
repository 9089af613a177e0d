#ifndef RFS_SLAM_VARIANT_H_
#define RFS_SLAM_VARIANT_H_

#include <bitset>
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
#include "core/streams.h"
#include "core/time.h"

namespace rfs::slam {

// The SLAM variants a run names ("odometry", "rgbd+qr", ...), behind one small
// interface and a catalogue: a variant declares the survey streams it reads,
// its options (one description each, core/options.h) and a run function over
// typed inputs; the server only loads the inputs, runs and stores the result.

// The survey's record streams a variant may read: those of the stream table
// (core/streams.h), each as its typed record. A stream added to the table is
// one a variant can ask for, with no change here.
using SurveyStreams = streams::BuiltinStreams;
template <typename S>
using SurveyRecordOf = typename S::Record;

// Which streams a variant reads (the loader skips the others), and whether it
// reads the landmark registry.
class VariantInputs {
 public:
  template <typename... S>
  static VariantInputs Of() {
    VariantInputs in;
    (in.streams_.set(SurveyStreams::Index<S>()), ...);
    return in;
  }
  VariantInputs& WithLandmarks() {
    landmarks_ = true;
    return *this;
  }
  // This set and `more`'s.
  VariantInputs& Add(const VariantInputs& more) {
    streams_ |= more.streams_;
    landmarks_ = landmarks_ || more.landmarks_;
    return *this;
  }
  template <typename S>
  bool Has() const {
    return streams_.test(SurveyStreams::Index<S>());
  }
  bool landmarks() const { return landmarks_; }
  // The streams' names (core/streams.h), then "landmarks".
  std::vector<std::string_view> Names() const;

 private:
  std::bitset<SurveyStreams::kSize> streams_;
  bool landmarks_ = false;
};

// The survey as a variant reads it: its sensors, the declared streams in
// memory, with the RGB-D frames by reference (a 20-minute survey holds 6,000
// frame pairs, a few GB decoded, so variants read them one at a time).
struct SurveyData {
  std::string id;  // For messages.
  std::optional<RgbdSensor> rgbd;
  std::optional<MotionSensor> motion;
  std::optional<LaserSensor> laser;
  std::optional<WheelSensor> wheels;
  std::optional<StartPose> start_pose;
  std::optional<GroundTruthInfo> groundtruth;
  // Frames' references are the images' content hashes.
  streams::RecordsOf<SurveyStreams, SurveyRecordOf> records;
  // Printed side of each QR landmark whose size the registry knows, by id.
  std::map<int64_t, double> landmark_side_m;
  // The bytes of a frame's image by its reference; called from one thread
  // at a time.
  std::function<StatusOr<std::string>(const std::string& ref)> read_image;

  // The records of stream S (empty unless the variant declared it).
  template <typename S>
  const std::vector<SurveyRecordOf<S>>& Get() const {
    return records.Of<S>();
  }
  template <typename S>
  std::vector<SurveyRecordOf<S>>& Get() {
    return records.Of<S>();
  }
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
  VariantInputs inputs;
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
