#ifndef RFS_SLAM_RELATIONS_H_
#define RFS_SLAM_RELATIONS_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/options.h"
#include "core/rigid.h"
#include "core/status.h"
#include "core/time.h"
#include "slam/evaluation.h"

namespace rfs::slam {

// Relative-error evaluation after Kümmerle et al., "On measuring the accuracy
// of SLAM algorithms" (Autonomous Robots 27(4), 2009): the error of a SLAM
// trajectory is measured on relations, relative motions between pairs of
// poses that a reference knows well, rather than on global poses, so that an
// early error is not counted again at every later pose:
//   e_ij = (P_i^-1 P_j) (ominus) delta*_ij,
// P the estimate at the relation's two times, delta*_ij the reference
// relative motion; its translation norm and rotation angle are the
// translational and rotational errors. Kümmerle et al. report their mean and
// std (and those of the squares).

// One relation: the reference's relative motion from the pose at t1 to the
// pose at t2, in the frame of the pose at t1 (a Kümmerle ".relations" line
// "t1 t2 x y z roll pitch yaw", angles in radians).
struct Relation {
  Time t1;
  Time t2;
  Rigid3d first_T_second;
  // How far the reference travelled from t1 to t2 (metres, the sum of its
  // steps), when the relation was generated from a reference; -1 when not
  // known (a relations file). ComputeRelationErrors uses it to tell loop
  // revisits from neighbours in time.
  double reference_path_m = -1;
};

// Parses a relations file: one relation per line, eight blank-separated
// numbers (times in seconds, parsed exactly; x y z in metres; roll pitch yaw
// in radians, as Kümmerle's files: R = Rz(yaw) Ry(pitch) Rx(roll)); '#'
// lines and blank lines are skipped. Errors: InvalidArgument with
// "<name>:<line>: <field>" for a short line or a field that is not a finite
// number.
StatusOr<std::vector<Relation>> ParseRelations(
    std::string_view text, std::string_view name = "relations");
// The same format, times with nine decimals, numbers with 17 digits.
std::string FormatRelations(const std::vector<Relation>& relations);

// Generates relations from a reference trajectory: every pair of poses i < j
// whose positions lie within max_distance_m of each other (Kümmerle et al.'s
// relations link scans that overlap, which is what nearby poses do: poses
// close in time and the places the robot comes back to), skipping pairs less
// than min_separation apart in time (with 0, consecutive poses count).
struct RelationGeneratorOptions {
  double max_distance_m = 1.0;
  Duration min_separation;
  // Caps the pairs per pose (the nearest in time first), against the
  // quadratic growth of a robot standing still; 0: no cap.
  int max_relations_per_pose = 0;

  // The options' one description, min_separation in seconds
  // (relations_options.cc).
  static const OptionSchema<RelationGeneratorOptions>& Schema();
  // InvalidArgument naming the field
  // ("RelationGeneratorOptions.max_distance_m").
  Status Validate() const;
};
// Errors: InvalidArgument for bad options or a trajectory out of time order.
StatusOr<std::vector<Relation>> GenerateRelations(
    const Trajectory& reference, const RelationGeneratorOptions& options = {});

struct RelationErrorOptions {
  // An estimate pose is taken for a relation time only within this much of
  // it (the nearest in time); relations with an end further from every
  // estimate pose are skipped and counted.
  Duration max_time_difference = Duration::FromMilliseconds(20);
  // A relation is a loop revisit when the robot travelled at least this far
  // between its two poses (the reference's path when the relation has one,
  // otherwise the estimate's): the two scans overlap only because the robot
  // came back, so their error is what closing the loop left. Such pairs are
  // also reported apart. Raising it keeps only the longer loops.
  double revisit_min_path_m = 10.0;

  // The options' one description, max_time_difference in seconds
  // (relations_options.cc).
  static const OptionSchema<RelationErrorOptions>& Schema();
  // InvalidArgument naming the field
  // ("RelationErrorOptions.revisit_min_path_m").
  Status Validate() const;
};

struct RelationErrorResult {
  ErrorStats translation_m;
  ErrorStats rotation_rad;
  // Means of the squared errors (Kümmerle et al.'s second columns).
  double mean_squared_translation_m2 = 0;
  double mean_squared_rotation_rad2 = 0;
  int64_t used = 0;
  int64_t skipped = 0;  // No estimate pose near one of the times.
  // The same over the loop revisits alone (RelationErrorOptions::
  // revisit_min_path_m); count 0 when the trajectory has none.
  ErrorStats revisit_translation_m;
  ErrorStats revisit_rotation_rad;
  int64_t revisits = 0;

  // "relations: 1234 used (0 skipped): translation mean 0.031 m (std 0.026,
  // rmse ..., max ...), rotation mean 0.45 deg (std ...); 56 loop revisits:
  // translation mean ...".
  std::string Summary() const;
};

// Errors: InvalidArgument for bad options, an estimate out of time order, or
// when no relation could be evaluated.
StatusOr<RelationErrorResult> ComputeRelationErrors(
    const Trajectory& estimate,
    const std::vector<Relation>& relations,
    const RelationErrorOptions& options = {});

}  // namespace rfs::slam

#endif  // RFS_SLAM_RELATIONS_H_
