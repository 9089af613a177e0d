#include "sim/world.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "core/angle.h"

namespace rfs::sim {

std::string Poster::Text() const {
  return printed_text.empty() ? FormatQrLandmark(landmark) : printed_text;
}
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

double Cross(const Vector2d& a, const Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Builds walls whose front face looks at a given point, so that the layouts
// below read as "this wall, seen from there".
class Builder {
 public:
  explicit Builder(World& world) : world_(world) {}

  void Wall(double x0,
            double y0,
            double x1,
            double y1,
            double facing_x,
            double facing_y,
            WallLook look = WallLook::kFeatureRich,
            double attenuation_db = 3.5) {
    Vector2d a(x0, y0), b(x1, y1);
    // The front face is on the left of a -> b; swap so it faces the point.
    if (Cross(b - a, Vector2d(facing_x, facing_y) - a) < 0) std::swap(a, b);
    world_.walls.push_back({a, b, look, attenuation_db});
  }

  void Poster(int id, double x, double y, double theta_deg) {
    rfs::sim::Poster p;
    p.landmark.id = LandmarkId(id);
    p.landmark.x_m = x;
    p.landmark.y_m = y;
    p.landmark.theta_rad = NormalizeAngle(DegToRad(theta_deg));
    p.code_side_m = 0.4;
    p.center_height_m = 1.2;
    world_.posters.push_back(p);
  }

  void Ap(uint64_t bssid,
          const std::string& ssid,
          int freq_mhz,
          double x,
          double y,
          double z,
          double tx_power_dbm) {
    world_.access_points.push_back(
        {Bssid(bssid), ssid, freq_mhz, Vector3d(x, y, z), tx_power_dbm});
  }

  void Corridor(const std::string& name,
                double x0,
                double y0,
                double x1,
                double y1,
                double width_m = 2.4) {
    world_.corridors.push_back(
        {name, Vector2d(x0, y0), Vector2d(x1, y1), width_m});
  }

 private:
  World& world_;
};

constexpr WallLook kRich = WallLook::kFeatureRich;
constexpr WallLook kPoor = WallLook::kFeaturePoor;
constexpr double kDrywallDb = 3.5;
constexpr double kConcreteDb = 8.0;

// The office's main corridor M, its two dead-end side corridors and the
// rooms south of it.
void AddOfficeCorridorWalls(Builder& b) {
  // Main corridor M: south wall with doorways into rooms A, B, C and the
  // opening of side corridor S.
  b.Wall(0, 0, 6, 0, 1, 1, kRich, kDrywallDb);
  b.Wall(7, 0, 14, 0, 10, 1, kRich, kDrywallDb);
  b.Wall(16.4, 0, 34, 0, 20, 1, kPoor, kDrywallDb);
  b.Wall(35, 0, 44, 0, 40, 1, kRich, kDrywallDb);
  b.Wall(45, 0, 56, 0, 50, 1, kRich, kDrywallDb);
  // M's north wall with the openings of Nw, W and E.
  b.Wall(0, 2.4, 8, 2.4, 4, 1, kRich, kDrywallDb);
  b.Wall(10.4, 2.4, 26, 2.4, 20, 1, kRich, kDrywallDb);
  b.Wall(28.4, 2.4, 53.6, 2.4, 40, 1, kRich, kDrywallDb);
  // M's west end and the building's east wall (M's and E's east side).
  b.Wall(0, 0, 0, 2.4, 1, 1, kRich, kConcreteDb);
  b.Wall(56, 0, 56, 11.2, 50, 5, kPoor, kConcreteDb);
  // Side corridor Nw (dead end, north of M's west part).
  b.Wall(8, 2.4, 8, 9, 9, 5, kRich, kDrywallDb);
  b.Wall(10.4, 2.4, 10.4, 9, 9, 5, kRich, kDrywallDb);
  b.Wall(8, 9, 10.4, 9, 9, 5, kRich, kConcreteDb);
  // Side corridor S (dead end, south of M).
  b.Wall(14, 0, 14, -9, 15, -4, kRich, kDrywallDb);
  b.Wall(16.4, 0, 16.4, -9, 15, -4, kRich, kDrywallDb);
  b.Wall(14, -9, 16.4, -9, 15, -4, kRich, kConcreteDb);
  // Rooms A, B, C south of M, each with an open doorway.
  for (const double x0 : {4.0, 32.0, 42.0}) {
    const double x1 = x0 + 5;
    const double cx = x0 + 2.5;
    b.Wall(x0, 0, x0, -4, cx, -2, kRich, kDrywallDb);
    b.Wall(x0, -4, x1, -4, cx, -2, kRich, kDrywallDb);
    b.Wall(x1, -4, x1, 0, cx, -2, kRich, kDrywallDb);
  }
}

// The ring's legs W, N and E (M is its south leg) and the hall on N.
void AddOfficeRingWalls(Builder& b) {
  // West leg W of the ring (x 26..28.4) with a doorway into the west block.
  b.Wall(26, 2.4, 26, 11.2, 27, 5, kRich, kDrywallDb);
  b.Wall(28.4, 2.4, 28.4, 5, 27, 4, kRich, kDrywallDb);
  b.Wall(28.4, 6, 28.4, 8.8, 27, 7, kRich, kDrywallDb);
  // North leg N (y 8.8..11.2), interrupted by the hall.
  b.Wall(26, 11.2, 31, 11.2, 28, 10, kRich, kDrywallDb);
  b.Wall(49, 11.2, 56, 11.2, 52, 10, kPoor, kDrywallDb);
  b.Wall(28.4, 8.8, 31, 8.8, 30, 10, kRich, kDrywallDb);
  b.Wall(49, 8.8, 53.6, 8.8, 51, 10, kRich, kDrywallDb);
  // East leg E (x 53.6..56): blank walls on both sides.
  b.Wall(53.6, 2.4, 53.6, 5, 55, 4, kPoor, kDrywallDb);
  b.Wall(53.6, 6, 53.6, 8.8, 55, 7, kPoor, kDrywallDb);
  // The hall (open space), x 31..49, y 3.6..18, with funnel walls that lead
  // into N's western part.
  b.Wall(31, 3.6, 31, 8.8, 40, 6, kRich, kDrywallDb);
  b.Wall(31, 11.2, 31, 18, 40, 14, kRich, kDrywallDb);
  b.Wall(49, 3.6, 49, 8.8, 40, 6, kRich, kDrywallDb);
  b.Wall(49, 11.2, 49, 18, 40, 14, kRich, kDrywallDb);
  b.Wall(31, 3.6, 49, 3.6, 40, 10, kRich, kDrywallDb);
  b.Wall(31, 18, 49, 18, 40, 10, kRich, kConcreteDb);
  b.Wall(31, 8.8, 34, 5.8, 40, 10, kPoor, kDrywallDb);
  b.Wall(31, 11.2, 34, 14.2, 40, 10, kPoor, kDrywallDb);
}

void AddOfficePosters(Builder& b) {
  // On the end walls the robot drives at before each turn of the ring, about
  // every 20 m along the corridors, and at the dead ends.
  b.Poster(1, 0, 1.2, 0);        // M, west end.
  b.Poster(2, 20, 2.4, -90);     // M, north wall.
  b.Poster(3, 56, 1.2, 180);     // M, east end: the ring's first turn.
  b.Poster(4, 54.8, 11.2, -90);  // E, north end: second turn.
  b.Poster(5, 26, 10, 0);        // N, west end: third turn.
  b.Poster(6, 27.2, 0, 90);      // M's south wall below W: fourth turn.
  b.Poster(7, 40, 0, 90);        // M, south wall.
  b.Poster(8, 40, 18, -90);      // Hall, north wall.
  b.Poster(9, 40, 3.6, 90);      // Hall, south wall.
  b.Poster(10, 15.2, -9, 90);    // S, dead end.
  b.Poster(11, 9.2, 9, -90);     // Nw, dead end.
  b.Poster(12, 52, 8.8, 90);     // N, south wall east of the hall.
}

void AddOfficeAccessPoints(Builder& b) {
  // 22 of them: ceiling-mounted corporate ones, a few on desks, and
  // neighbours outside the floor.
  const uint64_t corp = 0x001a1e3c0000ULL;  // Aruba OUI.
  b.Ap(corp | 0x0110, "BL-Corp", 2412, 2.5, 1.2, 2.4, 17);
  b.Ap(corp | 0x0210, "BL-Corp", 2437, 6.5, -2, 2.4, 17);
  b.Ap(corp | 0x0320, "BL-Lab", 2462, 9.2, 6, 2.4, 15);
  b.Ap(corp | 0x0410, "BL-Corp", 2412, 15.2, -6, 2.4, 17);
  b.Ap(corp | 0x0518, "BL-Corp-5G", 5180, 19, 1.2, 2.4, 18);
  b.Ap(0x3c4a92000001ULL, "hp-printer-3f", 2437, 22, 5, 1.0, 10);
  b.Ap(corp | 0x0610, "BL-Corp", 2462, 27.2, 6, 2.4, 17);
  b.Ap(corp | 0x0711, "BL-Guest", 2412, 30, 1.2, 2.4, 16);
  b.Ap(corp | 0x0828, "BL-Lab-5G", 5200, 29.7, 6, 1.0, 14);
  b.Ap(corp | 0x0910, "BL-Corp", 2437, 34.5, -2, 2.4, 17);
  b.Ap(corp | 0x0a10, "BL-Corp", 2462, 36, 10, 2.4, 17);
  b.Ap(corp | 0x0b18, "BL-Corp-5G", 5220, 40, 15, 2.4, 18);
  b.Ap(corp | 0x0c10, "BL-Corp", 2412, 42, 1.2, 2.4, 17);
  b.Ap(0x0024a5000a0eULL, "conf-room-av", 2462, 44.5, -2, 1.0, 12);
  b.Ap(corp | 0x0d11, "BL-Guest", 2437, 46, 6, 2.4, 16);
  b.Ap(corp | 0x0e28, "BL-Lab-5G", 5240, 51.3, 5, 2.4, 14);
  b.Ap(corp | 0x0f10, "BL-Corp", 2412, 54.8, 5, 2.4, 17);
  b.Ap(corp | 0x1011, "BL-Guest", 2462, 52, 10, 2.4, 16);
  b.Ap(corp | 0x1120, "BL-Lab", 2437, 27.5, 10, 2.4, 15);
  b.Ap(0x00146c7e4401ULL, "neighbour-wifi", 2462, -5, 1, 2.4, 18);
  b.Ap(0x001e58a1b2c3ULL, "cafe-free", 2412, 60, 6, 2.4, 18);
  b.Ap(corp | 0x1218, "BL-Corp-5G", 5745, 40, -8, 2.4, 20);
}

// The office floor, modelled on the paper's: a 56 m main corridor M along +x
// (y 0..2.4), two dead-end side corridors (S going south, Nw going north), a
// ring M -> E -> N -> W around a block of rooms on its eastern half, and an
// 18 m x 14.4 m hall on the ring's north leg, wider than the depth camera's
// range. The robot starts in M just west of the ring and drives it
// counter-clockwise.
World MakeOffice() {
  World w;
  w.name = "office";
  w.wall_height_m = 2.5;
  w.texture_seed = 20120514;
  Builder b(w);
  // In this order: a wall's texture is seeded by its index.
  AddOfficeCorridorWalls(b);
  AddOfficeRingWalls(b);
  AddOfficePosters(b);
  AddOfficeAccessPoints(b);
  b.Corridor("M", 0, 1.2, 56, 1.2);
  b.Corridor("W", 27.2, 1.2, 27.2, 10);
  b.Corridor("N", 27.2, 10, 54.8, 10);
  b.Corridor("E", 54.8, 1.2, 54.8, 10);
  b.Corridor("S", 15.2, 0, 15.2, -9);
  b.Corridor("Nw", 9.2, 2.4, 9.2, 9);
  w.loop_corridors = {"W", "N", "E"};
  w.open_spaces.push_back({"hall", Vector2d(31, 3.6), Vector2d(49, 18)});
  w.building_T_start = Rigid2d(25, 1.2, 0);
  w.robot_route_m = {
      {25, 1.2}, {54.8, 1.2}, {54.8, 10}, {27.2, 10}, {27.2, 1.2}, {54.8, 1.2}};
  w.walk_route_m = {{1.5, 1.2},
                    {15.2, 1.2},
                    {15.2, -7.5},
                    {15.2, 1.2},
                    {27.2, 1.2},
                    {27.2, 10},
                    {40, 10},
                    {40, 16},
                    {40, 10},
                    {54.8, 10},
                    {54.8, 1.2},
                    {9.2, 1.2},
                    {9.2, 7.5},
                    {9.2, 1.2},
                    {1.5, 1.2}};
  return w;
}

// A ring corridor 2.4 m wide around a 11.2 m x 5.2 m block: 16 m x 10 m
// outside, about 42 m around its centreline.
World MakeLoop() {
  World w;
  w.name = "loop";
  w.texture_seed = 7;
  Builder b(w);
  b.Wall(0, 0, 16, 0, 8, 1, kRich);
  b.Wall(16, 0, 16, 10, 8, 5, kPoor);
  b.Wall(16, 10, 0, 10, 8, 9, kRich);
  b.Wall(0, 10, 0, 0, 1, 5, kRich);
  b.Wall(2.4, 2.4, 13.6, 2.4, 8, 1, kPoor);
  b.Wall(13.6, 2.4, 13.6, 7.6, 15, 5, kRich);
  b.Wall(13.6, 7.6, 2.4, 7.6, 8, 9, kRich);
  b.Wall(2.4, 7.6, 2.4, 2.4, 1, 5, kPoor);
  b.Poster(1, 16, 1.2, 180);
  b.Poster(2, 14.8, 10, -90);
  b.Poster(3, 0, 8.8, 0);
  b.Poster(4, 1.2, 0, 90);
  const uint64_t base = 0x02aabb000000ULL;
  b.Ap(base | 0x01, "loop-a", 2412, 1.2, 1.2, 2.4, 16);
  b.Ap(base | 0x02, "loop-b", 2437, 14.8, 1.2, 2.4, 16);
  b.Ap(base | 0x03, "loop-c", 2462, 14.8, 8.8, 2.4, 16);
  b.Ap(base | 0x04, "loop-d", 5180, 1.2, 8.8, 2.4, 18);
  b.Ap(base | 0x05, "loop-e", 2412, 8, 5, 2.4, 14);
  b.Ap(base | 0x06, "loop-f", 2437, 8, 1.2, 2.4, 16);
  b.Corridor("S", 0, 1.2, 16, 1.2);
  b.Corridor("E", 14.8, 0, 14.8, 10);
  b.Corridor("N", 0, 8.8, 16, 8.8);
  b.Corridor("W", 1.2, 0, 1.2, 10);
  w.loop_corridors = {"S", "E", "N", "W"};
  w.building_T_start = Rigid2d(4, 1.2, 0);
  w.robot_route_m = {
      {4, 1.2}, {14.8, 1.2}, {14.8, 8.8}, {1.2, 8.8}, {1.2, 1.2}, {14.8, 1.2}};
  w.walk_route_m = {{2, 1.2}, {14.8, 1.2}, {14.8, 8.8}, {1.2, 8.8}, {1.2, 2}};
  return w;
}

// One straight corridor, 30 m x 2.4 m, closed at both ends.
World MakeCorridor() {
  World w;
  w.name = "corridor";
  w.texture_seed = 3;
  Builder b(w);
  b.Wall(0, 0, 30, 0, 15, 1, kRich);
  b.Wall(0, 2.4, 30, 2.4, 15, 1, kPoor);
  b.Wall(0, 0, 0, 2.4, 15, 1, kRich);
  b.Wall(30, 0, 30, 2.4, 15, 1, kRich);
  b.Poster(1, 0, 1.2, 0);
  b.Poster(2, 30, 1.2, 180);
  b.Poster(3, 15, 2.4, -90);
  const uint64_t base = 0x02ccdd000000ULL;
  b.Ap(base | 0x01, "corr-a", 2412, 2, 1.2, 2.4, 16);
  b.Ap(base | 0x02, "corr-b", 2437, 15, 1.2, 2.4, 16);
  b.Ap(base | 0x03, "corr-c", 2462, 28, 1.2, 2.4, 16);
  b.Ap(base | 0x04, "corr-d", 5180, 15, 8, 2.4, 18);
  b.Corridor("C", 0, 1.2, 30, 1.2);
  w.building_T_start = Rigid2d(2, 1.2, 0);
  w.robot_route_m = {{2, 1.2}, {28, 1.2}, {2, 1.2}};
  w.walk_route_m = {{1, 1.2}, {29, 1.2}};
  return w;
}

bool Finite(const Vector2d& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y());
}

std::string Index(std::string_view what, size_t i) {
  return std::string(what) + "[" + std::to_string(i) + "]";
}

// Also fills the bounding box.
Status CheckWalls(World& w) {
  if (w.walls.empty()) return InvalidArgumentError("no walls", "world.walls");
  w.min_m = Vector2d::Constant(std::numeric_limits<double>::infinity());
  w.max_m = -w.min_m;
  for (size_t i = 0; i < w.walls.size(); ++i) {
    const Wall& wall = w.walls[i];
    if (!Finite(wall.a_m) || !Finite(wall.b_m) ||
        (wall.b_m - wall.a_m).norm() < 0.01) {
      return InvalidArgumentError("needs finite ends at least 1 cm apart",
                                  "world." + Index("walls", i));
    }
    if (!(wall.attenuation_db >= 0 && wall.attenuation_db <= 60)) {
      return InvalidArgumentError("attenuation_db must be within [0, 60]",
                                  "world." + Index("walls", i));
    }
    w.min_m = w.min_m.cwiseMin(wall.a_m).cwiseMin(wall.b_m);
    w.max_m = w.max_m.cwiseMax(wall.a_m).cwiseMax(wall.b_m);
  }
  return Status::Ok();
}

// Finds the wall face `p` hangs on (centre within 1 cm, normal within 1 deg)
// and fills its wall_index, along_m and on_front.
Status HangPoster(const World& w, Poster& p, const std::string& where) {
  const Vector2d c(p.landmark.x_m, p.landmark.y_m);
  const Vector2d normal(std::cos(p.landmark.theta_rad),
                        std::sin(p.landmark.theta_rad));
  p.wall_index = -1;
  for (size_t j = 0; j < w.walls.size(); ++j) {
    const Wall& wall = w.walls[j];
    const Vector2d e = wall.b_m - wall.a_m;
    const double len = e.norm();
    const Vector2d dir = e / len;
    const Vector2d front_normal(-dir.y(), dir.x());
    const double along = (c - wall.a_m).dot(dir);
    const double off = (c - wall.a_m).dot(front_normal);
    if (std::abs(off) > 0.01 || along < 0 || along > len) continue;
    const double cos_n = normal.dot(front_normal);
    if (std::abs(cos_n) < std::cos(DegToRad(1.0))) continue;
    const double half_sheet = 0.75 * p.code_side_m;
    if (along - half_sheet < 0 || along + half_sheet > len) {
      return InvalidArgumentError(
          "the poster sheet sticks out of wall " + std::to_string(j), where);
    }
    p.wall_index = static_cast<int>(j);
    p.along_m = along;
    p.on_front = cos_n > 0;
    return Status::Ok();
  }
  return InvalidArgumentError(
      "not on a wall face (centre within 1 cm, normal within 1 deg)", where);
}

Status PlacePosters(World& w) {
  std::set<int> ids;
  for (size_t i = 0; i < w.posters.size(); ++i) {
    Poster& p = w.posters[i];
    const std::string where = "world." + Index("posters", i);
    const Vector2d c(p.landmark.x_m, p.landmark.y_m);
    if (!Finite(c) || !std::isfinite(p.landmark.theta_rad))
      return InvalidArgumentError("pose is not finite", where);
    if (!(p.code_side_m >= 0.05 && p.code_side_m <= 2.0))
      return InvalidArgumentError("code_side_m must be within [0.05, 2]",
                                  where);
    if (!ids.insert(p.landmark.id.value()).second)
      return InvalidArgumentError("duplicate landmark id", where);
    // Validate the text round trip so that the poster prints what it means.
    RFS_RETURN_IF_ERROR(ParseQrLandmark(FormatQrLandmark(p.landmark))
                            .status()
                            .WithContext(where));
    RFS_RETURN_IF_ERROR(HangPoster(w, p, where));
    const double half_h = 0.85 * p.code_side_m;
    if (p.center_height_m - half_h < 0 ||
        p.center_height_m + half_h > w.wall_height_m) {
      return InvalidArgumentError("center_height_m puts the sheet off the wall",
                                  where);
    }
  }
  return Status::Ok();
}

Status CheckAccessPoints(const World& w) {
  std::set<Bssid> bssids;
  for (size_t i = 0; i < w.access_points.size(); ++i) {
    const AccessPoint& ap = w.access_points[i];
    const std::string where = "world." + Index("access_points", i);
    if (!ap.position_m.allFinite() || !std::isfinite(ap.tx_power_dbm) ||
        ap.tx_power_dbm < -10 || ap.tx_power_dbm > 36) {
      return InvalidArgumentError(
          "position must be finite and tx_power_dbm within [-10, 36]", where);
    }
    if (ap.freq_mhz < 2400 || ap.freq_mhz > 7125)
      return InvalidArgumentError("freq_mhz is not a WiFi channel", where);
    if (!bssids.insert(ap.bssid).second)
      return InvalidArgumentError("duplicate BSSID " + ap.bssid.ToString(),
                                  where);
  }
  return Status::Ok();
}

Status CheckRoute(const World& w,
                  const std::vector<Vector2d>& route,
                  const std::string& name) {
  for (size_t i = 0; i < route.size(); ++i) {
    if (!Finite(route[i]) || ClearanceM(w, route[i]) < 0.4) {
      return InvalidArgumentError(
          "waypoint is not finite or within 0.4 m of a wall",
          "world." + Index(name, i));
    }
    if (i > 0 && (route[i] - route[i - 1]).norm() < 0.1) {
      return InvalidArgumentError("less than 0.1 m from the previous waypoint",
                                  "world." + Index(name, i));
    }
    if (i > 0 && !WallsCrossed(w, route[i - 1], route[i]).empty()) {
      return InvalidArgumentError(
          "leg from the previous waypoint crosses a wall",
          "world." + Index(name, i));
    }
  }
  return Status::Ok();
}

}  // namespace

