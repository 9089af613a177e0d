#include "slam/relations.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <span>

#include "slam/internal/text_fields.h"

namespace rfs::slam {
namespace {

// R = Rz(yaw) Ry(pitch) Rx(roll).
Eigen::Quaterniond FromRollPitchYaw(double roll, double pitch, double yaw) {
  return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX());
}

Eigen::Vector3d ToRollPitchYaw(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d r = q.toRotationMatrix();
  const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  const double roll = std::atan2(r(2, 1), r(2, 2));
  const double yaw = std::atan2(r(1, 0), r(0, 0));
  return {roll, pitch, yaw};
}

double RotationAngle(const Eigen::Quaterniond& q) {
  const double w = std::min(1.0, std::abs(q.normalized().w()));
  return 2.0 * std::acos(w);
}

// The index of the estimate pose nearest in time to t, or -1 beyond
// max_difference.
int64_t Nearest(const Trajectory& trajectory, Time t, Duration max_difference) {
  auto it = std::lower_bound(
      trajectory.begin(),
      trajectory.end(),
      t,
      [](const StampedPose& p, Time value) { return p.t < value; });
  int64_t best = -1;
  int64_t best_ns = max_difference.ns();
  for (auto candidate : {it, it == trajectory.begin() ? it : it - 1}) {
    if (candidate == trajectory.end()) continue;
    const int64_t d = std::llabs((candidate->t - t).ns());
    if (d <= best_ns) {
      best_ns = d;
      best = candidate - trajectory.begin();
    }
  }
  return best;
}

// The distance travelled from the first pose to each pose.
std::vector<double> CumulativePath(const Trajectory& trajectory) {
  std::vector<double> path(trajectory.size(), 0.0);
  for (size_t i = 1; i < trajectory.size(); ++i) {
    path[i] = path[i - 1] + (trajectory[i].frame_T_body.translation() -
                             trajectory[i - 1].frame_T_body.translation())
                                .norm();
  }
  return path;
}

}  // namespace

StatusOr<std::vector<Relation>> ParseRelations(std::string_view text,
                                               std::string_view name) {
  static constexpr const char* kFields[8] = {
      "t1", "t2", "x", "y", "z", "roll", "pitch", "yaw"};
  std::vector<Relation> relations;
  const auto parse_line =
      [&](const std::string& context,
          const std::vector<std::string_view>& fields) -> Status {
    RFS_RETURN_IF_ERROR(internal::CheckFieldCount(
        fields.size(), 8, "t1 t2 x y z roll pitch yaw", context));
    Relation r;
    for (int k = 0; k < 2; ++k) {
      StatusOr<Time> t = ParseSeconds(fields[k]);
      if (!t.ok()) {
        return InvalidArgumentError(t.status().message(),
                                    context + ": " + kFields[k]);
      }
      (k == 0 ? r.t1 : r.t2) = *t;
    }
    RFS_ASSIGN_OR_RETURN(
        const std::vector<double> v,
        internal::ParseFiniteFields(std::span(fields).subspan(2),
                                    std::span(kFields).subspan(2),
                                    context));
    r.first_T_second = Rigid3d(Eigen::Vector3d(v[0], v[1], v[2]),
                               FromRollPitchYaw(v[3], v[4], v[5]));
    relations.push_back(r);
    return Status::Ok();
  };
  RFS_RETURN_IF_ERROR(
      internal::ForEachFieldLine(text, name, /*commas=*/false, parse_line));
  return relations;
}

std::string FormatRelations(const std::vector<Relation>& relations) {
  std::string out;
  char buffer[256];
  for (const Relation& r : relations) {
    const Eigen::Vector3d& t = r.first_T_second.translation();
    const Eigen::Vector3d rpy = ToRollPitchYaw(r.first_T_second.rotation());
    std::snprintf(buffer,
                  sizeof(buffer),
                  " %.17g %.17g %.17g %.17g %.17g %.17g\n",
                  t.x(),
                  t.y(),
                  t.z(),
                  rpy.x(),
                  rpy.y(),
                  rpy.z());
    out += FormatSeconds(r.t1);
    out += ' ';
    out += FormatSeconds(r.t2);
    out += buffer;
  }
  return out;
}

