#ifndef RFS_SIM_CAMPUS_H_
#define RFS_SIM_CAMPUS_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/records.h"
#include "core/status.h"
#include "core/time.h"
#include "ingest/manifest.h"
#include "sim/radio.h"
#include "sim/world.h"

namespace rfs::sim {

// A vertical shaft through a building's floors (a stairwell, an atrium):
// a signal passes from one floor to another through it with
// per_floor_loss_db a floor instead of a slab's loss (CampusRadioModel).
struct Opening {
  std::string name;
  Region footprint;
  double per_floor_loss_db = 0;
};

// A building of a campus: its footprint, floors 0 .. floors - 1 each with a
// floor plan (a World in the campus frame: walls, posters, corridors, the
// robot's start and route on that floor), and its shafts.
struct CampusBuilding {
  std::string name;  // As its surveys' manifests name it ("A").
  Eigen::Vector2d min_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d max_m = Eigen::Vector2d::Zero();
  int floors = 1;
  std::vector<Opening> openings;
  std::vector<World> floor_plans;  // One per floor, completed.
};

// An access point of a campus: where it stands (z above its floor).
struct CampusAccessPoint {
  AccessPoint ap;
  int building = -1;  // Index into Campus::buildings; -1 outdoors.
  int floor = 0;      // Outdoors: the level it stands on (0).
};

// Several buildings of several floors on one frame (the campus frame, the
// `building` frame of every survey on it; metres, theta counter-clockwise
// from +x). Floor f of every building lies at height f * floor_height_m
// above the campus ground.
struct Campus {
  std::string name;
  double floor_height_m = 3.5;
  std::vector<CampusBuilding> buildings;
  std::vector<CampusAccessPoint> access_points;
  // The next-day walk: waypoints with z the height of the floor walked
  // (stairs are legs that change it), through every building and floor and
  // outdoors between them.
  std::vector<Eigen::Vector3d> walk_route_m;
  // Filled by MakeCampus: the bounding box of every building.
  Eigen::Vector2d min_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d max_m = Eigen::Vector2d::Zero();
};

// The names MakeCampus knows: "campus" (three buildings, docs/simulator.md:
// A and B, 60 m x 20 m bars of 4 and 3 floors with a corridor and two
// stairwells each, and C, 40 m x 40 m of 4 floors around a 16 m atrium).
std::vector<std::string> CampusNames();
bool IsCampus(std::string_view name);

// A built-in campus, its floor plans completed and its walk checked (legs
// on one floor cross no wall of it). NotFound naming the choices for
// another name.
StatusOr<Campus> MakeCampus(std::string_view name);

// Index of the building named `name`, or -1.
int FindCampusBuilding(const Campus& campus, std::string_view name);

// The campus as a survey manifest describes it (ingest::CampusLevels).
ingest::CampusLevels LevelsOf(const Campus& campus);

// Every building's floor `floor` (where it has one) as one world, with the
// access points of that floor and the walk's legs on it (for plots).
World LevelPlan(const Campus& campus, int floor);

// The radio of a campus: the office's model (RadioOptions, sim/radio.h) with
// the losses of floors, outer walls and shafts between floors.
struct CampusRadioOptions {
  // Path loss, shadowing, noise and sensitivity as on the office floor; the
  // shadowing field is drawn per AP and per floor of the receiver (1 m
  // cells by default: a campus is larger).
  RadioOptions radio;
  // Floors, by the COST 231 multi-wall model (COST Action 231 final report,
  // "Digital mobile radio towards future generation systems", 1999,
  // section 4.7; as 3GPP TR 25.952 section 5.1.1 uses it): n floors between
  // the AP and the receiver cost floor_loss_db * n^((n + 2) / (n + 1) -
  // floor_loss_b). Raising the loss separates floors more.
  double floor_loss_db = 18.3;
  double floor_loss_b = 0.46;
  // Outer walls, by the 3GPP TR 38.901 low-loss building penetration model
  // (section 7.4.3, Tables 7.4.3-1 and -2): 5 - 10 log10(g 10^(-L_glass /
  // 10) + (1 - g) 10^(-L_concrete / 10)) dB with L_glass = 2 + 0.2 f and
  // L_concrete = 5 + 4 f (f in GHz) and a glass share g of 0.3: 12.1 dB at
  // 2.4 GHz, 13.2 dB at 5.2 GHz. Raising the share lowers the loss.
  double exterior_glass_share = 0.3;

  Status Validate() const;
};

// The loss of one outer wall at a frequency, dB (CampusRadioOptions).
double ExteriorWallLossDb(int freq_mhz, double glass_share);

// The radio environment of a campus. For AP k and a receiver at x (campus
// frame, z above the campus ground), the direct path loses
//   PL0(f_k) + 10 n log10(d) + min(interior walls, max_wall_loss_db)
//   + outer walls + floors (COST 231) + shafts crossed (per floor)
// where walls are those of each floor the 3D segment passes through (the
// stretch of it at that floor's height, projected on its plan), floors are
// the slabs it crosses inside a building outside its shafts; and, between
// floors of one building, a path through each of its shafts (to the shaft's
// nearest point on the AP's floor, along it, and out to the receiver on its
// floor, with the walls of both floors' legs and per_floor_loss_db a
// floor) adds its power. Plus the shadowing field of the AP at the
// receiver's floor. Immutable and thread-safe after Create.
class CampusRadioModel {
 public:
  // `access_points` may differ from the campus's (an AP switched off).
  // InvalidArgument naming the option when options are bad.
  static StatusOr<CampusRadioModel> Create(
      const Campus& campus,
      std::vector<CampusAccessPoint> access_points,
      const CampusRadioOptions& options,
      uint64_t environment_seed);

  const std::vector<AccessPoint>& access_points() const { return aps_; }

  // The expected received power, dBm (-200 when the AP cannot be heard
  // there: below sensitivity by more than any shadowing can make up).
  double MeanRssiDbm(size_t ap, const Eigen::Vector3d& receiver_m) const;

  // One scan (ScanFromMeans): by the survey's scanner or by `phone`.
  WifiScan Scan(Time t,
                const Eigen::Vector3d& receiver_m,
                uint64_t noise_seed,
                const PhoneModel* phone = nullptr) const;

 private:
  CampusRadioModel() = default;
  // Summed losses of the walls of `level` the segment a -> b crosses:
  // interior and exterior apart.
  void WallLosses(int level,
                  const Eigen::Vector2d& a,
                  const Eigen::Vector2d& b,
                  int freq_mhz,
                  double& interior_db,
                  double& exterior_db) const;
  double Shadowing(size_t ap, int level, const Eigen::Vector2d& p) const;
  int LevelOf(double z_m) const;

  CampusRadioOptions options_;
  double floor_height_m_ = 3.5;
  std::vector<CampusBuilding> buildings_;  // Footprints and shafts.
  std::vector<std::vector<Wall>> level_walls_;
  std::vector<AccessPoint> aps_;  // Positions with absolute z.
  std::vector<int> ap_building_;
  int levels_ = 1;
  std::vector<internal::ShadowingField> fields_;  // [ap * levels_ + level].
};

}  // namespace rfs::sim

#endif  // RFS_SIM_CAMPUS_H_