std::vector<std::string> WorldNames() { return {"office", "loop", "corridor"}; }

StatusOr<World> MakeWorld(std::string_view name) {
  if (name == "office") return CompleteWorld(MakeOffice());
  if (name == "loop") return CompleteWorld(MakeLoop());
  if (name == "corridor") return CompleteWorld(MakeCorridor());
  return NotFoundError("no world named '" + std::string(name) +
                           "' (known: office, loop, corridor)",
                       "world");
}

StatusOr<World> CompleteWorld(World w) {
  if (!(w.wall_height_m > 0.5 && w.wall_height_m < 20)) {
    return InvalidArgumentError("must be within (0.5, 20) m",
                                "world.wall_height_m");
  }
  RFS_RETURN_IF_ERROR(CheckWalls(w));
  RFS_RETURN_IF_ERROR(PlacePosters(w));
  RFS_RETURN_IF_ERROR(CheckAccessPoints(w));
  const Vector2d start = w.building_T_start.translation();
  if (!Finite(start) || ClearanceM(w, start) < 0.5)
    return InvalidArgumentError("must be at least 0.5 m from every wall",
                                "world.building_T_start");
  RFS_RETURN_IF_ERROR(CheckRoute(w, w.robot_route_m, "robot_route_m"));
  RFS_RETURN_IF_ERROR(CheckRoute(w, w.walk_route_m, "walk_route_m"));
  for (const std::string& name : w.loop_corridors) {
    if (FindCorridor(w, name) == nullptr)
      return InvalidArgumentError("names no corridor: " + name,
                                  "world.loop_corridors");
  }
  return w;
}

