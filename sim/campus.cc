#include "sim/campus.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/angle.h"
#include "sim/internal/random.h"
#include "sim/internal/segments.h"

namespace rfs::sim {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

// COST 231 multi-wall model's wall classes (see CampusRadioOptions):
// light (plasterboard partitions, doors) and heavy (concrete) walls.
constexpr double kLightWallDb = 3.4;
constexpr double kHeavyWallDb = 6.9;
// A glass balustrade along an atrium's edge (a model choice: a thin pane).
constexpr double kBalustradeDb = 1.0;
// Shafts (model choices, docs/simulator.md): a stairwell's landings and
// flights block part of the way, an atrium is open.
constexpr double kStairwellPerFloorDb = 6.0;
constexpr double kAtriumPerFloorDb = 1.0;
constexpr double kDoorWidthM = 1.0;
constexpr double kEntranceWidthM = 1.8;
constexpr double kCorridorHalfWidthM = 1.2;
// The robot's and the APs' heights are set elsewhere; ceiling APs hang
// here above their floor.
constexpr double kCeilingApM = 2.6;
constexpr double kFieldMarginM = 12.0;

// Adds walls to one floor plan, its front face looking at a given point (the
// corridor), as the office's builder does.
class FloorBuilder {
 public:
  explicit FloorBuilder(World& world) : world_(world) {}

  void Wall(Vector2d a,
            Vector2d b,
            const Vector2d& facing,
            double attenuation_db,
            bool exterior = false,
            WallLook look = WallLook::kFeatureRich) {
    if ((b - a).norm() < 0.05) return;
    if (internal::Cross(b - a, facing - a) < 0) std::swap(a, b);
    rfs::sim::Wall w{a, b, look, attenuation_db};
    w.exterior = exterior;
    world_.walls.push_back(w);
  }

  // A straight wall from a to b with gaps of `width` centred at the given
  // distances from a (doorways, entrances).
  void WallWithGaps(const Vector2d& a,
                    const Vector2d& b,
                    std::vector<double> gaps_at,
                    double width,
                    const Vector2d& facing,
                    double attenuation_db,
                    bool exterior = false) {
    std::sort(gaps_at.begin(), gaps_at.end());
    const double len = (b - a).norm();
    const Vector2d dir = (b - a) / len;
    double from = 0;
    for (double g : gaps_at) {
      Wall(a + from * dir,
           a + (g - 0.5 * width) * dir,
           facing,
           attenuation_db,
           exterior);
      from = g + 0.5 * width;
    }
    Wall(a + from * dir, b, facing, attenuation_db, exterior);
  }

  void Poster(int id, const Vector2d& at, double theta_deg) {
    rfs::sim::Poster p;
    p.landmark.id = LandmarkId(id);
    p.landmark.x_m = at.x();
    p.landmark.y_m = at.y();
    p.landmark.theta_rad = NormalizeAngle(DegToRad(theta_deg));
    p.code_side_m = 0.4;
    p.center_height_m = 1.2;
    world_.posters.push_back(p);
  }