StatusOr<std::vector<Relation>> GenerateRelations(
    const Trajectory& reference, const RelationGeneratorOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  for (size_t i = 1; i < reference.size(); ++i) {
    if (!(reference[i].t > reference[i - 1].t)) {
      return InvalidArgumentError("reference pose " + std::to_string(i) +
                                  " is not after the one before");
    }
  }
  const double r2 = options.max_distance_m * options.max_distance_m;
  const std::vector<double> path = CumulativePath(reference);
  std::vector<Relation> relations;
  for (size_t i = 0; i < reference.size(); ++i) {
    int added = 0;
    const Rigid3d inverse = reference[i].frame_T_body.inverse();
    for (size_t j = i + 1; j < reference.size(); ++j) {
      if ((reference[j].t - reference[i].t).ns() <
          options.min_separation.ns()) {
        continue;
      }
      const Eigen::Vector3d d = reference[j].frame_T_body.translation() -
                                reference[i].frame_T_body.translation();
      if (d.squaredNorm() > r2) continue;
      relations.push_back({reference[i].t,
                           reference[j].t,
                           inverse * reference[j].frame_T_body,
                           path[j] - path[i]});
      if (options.max_relations_per_pose > 0 &&
          ++added >= options.max_relations_per_pose) {
        break;
      }
    }
  }
  return relations;
}

std::string RelationErrorResult::Summary() const {
  char buffer[512];
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  std::snprintf(buffer,
                sizeof(buffer),
                "relations: %lld used (%lld skipped): translation mean %.4f m "
                "(std %.4f, rmse %.4f, median %.4f, max %.4f), rotation mean "
                "%.3f deg (std %.3f, max %.3f)",
                static_cast<long long>(used),
                static_cast<long long>(skipped),
                translation_m.mean,
                translation_m.std,
                translation_m.rmse,
                translation_m.median,
                translation_m.max,
                rotation_rad.mean * kDeg,
                rotation_rad.std * kDeg,
                rotation_rad.max * kDeg);
  std::string out = buffer;
  std::snprintf(buffer,
                sizeof(buffer),
                "; %lld loop revisits: translation mean %.4f m (std %.4f, max "
                "%.4f), rotation mean %.3f deg (max %.3f)",
                static_cast<long long>(revisits),
                revisit_translation_m.mean,
                revisit_translation_m.std,
                revisit_translation_m.max,
                revisit_rotation_rad.mean * kDeg,
                revisit_rotation_rad.max * kDeg);
  return out + buffer;
}

StatusOr<RelationErrorResult> ComputeRelationErrors(
    const Trajectory& estimate,
    const std::vector<Relation>& relations,
    const RelationErrorOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  for (size_t i = 1; i < estimate.size(); ++i) {
    if (!(estimate[i].t > estimate[i - 1].t)) {
      return InvalidArgumentError("estimate pose " + std::to_string(i) +
                                  " is not after the one before");
    }
  }
  RelationErrorResult result;
  const std::vector<double> estimate_path = CumulativePath(estimate);
  std::vector<double> translation, rotation, revisit_t, revisit_r;
  double sq_t = 0, sq_r = 0;
  for (const Relation& r : relations) {
    const int64_t a = Nearest(estimate, r.t1, options.max_time_difference);
    const int64_t b = Nearest(estimate, r.t2, options.max_time_difference);
    if (a < 0 || b < 0) {
      ++result.skipped;
      continue;
    }
    const Rigid3d est =
        estimate[static_cast<size_t>(a)].frame_T_body.inverse() *
        estimate[static_cast<size_t>(b)].frame_T_body;
    const Rigid3d error = r.first_T_second.inverse() * est;
    const double et = error.translation().norm();
    const double er = RotationAngle(error.rotation());
    translation.push_back(et);
    rotation.push_back(er);
    const double path_m = r.reference_path_m >= 0
                              ? r.reference_path_m
                              : std::abs(estimate_path[static_cast<size_t>(b)] -
                                         estimate_path[static_cast<size_t>(a)]);
    if (path_m >= options.revisit_min_path_m) {
      revisit_t.push_back(et);
      revisit_r.push_back(er);
    }
    sq_t += et * et;
    sq_r += er * er;
  }
  result.used = static_cast<int64_t>(translation.size());
  if (result.used == 0) {
    return InvalidArgumentError(
        "no relation could be evaluated: " + std::to_string(relations.size()) +
        " relations, none with estimate poses within the time tolerance");
  }
  result.mean_squared_translation_m2 = sq_t / result.used;
  result.mean_squared_rotation_rad2 = sq_r / result.used;
  result.translation_m = ComputeErrorStats(std::move(translation));
  result.rotation_rad = ComputeErrorStats(std::move(rotation));
  result.revisits = static_cast<int64_t>(revisit_t.size());
  if (result.revisits > 0) {
    result.revisit_translation_m = ComputeErrorStats(std::move(revisit_t));
    result.revisit_rotation_rad = ComputeErrorStats(std::move(revisit_r));
  }
  return result;
}

}  // namespace rfs::slam
