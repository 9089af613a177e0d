#include "server/runs/export.h"

#include <fmt/format.h>

namespace rfs::server::runs {

StatusOr<TrajectoryFormat> ParseTrajectoryFormat(std::string_view name) {
  if (name == "tum") return TrajectoryFormat::kTum;
  if (name == "csv") return TrajectoryFormat::kCsv;
  return InvalidArgumentError("unknown trajectory format '" +
                              std::string(name) + "' (tum or csv)");
}

std::string FormatTrajectory(const std::vector<storage::RunPose>& poses,
                             TrajectoryFormat format,
                             const std::vector<std::string>& header) {
  std::string out;
  out.reserve(poses.size() * 96 + 256);
  for (const std::string& line : header) out += "# " + line + "\n";
  if (format == TrajectoryFormat::kCsv) {
    out += "t_ns,x_m,y_m,z_m,qx,qy,qz,qw,source\n";
  } else {
    out += "# timestamp tx ty tz qx qy qz qw\n";
  }
  // The two formats' lines differ only in the time (ns or seconds), the
  // separator and CSV's trailing source.
  const bool csv = format == TrajectoryFormat::kCsv;
  for (const storage::RunPose& p : poses) {
    const Eigen::Vector3d& t = p.frame_T_base.translation();
    const Eigen::Quaterniond& q = p.frame_T_base.rotation();
    out += csv ? std::to_string(p.t.ns()) : FormatSeconds(p.t);
    const char sep = csv ? ',' : ' ';
    // Metres to the micrometre, the unit quaternion to 1e-9.
    out +=
        fmt::format("{0}{1:.6f}{0}{2:.6f}{0}{3:.6f}", sep, t.x(), t.y(), t.z());
    out += fmt::format("{0}{1:.9f}{0}{2:.9f}{0}{3:.9f}{0}{4:.9f}",
                       sep,
                       q.x(),
                       q.y(),
                       q.z(),
                       q.w());
    if (csv) out += "," + p.source;
    out += '\n';
  }
  return out;
}

std::vector<storage::RunPose> GroundTruthPoses(
    const std::vector<GroundTruthPose>& ground_truth) {
  std::vector<storage::RunPose> out;
  out.reserve(ground_truth.size());
  for (const GroundTruthPose& g : ground_truth) {
    out.push_back({g.t, g.reference_T_body, "ground truth"});
  }
  return out;
}

}  // namespace rfs::server::runs