 private:
  World& world_;
};

// The four outer walls of a footprint, with entrance gaps (on the ground
// floor) at the given points of the west and east, or south and north,
// walls.
void OuterWalls(FloorBuilder& b,
                const Vector2d& lo,
                const Vector2d& hi,
                const std::vector<double>& west_gaps_y,
                const std::vector<double>& east_gaps_y,
                const std::vector<double>& south_gaps_x) {
  const Vector2d c = 0.5 * (lo + hi);
  const double att = ExteriorWallLossDb(2437, 0.3);
  std::vector<double> south;
  for (double x : south_gaps_x) south.push_back(x - lo.x());
  b.WallWithGaps(lo, {hi.x(), lo.y()}, south, kEntranceWidthM, c, att, true);
  b.Wall({lo.x(), hi.y()}, hi, c, att, true);
  std::vector<double> west, east;
  for (double y : west_gaps_y) west.push_back(y - lo.y());
  for (double y : east_gaps_y) east.push_back(y - lo.y());
  b.WallWithGaps(lo, {lo.x(), hi.y()}, west, kEntranceWidthM, c, att, true);
  b.WallWithGaps({hi.x(), lo.y()}, hi, east, kEntranceWidthM, c, att, true);
}

// Floor `floor` of building `index` named `name`, before its walls: its
// world name and a texture seed of its own.
World EmptyFloor(const std::string& name, int index, int floor) {
  World w;
  w.name = "campus-" + name + "-f" + std::to_string(floor);
  w.texture_seed = 7000 + 100 * index + floor;
  return w;
}

// A 60 m x 20 m bar of offices on both sides of a corridor along x, with a
// stairwell at each end of its north side: floor `floor` of building
// `index`.
World BarFloor(const std::string& name, int index, int floor, Vector2d lo) {
  World w = EmptyFloor(name, index, floor);
  FloorBuilder b(w);
  const Vector2d hi = lo + Vector2d(60, 20);
  const double yc = lo.y() + 10;
  const Vector2d centre(lo.x() + 30, yc);
  std::vector<double> entrance;
  if (floor == 0) entrance = {yc};
  OuterWalls(b, lo, hi, entrance, entrance, {});
  // Corridor walls with a doorway into every office (12 a side, 5 m wide).
  std::vector<double> doors;
  for (int i = 0; i < 12; ++i) doors.push_back(5.0 * i + 2.5);
  for (double y : {yc - kCorridorHalfWidthM, yc + kCorridorHalfWidthM}) {
    b.WallWithGaps(
        {lo.x(), y}, {hi.x(), y}, doors, kDoorWidthM, centre, kLightWallDb);
  }
  // Partitions; the stairwells' (north, offices 0 and 11) are heavy.
  for (int i = 1; i < 12; ++i) {
    const double x = lo.x() + 5.0 * i;
    const bool stairs = i == 1 || i == 11;
    b.Wall(
        {x, lo.y()}, {x, yc - kCorridorHalfWidthM}, {x, lo.y()}, kLightWallDb);
    b.Wall({x, yc + kCorridorHalfWidthM},
           {x, hi.y()},
           {x - 1, hi.y()},
           stairs ? kHeavyWallDb : kLightWallDb);
  }
  w.corridors.push_back({name + "-corridor",
                         {lo.x(), yc},
                         {hi.x(), yc},
                         2 * kCorridorHalfWidthM});
  // Codes on the north corridor wall between doorways, at both ends and in
  // the middle.
  const int base = 100 * (index + 1) + 10 * floor;
  const double y_wall = yc + kCorridorHalfWidthM;
  b.Poster(base + 1, {lo.x() + 5, y_wall}, -90);
  b.Poster(base + 2, {lo.x() + 30, y_wall}, -90);
  b.Poster(base + 3, {lo.x() + 55, y_wall}, -90);
  w.building_T_start = Rigid2d(lo.x() + 1.5, yc, 0);
  w.robot_route_m = {
      {lo.x() + 1.5, yc}, {lo.x() + 58.5, yc}, {lo.x() + 1.5, yc}};
  return w;
}

// A 40 m x 40 m block of offices around a ring corridor around a 16 m x
// 16 m atrium, a short spur corridor from its west entrance to the ring, and a
// stairwell off the ring's east side.
World AtriumFloor(const std::string& name, int index, int floor, Vector2d lo) {
  World w = EmptyFloor(name, index, floor);
  FloorBuilder b(w);
  const Vector2d hi = lo + Vector2d(40, 40);
  const Vector2d c = 0.5 * (lo + hi);
  const double yc = c.y();
  std::vector<double> entrance;
  if (floor == 0) entrance = {yc};
  OuterWalls(b, lo, hi, entrance, {}, {});
  // The ring's outer wall (x, y +-10.4 from the centre), doorways on every
  // side, a gap for the spur on the west, a door to the stairwell on the
  // east.
  const double r_out = 10.4, r_in = 8.0;
  const Vector2d a(c.x() - r_out, c.y() - r_out),
      d(c.x() + r_out, c.y() + r_out);
  const std::vector<double> ring_doors = {3.0, 8.0, 13.0, 18.0};
  b.WallWithGaps(a, {d.x(), a.y()}, ring_doors, kDoorWidthM, c, kLightWallDb);
  b.WallWithGaps({a.x(), d.y()}, d, ring_doors, kDoorWidthM, c, kLightWallDb);
  b.WallWithGaps(a,
                 {a.x(), d.y()},
                 {3.0, r_out, 18.0},
                 2 * kCorridorHalfWidthM,
                 c,
                 kLightWallDb);
  b.WallWithGaps({d.x(), a.y()},
                 d,
                 {3.0, 8.0, 13.0, 2 * r_out - 2.7},
                 kDoorWidthM,
                 c,
                 kLightWallDb);
  // The atrium's edge: a glass balustrade above the ground floor (there the
  // atrium is the entrance hall).
  if (floor > 0) {
    const Vector2d p(c.x() - r_in, c.y() - r_in), q(c.x() + r_in, c.y() + r_in);
    for (const auto& [u, v] : {std::pair{p, Vector2d(q.x(), p.y())},
                               std::pair{Vector2d(q.x(), p.y()), q},
                               std::pair{q, Vector2d(p.x(), q.y())},
                               std::pair{Vector2d(p.x(), q.y()), p}}) {
      b.Wall(u,
             v,
             {c.x() - 9.2, c.y()},
             kBalustradeDb,
             false,
             WallLook::kFeaturePoor);
    }
  }
  // The west spur from the entrance to the ring.
  for (double y : {yc - kCorridorHalfWidthM, yc + kCorridorHalfWidthM})
    b.Wall({lo.x(), y}, {a.x(), y}, {lo.x() + 5, yc}, kLightWallDb);
  // Partitions of the office bands.
  for (double x : {lo.x() + 5, lo.x() + 15, c.x(), hi.x() - 15, hi.x() - 5}) {
    b.Wall({x, lo.y()}, {x, a.y()}, {x, lo.y()}, kLightWallDb);
    b.Wall({x, d.y()}, {x, hi.y()}, {x, hi.y()}, kLightWallDb);
  }
  for (double y : {lo.y() + 15, hi.y() - 15}) {
    b.Wall({lo.x(), y}, {a.x(), y}, {lo.x(), y}, kLightWallDb);
  }
  // The stairwell: the east band's room x > ring, y in [c + 5, c + 10.4].
  b.Wall({d.x(), c.y() + 5},
         {hi.x(), c.y() + 5},
         {hi.x() - 1, c.y() + 7},
         kHeavyWallDb);
  b.Wall(
      {d.x(), d.y()}, {hi.x(), d.y()}, {hi.x() - 1, c.y() + 7}, kHeavyWallDb);
  b.Wall({d.x(), lo.y() + 15},
         {hi.x(), lo.y() + 15},
         {hi.x(), lo.y()},
         kLightWallDb);
  w.corridors.push_back({name + "-ring-s",
                         {c.x() - 9.2, c.y() - 9.2},
                         {c.x() + 9.2, c.y() - 9.2},
                         2 * kCorridorHalfWidthM});
  w.corridors.push_back({name + "-ring-n",
                         {c.x() - 9.2, c.y() + 9.2},
                         {c.x() + 9.2, c.y() + 9.2},
                         2 * kCorridorHalfWidthM});
  const int base = 100 * (index + 1) + 10 * floor;
  b.Poster(base + 1, {c.x(), a.y()}, 90);
  b.Poster(base + 2, {d.x(), c.y()}, 180);
  b.Poster(base + 3, {c.x(), d.y()}, -90);
  w.open_spaces.push_back({name + "-atrium",
                           {c.x() - r_in, c.y() - r_in},
                           {c.x() + r_in, c.y() + r_in}});
  w.building_T_start = Rigid2d(c.x() - 9.2, yc, -0.5 * 3.14159265358979);
  // Twice round the ring.
  w.robot_route_m = {{c.x() - 9.2, yc}};
  for (int lap = 0; lap < 2; ++lap) {
    for (const Vector2d& p : {Vector2d(c.x() - 9.2, c.y() - 9.2),
                              Vector2d(c.x() + 9.2, c.y() - 9.2),
                              Vector2d(c.x() + 9.2, c.y() + 9.2),
                              Vector2d(c.x() - 9.2, c.y() + 9.2),
                              Vector2d(c.x() - 9.2, yc)})
      w.robot_route_m.push_back(p);
  }
  return w;
}

uint64_t CampusBssid(int building, int floor, int k) {
  return 0x02ca5e000000ULL | (static_cast<uint64_t>(building + 1) << 12) |
         (static_cast<uint64_t>(floor) << 8) | static_cast<uint64_t>(k);
}

// Ceiling APs in the offices of one floor, moved along the building on odd
// floors so that floors differ; one on 5 GHz.
void AddFloorAps(Campus& campus,
                 int b,
                 int floor,
                 const std::vector<Vector2d>& spots,
                 const Vector2d& odd_shift) {
  const int channels[] = {2412, 2437, 2462};
  for (size_t k = 0; k < spots.size(); ++k) {
    const Vector2d p = spots[k] + (floor % 2 == 1 ? odd_shift : Vector2d(0, 0));
    const bool five = k == 2;
    CampusAccessPoint ap;
    ap.building = b;
    ap.floor = floor;
    ap.ap.bssid = Bssid(CampusBssid(b, floor, static_cast<int>(k)));
    ap.ap.ssid = five ? "eduroam-5G" : "eduroam";
    ap.ap.freq_mhz = five ? 5180 + 20 * floor : channels[(k + floor) % 3];
    ap.ap.position_m = Vector3d(p.x(), p.y(), kCeilingApM);
    ap.ap.tx_power_dbm = five ? 18 : 17;
    campus.access_points.push_back(ap);
  }
}

// Up (or down) the stairs of a stairwell from `door` (its inside, on
// `from`'s floor) to floor `to`: half a floor to `turn`, back to the door,
// a floor at a time.
void Stairs(std::vector<Vector3d>& route,
            const Vector2d& door,
            const Vector2d& turn,
            int from,
            int to,
            double h) {
  const int step = to > from ? 1 : -1;
  for (int f = from; f != to; f += step) {
    route.push_back({turn.x(), turn.y(), (f + 0.5 * step) * h});
    route.push_back({door.x(), door.y(), (f + step) * h});
  }
}

// Walks a bar building's corridors from its east entrance, floor by floor
// up (alternating ends), then down the last end's stairs and out.
void BarTour(std::vector<Vector3d>& route,
             const CampusBuilding& bld,
             double h) {
  const double x0 = bld.min_m.x(), yc = 0.5 * (bld.min_m.y() + bld.max_m.y());
  const double west = x0 + 2.5, east = x0 + 57.5;
  route.push_back({bld.max_m.x() + 2, yc, 0});
  int f = 0;
  bool going_west = true;
  for (; f < bld.floors; ++f) {
    const double end = going_west ? west : east;
    route.push_back({end, yc, f * h});
    if (f + 1 == bld.floors) break;
    const Vector2d door(end, yc + 2.5), turn(end, bld.max_m.y() - 1.5);
    route.push_back({door.x(), door.y(), f * h});
    Stairs(route, door, turn, f, f + 1, h);
    route.push_back({end, yc, (f + 1) * h});
    going_west = !going_west;
  }
  // Back down at this end, along the ground floor to the east entrance.
  const double end = going_west ? west : east;
  const Vector2d door(end, yc + 2.5), turn(end, bld.max_m.y() - 1.5);
  route.push_back({door.x(), door.y(), f * h});
  Stairs(route, door, turn, f, 0, h);
  route.push_back({end, yc, 0});
  route.push_back({bld.max_m.x() + 2, yc, 0});
}

// Walks the atrium building's ring on every floor from its west entrance:
// round the ring, up the stairs, round again; down and out.
void AtriumTour(std::vector<Vector3d>& route,
                const CampusBuilding& bld,
                double h) {
  const Vector2d c = 0.5 * (bld.min_m + bld.max_m);
  const double r = 9.2;
  route.push_back({bld.min_m.x() - 2, c.y(), 0});
  const Vector2d stair_door_out(c.x() + r, c.y() + 7.7);
  const Vector2d door(c.x() + 12.0, c.y() + 7.7),
      turn(c.x() + 18.5, c.y() + 7.7);
  for (int f = 0; f < bld.floors; ++f) {
    const double z = f * h;
    if (f == 0) route.push_back({c.x() - r, c.y(), z});
    for (const Vector2d& p : {Vector2d(c.x() - r, c.y() - r),
                              Vector2d(c.x() + r, c.y() - r),
                              stair_door_out}) {
      route.push_back({p.x(), p.y(), z});
    }
    if (f + 1 == bld.floors) break;
    route.push_back({door.x(), door.y(), z});
    Stairs(route, door, turn, f, f + 1, h);
    route.push_back({stair_door_out.x(), stair_door_out.y(), z + h});
    route.push_back({c.x() + r, c.y() + r, z + h});
    route.push_back({c.x() - r, c.y() + r, z + h});
    route.push_back({c.x() - r, c.y(), z + h});
  }
  const int top = bld.floors - 1;
  route.push_back({door.x(), door.y(), top * h});
  Stairs(route, door, turn, top, 0, h);
  route.push_back({stair_door_out.x(), stair_door_out.y(), 0});
  route.push_back({c.x() + r, c.y() + r, 0});
  route.push_back({c.x() - r, c.y() + r, 0});
  route.push_back({c.x() - r, c.y(), 0});
  route.push_back({bld.min_m.x() - 2, c.y(), 0});
}

Campus MakeDefaultCampus() {
  Campus campus;
  campus.name = "campus";
  campus.floor_height_m = 3.5;
  struct Spec {
    const char* name;
    Vector2d lo;
    int floors;
    bool atrium;
  };
  const Spec specs[] = {{"A", {0, 0}, 4, false},
                        {"B", {0, 40}, 3, false},
                        {"C", {85, 0}, 4, true}};
  for (int i = 0; i < 3; ++i) {
    const Spec& s = specs[i];
    CampusBuilding bld;
    bld.name = s.name;
    bld.min_m = s.lo;
    bld.max_m = s.lo + (s.atrium ? Vector2d(40, 40) : Vector2d(60, 20));
    bld.floors = s.floors;
    for (int f = 0; f < s.floors; ++f) {
      bld.floor_plans.push_back(s.atrium ? AtriumFloor(s.name, i, f, s.lo)
                                         : BarFloor(s.name, i, f, s.lo));
    }
    if (s.atrium) {
      const Vector2d c = 0.5 * (bld.min_m + bld.max_m);
      bld.openings.push_back(
          {std::string(s.name) + "-atrium",
           {"atrium", c - Vector2d(8, 8), c + Vector2d(8, 8)},
           kAtriumPerFloorDb});
      bld.openings.push_back(
          {std::string(s.name) + "-stairs",
           {"stairs", {c.x() + 10.4, c.y() + 5}, {bld.max_m.x(), c.y() + 10.4}},
           kStairwellPerFloorDb});
      for (int f = 0; f < s.floors; ++f) {
        AddFloorAps(campus,
                    i,
                    f,
                    {{c.x() - 12.5, c.y() - 15},
                     {c.x() + 2.5, c.y() - 15},
                     {c.x() + 12.5, c.y() - 15},
                     {c.x() + 15, c.y()},
                     {c.x() + 2.5, c.y() + 15},
                     {c.x() - 12.5, c.y() + 15}},
                    {-4, 0});
      }
    } else {
      const double yc = s.lo.y() + 10;
      for (double x : {s.lo.x(), s.lo.x() + 55}) {
        bld.openings.push_back(
            {std::string(s.name) + "-stairs",
             {"stairs", {x, yc + kCorridorHalfWidthM}, {x + 5, s.lo.y() + 20}},
             kStairwellPerFloorDb});
      }
      for (int f = 0; f < s.floors; ++f) {
        std::vector<Vector2d> spots;
        for (int k = 0; k < 5; ++k) {
          const bool north = (k + f) % 2 == 1;
          spots.push_back({s.lo.x() + 7.5 + 12 * k, yc + (north ? 4.5 : -4.5)});
        }
        AddFloorAps(campus, i, f, spots, {3, 0});
      }
    }
    campus.buildings.push_back(std::move(bld));
  }
  // Two outdoor APs: on A's north facade and on a lamp post between the
  // buildings.
  for (const auto& [k, p] :
       {std::pair{0, Vector2d(30, 21)}, std::pair{1, Vector2d(72, 30)}}) {
    CampusAccessPoint ap;
    ap.ap.bssid = Bssid(CampusBssid(14, 0, k));
    ap.ap.ssid = "eduroam";
    ap.ap.freq_mhz = k == 0 ? 2437 : 2412;
    ap.ap.position_m = Vector3d(p.x(), p.y(), 3.0);
    ap.ap.tx_power_dbm = 20;
    campus.access_points.push_back(ap);
  }
  // The walk: A, out to C, C, out to B, B, and back towards A.
  const double h = campus.floor_height_m;
  BarTour(campus.walk_route_m, campus.buildings[0], h);
  campus.walk_route_m.push_back({62, 20, 0});
  AtriumTour(campus.walk_route_m, campus.buildings[2], h);
  campus.walk_route_m.push_back({83, 50, 0});
  BarTour(campus.walk_route_m, campus.buildings[1], h);
  campus.walk_route_m.push_back({62, 30, 0});
  campus.walk_route_m.push_back({62, 12, 0});
  return campus;
}

std::string Index(std::string_view what, size_t i) {
  return std::string(what) + "[" + std::to_string(i) + "]";
}

// Checks the walk: no leg on one floor crosses a wall of that floor.
Status CheckWalk(const Campus& campus) {
  const auto& route = campus.walk_route_m;
  if (route.size() < 2)
    return InvalidArgumentError("needs at least 2 waypoints", "walk_route_m");
  const double h = campus.floor_height_m;
  for (size_t i = 1; i < route.size(); ++i) {
    const Vector3d& a = route[i - 1];
    const Vector3d& b = route[i];
    if (!a.allFinite() || !b.allFinite() || (b - a).norm() < 0.1) {
      return InvalidArgumentError("not finite or too close to the previous",
                                  Index("walk_route_m", i));
    }
    if (std::abs(a.z() - b.z()) > 1e-9) continue;  // Stairs.
    const int floor = static_cast<int>(std::lround(a.z() / h));
    for (const CampusBuilding& bld : campus.buildings) {
      if (floor >= bld.floors) continue;
      if (!WallsCrossed(bld.floor_plans[floor], a.head<2>(), b.head<2>())
               .empty()) {
        return InvalidArgumentError(
            "the leg from the previous waypoint crosses a wall of " +
                bld.floor_plans[floor].name,
            Index("walk_route_m", i));
      }
    }
  }
  return Status::Ok();
}

}  // namespace

