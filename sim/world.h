#ifndef RFS_SIM_WORLD_H_
#define RFS_SIM_WORLD_H_

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/ids.h"
#include "core/qr_landmark.h"
#include "core/rigid.h"
#include "core/status.h"

namespace rfs::sim {

// What a wall's front face shows the camera. Feature-rich stretches (doors,
// notice boards, pictures, signs) give visual odometry corners to track;
// feature-poor ones (plain paint) starve it, as the paper's RGB-D odometry
// found near blank walls.
enum class WallLook { kFeatureRich, kFeaturePoor };

// A wall: the vertical rectangle over the segment a -> b from the floor to the
// ceiling, of zero thickness. Its front face is on the left of a -> b (the side
// the corridors see); the back face shows a plain room interior.
struct Wall {
  Eigen::Vector2d a_m = Eigen::Vector2d::Zero();  // Building frame.
  Eigen::Vector2d b_m = Eigen::Vector2d::Zero();
  WallLook look = WallLook::kFeatureRich;
  // Radio loss of one crossing, dB (drywall 3-4, brick or concrete 6-12).
  double attenuation_db = 3.5;
  // A building's outer wall (campus worlds): its loss depends on the
  // frequency (CampusRadioModel) and attenuation_db is its 2.4 GHz value.
  bool exterior = false;
};

// A QR landmark poster on a wall face. Its text is FormatQrLandmark(landmark):
// the centre of the code on the wall and the face's outward normal.
struct Poster {
  QrLandmark landmark;
  // Side of the printed QR symbol without its quiet zone (landmarks.json
  // size_m). Raising it makes the code legible from farther away and at
  // steeper angles.
  double code_side_m = 0.4;
  double center_height_m = 1.1;  // Above the floor.
  // The text printed on the code when it is not FormatQrLandmark(landmark):
  // a code posted at the wrong place (its text names another position) or a
  // code of another use. Empty: the landmark's own text.
  std::string printed_text;
  std::string Text() const;
  // Filled by CompleteWorld: the wall the poster hangs on, the distance of its
  // centre from the wall's `a` end, and whether it is on the front face.
  int wall_index = -1;
  double along_m = 0;
  bool on_front = true;
};

// A WiFi access point (one BSSID).
struct AccessPoint {
  Bssid bssid;
  std::string ssid;
  int freq_mhz = 2437;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // z above the floor.
  double tx_power_dbm = 17.0;  // Radiated power (EIRP).
};

// A corridor's centreline (for coverage statistics and the plan).
struct Corridor {
  std::string name;
  Eigen::Vector2d a_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d b_m = Eigen::Vector2d::Zero();
  double width_m = 2.4;
  double length_m() const { return (b_m - a_m).norm(); }
};

// An axis-aligned region of the floor, such as an open space.
struct Region {
  std::string name;
  Eigen::Vector2d min_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d max_m = Eigen::Vector2d::Zero();
  bool Contains(const Eigen::Vector2d& p) const {
    return p.x() >= min_m.x() && p.y() >= min_m.y() && p.x() <= max_m.x() &&
           p.y() <= max_m.y();
  }
};

// A floor plan extruded to walls with a floor and a ceiling, the landmark
// posters on its walls and the access points of its radio environment. All
// coordinates in the `building` frame (metres, theta counter-clockwise from
// +x). Build one with MakeWorld, or fill the fields and pass it through
// CompleteWorld.
struct World {
  std::string name;
  double wall_height_m = 2.5;
  std::vector<Wall> walls;
  std::vector<Poster> posters;
  std::vector<AccessPoint> access_points;
  std::vector<Corridor> corridors;
  // Corridors that form the loop the robot is expected to drive around.
  std::vector<std::string> loop_corridors;
  std::vector<Region> open_spaces;
  Rigid2d building_T_start;  // The robot's pose when the survey starts.
  // Waypoints of the scripted robot route (NavigationMode::kScripted).
  std::vector<Eigen::Vector2d> robot_route_m;
  // Waypoints of the next-day walk: a person with a laptop, another route.
  std::vector<Eigen::Vector2d> walk_route_m;
  // Fixes the procedural wall textures: the building looks the same whatever
  // the run seed.
  uint64_t texture_seed = 1;

  // Filled by CompleteWorld: the bounding box of the walls.
  Eigen::Vector2d min_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d max_m = Eigen::Vector2d::Zero();
};

// The names MakeWorld knows: "office" (modelled on the paper's floor: a 56 m
// main corridor, side corridors, doors, an open space wider than the depth
// range and one loop), "loop" (a small ring corridor) and "corridor" (one
// straight 30 m corridor), the last two for tests.
std::vector<std::string> WorldNames();

// A built-in world, completed. NotFound naming the choices for another name.
StatusOr<World> MakeWorld(std::string_view name);

// Checks a world and fills its derived fields: every wall has length, every
// poster lies on a wall face (within 1 cm, normal within 1 deg) with its sheet
// inside the wall, every access point and route waypoint is finite, BSSIDs are
// unique, the start is clear of walls and route legs do not cross walls.
// InvalidArgument naming the element ("posters[3]", "walls[12]") otherwise.
StatusOr<World> CompleteWorld(World world);

// The nearest wall hit by the ray origin + s * direction, s > 0.
struct RayHit {
  int wall_index = -1;
  double s = 0;        // Ray parameter: distance in units of |direction|.
  double along_m = 0;  // Hit point's distance from the wall's `a` end.
  bool front = true;   // The ray came from the front side.
};
// `direction` need not be unit length. nullopt when no wall is hit before
// s_max.
std::optional<RayHit> CastRay(const World& world,
                              const Eigen::Vector2d& origin_m,
                              const Eigen::Vector2d& direction,
                              double s_max);

// Distance from a point to the nearest wall, metres.
double ClearanceM(const World& world, const Eigen::Vector2d& point_m);

// The walls the straight segment a -> b crosses (indices), for radio
// attenuation and route checks.
std::vector<int> WallsCrossed(const World& world,
                              const Eigen::Vector2d& a_m,
                              const Eigen::Vector2d& b_m);

// The world's corridor named `name`, or nullptr.
const Corridor* FindCorridor(const World& world, std::string_view name);

}  // namespace rfs::sim

#endif  // RFS_SIM_WORLD_H_
