// DP-SLAM's ancestry map bookkeeping: drawing scans into a particle's map,
// numbering and growing the lineages, and reading the best one's path and
// grid back.
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "slam/dpslam.h"
#include "slam/internal/dpslam_impl.h"

namespace rfs::slam {

using internal::dpslam::Beam;
using internal::dpslam::kWallDensityPerCell;
using internal::dpslam::MsSince;
using internal::dpslam::Traverse;

Status DpSlam::Impl::DrawIntoMap(int node,
                                 int parent_ordinal,
                                 const Rigid2d& map_T_base,
                                 const std::vector<Beam>& beams) {
  const Rigid2d map_T_laser = map_T_base * base_T_laser;
  const double lx = map_T_laser.x() * cells_per_m;
  const double ly = map_T_laser.y() * cells_per_m;
  const double cl = std::cos(map_T_laser.theta());
  const double sl = std::sin(map_T_laser.theta());
  map.BeginParticleUpdate(node, parent_ordinal);
  Status status = Status::Ok();
  for (const Beam& b : beams) {
    const double c = cl * b.cos_b - sl * b.sin_b;
    const double s = sl * b.cos_b + cl * b.sin_b;
    Traverse(
        lx, ly, c, s, 0.0, b.range, [&](int ix, int iy, double t0, double t1) {
          const bool last = t1 >= b.range;
          const float d = static_cast<float>(t1 - t0);
          if (d <= 0 && !(last && b.hit)) return true;
          status = map.AddObservation(ix, iy, std::max(d, 0.0f), last && b.hit);
          return status.ok();
        });
    RFS_RETURN_IF_ERROR(status);
  }
  return map.EndParticleUpdate();
}

int DpSlam::Impl::ReturnsOnMap(const std::vector<Beam>& beams,
                               const Rigid2d& map_T_base,
                               int leaf) const {
  const Rigid2d laser = map_T_base * base_T_laser;
  const double lx = laser.x() * cells_per_m;
  const double ly = laser.y() * cells_per_m;
  const double cl = std::cos(laser.theta());
  const double sl = std::sin(laser.theta());
  const int k =
      static_cast<int>(std::ceil(options.blind_overlap_radius_m * cells_per_m));
  int on_map = 0;
  for (const Beam& b : beams) {
    if (!b.hit) continue;
    const double c = cl * b.cos_b - sl * b.sin_b;
    const double s = sl * b.cos_b + cl * b.sin_b;
    const int cx = static_cast<int>(std::floor(lx + b.range * c));
    const int cy = static_cast<int>(std::floor(ly + b.range * s));
    bool found = false;
    for (int dy = -k; dy <= k && !found; ++dy) {
      for (int dx = -k; dx <= k && !found; ++dx) {
        if (dx * dx + dy * dy > k * k) continue;
        found = map.LeafDensity(cx + dx, cy + dy, leaf) >= kWallDensityPerCell;
      }
    }
    on_map += found ? 1 : 0;
  }
  return on_map;
}

Status DpSlam::Impl::Initialize(const std::vector<Beam>& beams,
                                DpSlamStep& step) {
  const int root = map.CreateRoot();
  Particle p;
  p.map_T_base = options.initial_map_T_base;
  p.node = root;
  p.weight = 1.0;
  p.children = options.resampling == DpSlamResampling::kAdaptive
                   ? options.particles
                   : options.particles * options.samples_per_particle;
  particles = {p};
  best = 0;
  const Rigid2d laser = p.map_T_base * base_T_laser;
  const auto numbered =
      map.BeginStep({root},
                    static_cast<int>(std::floor(laser.x() * cells_per_m)),
                    static_cast<int>(std::floor(laser.y() * cells_per_m)));
  if (!numbered.ok()) return numbered.status();
  RFS_RETURN_IF_ERROR(DrawIntoMap(root, 0, p.map_T_base, beams));
  map.AppendPath(root, 0, p.map_T_base);
  map.EndStep();
  step.kind = DpSlamStepKind::kInitialized;
  step.particles = 1;
  step.samples = 0;
  step.effective_particles = 1;
  return Status::Ok();
}

StatusOr<std::vector<int>> DpSlam::Impl::NumberLineages(
    const Rigid2d& odom_step) {
  std::vector<int> leaves;
  leaves.reserve(particles.size());
  for (const Particle& p : particles) leaves.push_back(p.node);
  const Rigid2d predicted =
      particles[best].map_T_base * odom_step * base_T_laser;
  return map.BeginStep(
      leaves,
      static_cast<int>(std::floor(predicted.x() * cells_per_m)),
      static_cast<int>(std::floor(predicted.y() * cells_per_m)));
}

// Ancestry: a particle with one surviving child continues in its own node;
// with several, each child gets a new node under it.
StatusOr<std::vector<DpSlam::Impl::Particle>> DpSlam::Impl::SpawnParticles(
    const std::vector<Beam>& beams, const Draws& draws, DpSlamStep& step) {
  const std::vector<size_t>& kept = draws.kept;
  std::vector<int> child_count(particles.size(), 0);
  for (size_t k : kept) ++child_count[static_cast<size_t>(samples[k].parent)];
  std::vector<Particle> next;
  next.reserve(kept.size());
  double kept_total = 0;
  for (size_t k : kept) kept_total += draws.next_weight[k];
  best = 0;
  for (size_t j = 0; j < kept.size(); ++j) {
    const Sample& s = samples[kept[j]];
    const Particle& parent = particles[static_cast<size_t>(s.parent)];
    Particle p;
    p.map_T_base = s.map_T_base;
    p.node = child_count[static_cast<size_t>(s.parent)] == 1
                 ? parent.node
                 : map.CreateChild(parent.node, generation);
    p.weight = draws.next_weight[kept[j]] / kept_total;
    p.children = draws.drawn[kept[j]];
    next.push_back(p);
    if (next[j].weight > next[static_cast<size_t>(best)].weight) {
      best = static_cast<int>(j);
    }
    RFS_RETURN_IF_ERROR(DrawIntoMap(p.node, s.ordinal, p.map_T_base, beams));
    map.AppendPath(p.node, generation, p.map_T_base);
  }
  // Lineages without surviving children go, with their entries, after the
  // children drew theirs: removal moves entries within their cells, and
  // pruning first would have the children rebuild the lookup slots the
  // scoring built (a quarter of the step's time on Freiburg 079), at the
  // price of holding both generations' leaves for the moment of the update.
  const auto prune_start = std::chrono::steady_clock::now();
  for (size_t i = 0; i < particles.size(); ++i) {
    if (child_count[i] == 0) map.RemoveDeadLeaf(particles[i].node);
  }
  map.ForgetLookups();
  step.prune_ms = MsSince(prune_start);
  return next;
}

void DpSlam::Impl::MergeChains(std::vector<Particle>& next) {
  const std::vector<int> home = map.MergeSingleChildChains();
  for (Particle& p : next) {
    while (home[static_cast<size_t>(p.node)] != p.node) {
      p.node = home[static_cast<size_t>(p.node)];
    }
  }
}

std::vector<OdometryPose> DpSlam::BestTrajectory() const {
  const Impl& m = *impl_;
  std::vector<OdometryPose> out;
  if (m.particles.empty()) return out;
  const auto path = m.map.Path(m.particles[static_cast<size_t>(m.best)].node);
  std::vector<Rigid2d> at_step(static_cast<size_t>(m.generation) + 1);
  for (const auto& [step, pose] : path) {
    if (step >= 0 && step <= m.generation)
      at_step[static_cast<size_t>(step)] = pose;
  }
  out.reserve(m.records.size());
  for (const Impl::Record& r : m.records) {
    out.push_back({r.t, at_step[static_cast<size_t>(r.step)] * r.step_T_here});
  }
  return out;
}

StatusOr<OccupancyGrid> DpSlam::BestMap(const DpSlamMapOptions& options) const {
  const Impl& m = *impl_;
  if (m.particles.empty()) {
    return FailedPreconditionError("DP-SLAM has no scan yet");
  }
  if (!(options.crossing_cells > 0) || options.margin_cells < 0) {
    return InvalidArgumentError(
        "crossing_cells must be positive and margin_cells non-negative",
        "DpSlamMapOptions");
  }
  struct CellValue {
    int ix, iy;
    float p;
  };
  std::vector<CellValue> cells;
  m.map.ForEachCellOf(
      m.particles[static_cast<size_t>(m.best)].node,
      [&](int ix, int iy, float hits, float distance) {
        const double rho = hits > 0 ? hits / distance : 0.0;
        cells.push_back({ix,
                         iy,
                         static_cast<float>(
                             1.0 - std::exp(-rho * options.crossing_cells))});
      });
  OccupancyGrid grid;
  grid.resolution_m = m.options.cell_size_m;
  if (cells.empty()) {
    grid.width_cells = grid.height_cells = 1;
    grid.occupancy = {OccupancyGrid::kUnknown};
    return grid;
  }
  int min_x = cells[0].ix, max_x = cells[0].ix;
  int min_y = cells[0].iy, max_y = cells[0].iy;
  for (const CellValue& c : cells) {
    min_x = std::min(min_x, c.ix);
    max_x = std::max(max_x, c.ix);
    min_y = std::min(min_y, c.iy);
    max_y = std::max(max_y, c.iy);
  }
  min_x -= options.margin_cells;
  min_y -= options.margin_cells;
  max_x += options.margin_cells;
  max_y += options.margin_cells;
  grid.width_cells = max_x - min_x + 1;
  grid.height_cells = max_y - min_y + 1;
  grid.origin_x_m = min_x * m.options.cell_size_m;
  grid.origin_y_m = min_y * m.options.cell_size_m;
  grid.occupancy.assign(static_cast<size_t>(grid.width_cells) *
                            static_cast<size_t>(grid.height_cells),
                        OccupancyGrid::kUnknown);
  for (const CellValue& c : cells) {
    grid.occupancy[static_cast<size_t>(c.iy - min_y) *
                       static_cast<size_t>(grid.width_cells) +
                   static_cast<size_t>(c.ix - min_x)] = c.p;
  }
  return grid;
}

DpSlamMemory DpSlam::Memory() const {
  const internal::AncestryMap::Memory mem = impl_->map.MemoryUse();
  DpSlamMemory out;
  out.ancestry_nodes = mem.nodes;
  out.map_entries = mem.entries;
  out.observed_cells = mem.observed_cells;
  out.bytes =
      mem.bytes + static_cast<int64_t>(
                      impl_->samples.capacity() * sizeof(Impl::Sample) +
                      impl_->particles.capacity() * sizeof(Impl::Particle) +
                      impl_->records.capacity() * sizeof(Impl::Record));
  return out;
}

}  // namespace rfs::slam