std::vector<std::string> CampusNames() { return {"campus"}; }

bool IsCampus(std::string_view name) {
  for (const std::string& n : CampusNames()) {
    if (n == name) return true;
  }
  return false;
}

StatusOr<Campus> MakeCampus(std::string_view name) {
  if (name != "campus") {
    return NotFoundError(
        "no campus named '" + std::string(name) + "' (known: campus)", "world");
  }
  Campus campus = MakeDefaultCampus();
  campus.min_m = Vector2d::Constant(std::numeric_limits<double>::infinity());
  campus.max_m = -campus.min_m;
  for (CampusBuilding& bld : campus.buildings) {
    for (World& w : bld.floor_plans) {
      RFS_ASSIGN_OR_RETURN(w, CompleteWorld(std::move(w)));
    }
    campus.min_m = campus.min_m.cwiseMin(bld.min_m);
    campus.max_m = campus.max_m.cwiseMax(bld.max_m);
  }
  RFS_RETURN_IF_ERROR(CheckWalk(campus));
  return campus;
}

int FindCampusBuilding(const Campus& campus, std::string_view name) {
  for (size_t i = 0; i < campus.buildings.size(); ++i) {
    if (campus.buildings[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

ingest::CampusLevels LevelsOf(const Campus& campus) {
  ingest::CampusLevels levels;
  levels.floor_height_m = campus.floor_height_m;
  for (const CampusBuilding& b : campus.buildings) {
    levels.buildings.push_back(
        {b.name, b.min_m.x(), b.min_m.y(), b.max_m.x(), b.max_m.y(), b.floors});
  }
  return levels;
}

World LevelPlan(const Campus& campus, int floor) {
  World w;
  w.name = campus.name + "-level-" + std::to_string(floor);
  for (const CampusBuilding& b : campus.buildings) {
    if (floor >= b.floors) continue;
    const World& plan = b.floor_plans[floor];
    w.walls.insert(w.walls.end(), plan.walls.begin(), plan.walls.end());
    w.posters.insert(w.posters.end(), plan.posters.begin(), plan.posters.end());
    w.corridors.insert(
        w.corridors.end(), plan.corridors.begin(), plan.corridors.end());
  }
  for (const CampusAccessPoint& ap : campus.access_points) {
    if (ap.floor == floor) w.access_points.push_back(ap.ap);
  }
  const double z = floor * campus.floor_height_m;
  for (const Vector3d& p : campus.walk_route_m) {
    if (std::abs(p.z() - z) < 1e-9) w.walk_route_m.push_back(p.head<2>());
  }
  w.min_m = campus.min_m;
  w.max_m = campus.max_m;
  return w;
}

Status CampusRadioOptions::Validate() const {
  RFS_RETURN_IF_ERROR(radio.Validate());
  if (!(floor_loss_db >= 0 && floor_loss_db <= 60))
    return InvalidArgumentError("must be within [0, 60] dB",
                                "radio.floor_loss_db");
  if (!(floor_loss_b >= 0 && floor_loss_b <= 1))
    return InvalidArgumentError("must be within [0, 1]", "radio.floor_loss_b");
  if (!(exterior_glass_share >= 0 && exterior_glass_share <= 1))
    return InvalidArgumentError("must be within [0, 1]",
                                "radio.exterior_glass_share");
  return Status::Ok();
}

double ExteriorWallLossDb(int freq_mhz, double glass_share) {
  const double f_ghz = freq_mhz / 1000.0;
  const double glass_db = 2 + 0.2 * f_ghz;
  const double concrete_db = 5 + 4 * f_ghz;
  return 5 -
         10 * std::log10(glass_share * std::pow(10, -glass_db / 10) +
                         (1 - glass_share) * std::pow(10, -concrete_db / 10));
}

StatusOr<CampusRadioModel> CampusRadioModel::Create(
    const Campus& campus,
    std::vector<CampusAccessPoint> access_points,
    const CampusRadioOptions& options,
    uint64_t environment_seed) {
  RFS_RETURN_IF_ERROR(options.Validate());
  CampusRadioModel m;
  m.options_ = options;
  m.floor_height_m_ = campus.floor_height_m;
  for (const CampusBuilding& b : campus.buildings) {
    CampusBuilding shell;
    shell.name = b.name;
    shell.min_m = b.min_m;
    shell.max_m = b.max_m;
    shell.floors = b.floors;
    shell.openings = b.openings;
    m.buildings_.push_back(std::move(shell));
    m.levels_ = std::max(m.levels_, b.floors);
  }
  m.level_walls_.resize(static_cast<size_t>(m.levels_));
  for (const CampusBuilding& b : campus.buildings) {
    for (int f = 0; f < b.floors; ++f) {
      const auto& walls = b.floor_plans[f].walls;
      m.level_walls_[f].insert(
          m.level_walls_[f].end(), walls.begin(), walls.end());
    }
  }
  const double h = campus.floor_height_m;
  for (const CampusAccessPoint& a : access_points) {
    AccessPoint ap = a.ap;
    ap.position_m.z() += a.floor * h;
    m.aps_.push_back(ap);
    m.ap_building_.push_back(a.building);
  }
  const Vector2d lo = campus.min_m - Vector2d::Constant(kFieldMarginM);
  const Vector2d hi = campus.max_m + Vector2d::Constant(kFieldMarginM);
  for (size_t k = 0; k < m.aps_.size(); ++k) {
    for (int level = 0; level < m.levels_; ++level) {
      m.fields_.push_back(internal::MakeShadowingField(
          lo,
          hi,
          options.radio.shadowing_cell_m,
          options.radio.shadowing_correlation_m,
          options.radio.shadowing_std_db,
          internal::StreamSeed(environment_seed,
                               "campus-shadowing",
                               internal::Mix64(m.aps_[k].bssid.bits()) +
                                   static_cast<uint64_t>(level))));
    }
  }
  return m;
}

int CampusRadioModel::LevelOf(double z_m) const {
  return std::clamp(
      static_cast<int>(std::floor(z_m / floor_height_m_)), 0, levels_ - 1);
}

void CampusRadioModel::WallLosses(int level,
                                  const Vector2d& a,
                                  const Vector2d& b,
                                  int freq_mhz,
                                  double& interior_db,
                                  double& exterior_db) const {
  for (const Wall& w : level_walls_[level]) {
    if (!internal::CrossesWall(a, b, w.a_m, w.b_m)) continue;
    if (w.exterior) {
      exterior_db +=
          ExteriorWallLossDb(freq_mhz, options_.exterior_glass_share);
    } else {
      interior_db += w.attenuation_db;
    }
  }
}

double CampusRadioModel::Shadowing(size_t ap,
                                   int level,
                                   const Vector2d& p) const {
  return fields_[ap * static_cast<size_t>(levels_) + level].At(p);
}

double CampusRadioModel::MeanRssiDbm(size_t k, const Vector3d& rx) const {
  const AccessPoint& ap = aps_[k];
  const RadioOptions& r = options_.radio;
  const double pl0 = FreeSpaceLossAt1mDb(ap.freq_mhz);
  auto distance_loss = [&](double d) {
    return pl0 + 10 * r.path_loss_exponent *
                     std::log10(std::max(d, r.min_distance_m));
  };
  const double d3 = (ap.position_m - rx).norm();
  const int la = LevelOf(ap.position_m.z());
  const int lr = LevelOf(rx.z());
  const double shadow = Shadowing(k, lr, rx.head<2>());
  // Beyond hearing even with the luckiest shadowing: skip the geometry.
  if (ap.tx_power_dbm - distance_loss(d3) + 4 * r.shadowing_std_db <
      r.sensitivity_dbm - 20) {
    return -200;
  }
  const Vector2d pa = ap.position_m.head<2>(), pr = rx.head<2>();
  const double za = ap.position_m.z(), zr = rx.z();
  // Direct path: the walls of each floor along the stretch at its height.
  double interior = 0, exterior = 0, shafts = 0;
  int slabs = 0;
  const int lo = std::min(la, lr), hi = std::max(la, lr);
  for (int level = lo; level <= hi; ++level) {
    double t0 = 0, t1 = 1;
    if (la != lr) {
      const double z0 = level * floor_height_m_, z1 = z0 + floor_height_m_;
      const double ta = (z0 - za) / (zr - za), tb = (z1 - za) / (zr - za);
      t0 = std::clamp(std::min(ta, tb), 0.0, 1.0);
      t1 = std::clamp(std::max(ta, tb), 0.0, 1.0);
    }
    WallLosses(level,
               pa + t0 * (pr - pa),
               pa + t1 * (pr - pa),
               ap.freq_mhz,
               interior,
               exterior);
  }
  for (int k_slab = lo + 1; k_slab <= hi; ++k_slab) {
    const double t = (k_slab * floor_height_m_ - za) / (zr - za);
    const Vector2d p = pa + t * (pr - pa);
    for (const CampusBuilding& b : buildings_) {
      if (k_slab > b.floors || p.x() < b.min_m.x() || p.x() > b.max_m.x() ||
          p.y() < b.min_m.y() || p.y() > b.max_m.y())
        continue;
      bool open = false;
      for (const Opening& o : b.openings) {
        if (o.footprint.Contains(p)) {
          shafts += o.per_floor_loss_db;
          open = true;
          break;
        }
      }
      if (!open) ++slabs;
    }
  }
  double floors = 0;
  if (slabs > 0) {
    const double n = slabs;
    floors = options_.floor_loss_db *
             std::pow(n, (n + 2) / (n + 1) - options_.floor_loss_b);
  }
  double power_mw = std::pow(
      10,
      (ap.tx_power_dbm - distance_loss(d3) -
       std::min(interior, r.max_wall_loss_db) - exterior - floors - shafts) /
          10);
  // Between floors of the AP's building: through each of its shafts.
  const int bi = ap_building_[k];
  if (la != lr && bi >= 0) {
    const CampusBuilding& b = buildings_[bi];
    const bool inside = pr.x() >= b.min_m.x() && pr.x() <= b.max_m.x() &&
                        pr.y() >= b.min_m.y() && pr.y() <= b.max_m.y();
    for (const Opening& o : b.openings) {
      if (!inside) break;
      // The shaft's nearest points to both ends, 0.3 m inside it so that
      // its walls are crossed.
      auto nearest = [&](const Vector2d& x) {
        return x.cwiseMax(o.footprint.min_m + Vector2d::Constant(0.3))
            .cwiseMin(o.footprint.max_m - Vector2d::Constant(0.3));
      };
      const Vector2d p = nearest(pa), q = nearest(pr);
      const double len = (pa - p).norm() + std::hypot((p - q).norm(), za - zr) +
                         (q - pr).norm();
      double in = 0, ex = 0;
      WallLosses(la, pa, p, ap.freq_mhz, in, ex);
      WallLosses(lr, q, pr, ap.freq_mhz, in, ex);
      const double loss = distance_loss(len) +
                          std::min(in, r.max_wall_loss_db) + ex +
                          o.per_floor_loss_db * std::abs(la - lr);
      power_mw += std::pow(10, (ap.tx_power_dbm - loss) / 10);
    }
  }
  return 10 * std::log10(power_mw) + shadow;
}

WifiScan CampusRadioModel::Scan(Time t,
                                const Vector3d& receiver_m,
                                uint64_t noise_seed,
                                const PhoneModel* phone) const {
  std::vector<double> mean(aps_.size());
  for (size_t i = 0; i < aps_.size(); ++i) mean[i] = MeanRssiDbm(i, receiver_m);
  return ScanFromMeans(t, aps_, mean, options_.radio, noise_seed, phone);
}

}  // namespace rfs::sim