std::optional<RayHit> CastRay(const World& world,
                              const Vector2d& origin_m,
                              const Vector2d& direction,
                              double s_max) {
  std::optional<RayHit> best;
  double best_s = s_max;
  for (size_t i = 0; i < world.walls.size(); ++i) {
    const Wall& wall = world.walls[i];
    const Vector2d e = wall.b_m - wall.a_m;
    const double denom = Cross(direction, e);
    if (std::abs(denom) < 1e-12) continue;
    const Vector2d ao = wall.a_m - origin_m;
    const double s = Cross(ao, e) / denom;
    if (s <= 1e-9 || s >= best_s) continue;
    const double t = Cross(ao, direction) / denom;
    if (t < -1e-9 || t > 1 + 1e-9) continue;
    best_s = s;
    best = RayHit{static_cast<int>(i),
                  s,
                  std::clamp(t, 0.0, 1.0) * e.norm(),
                  Cross(e, origin_m - wall.a_m) > 0};
  }
  return best;
}

double ClearanceM(const World& world, const Vector2d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const Wall& wall : world.walls) {
    const Vector2d e = wall.b_m - wall.a_m;
    const double t =
        std::clamp((p - wall.a_m).dot(e) / e.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (wall.a_m + t * e - p).norm());
  }
  return best;
}

std::vector<int> WallsCrossed(const World& world,
                              const Vector2d& a_m,
                              const Vector2d& b_m) {
  std::vector<int> crossed;
  const Vector2d d = b_m - a_m;
  for (size_t i = 0; i < world.walls.size(); ++i) {
    const Wall& wall = world.walls[i];
    const Vector2d e = wall.b_m - wall.a_m;
    const double denom = Cross(d, e);
    if (std::abs(denom) < 1e-12) continue;
    const Vector2d ao = wall.a_m - a_m;
    const double s = Cross(ao, e) / denom;
    const double t = Cross(ao, d) / denom;
    if (s >= 0 && s <= 1 && t >= 0 && t <= 1)
      crossed.push_back(static_cast<int>(i));
  }
  return crossed;
}

const Corridor* FindCorridor(const World& world, std::string_view name) {
  for (const Corridor& c : world.corridors) {
    if (c.name == name) return &c;
  }
  return nullptr;
}

}  // namespace rfs::sim
