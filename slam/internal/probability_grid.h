#ifndef RFS_SLAM_INTERNAL_PROBABILITY_GRID_H_
#define RFS_SLAM_INTERNAL_PROBABILITY_GRID_H_

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/status.h"

namespace rfs::slam::internal {

// A growing occupancy probability grid as Cartographer's submaps keep it
// (Hess, Kohler, Rapp, Andor, "Real-Time Loop Closure in 2D LIDAR SLAM",
// ICRA 2016, section IV-A): each cell holds the probability that it is
// occupied, unknown until a ray observes it; a hit multiplies the cell's odds
// by odds(p_hit), a miss (a ray passing through) by odds(p_miss), each cell at
// most once per inserted scan (a hit wins over a miss of the same scan), and
// the probability is clamped to [kMinProbability, kMaxProbability]. Cell
// (ix, iy) covers [ix * res, (ix + 1) * res) x [iy * res, ...) of the grid's
// frame (a submap's: the local map frame). Not thread-safe.
class ProbabilityGrid {
 public:
  static constexpr float kMinProbability = 0.1f;
  static constexpr float kMaxProbability = 0.9f;
  // Probability reported for a cell nothing observed (Cartographer's
  // convention: the least likely to be a wall).
  static constexpr float kUnknownProbability = kMinProbability;

  struct InsertOptions {
    double hit_probability = 0.55;
    double miss_probability = 0.49;
    int max_cells = 1 << 26;  // Refused beyond (ResourceExhausted).
  };

  explicit ProbabilityGrid(double resolution_m);

  double resolution_m() const { return resolution_m_; }
  // The cell of a point in the grid's frame.
  Eigen::Vector2i CellOf(const Eigen::Vector2d& p) const {
    return {static_cast<int>(std::floor(p.x() / resolution_m_)),
            static_cast<int>(std::floor(p.y() / resolution_m_))};
  }

  // Inserts one scan: `hits` are returns, `misses` ends of rays without a
  // return (free space up to them), all in the grid's frame, observed from
  // `origin`. Errors: ResourceExhausted when the grid would exceed
  // max_cells.
  Status Insert(const Eigen::Vector2d& origin,
                const std::vector<Eigen::Vector2d>& hits,
                const std::vector<Eigen::Vector2d>& misses,
                const InsertOptions& options);

  // Occupancy probability of a cell, kUnknownProbability outside or where
  // unknown.
  float Probability(int ix, int iy) const {
    const int x = ix - x0_;
    const int y = iy - y0_;
    if (x < 0 || y < 0 || x >= width_ || y >= height_) {
      return kUnknownProbability;
    }
    const float p = cells_[static_cast<size_t>(y) * width_ + x];
    return p > 0 ? p : kUnknownProbability;
  }
  bool Known(int ix, int iy) const {
    const int x = ix - x0_;
    const int y = iy - y0_;
    return x >= 0 && y >= 0 && x < width_ && y < height_ &&
           cells_[static_cast<size_t>(y) * width_ + x] > 0;
  }

  // The stored block: cell (x0 + i, y0 + j) at data()[j * width + i], 0 for
  // unknown. Every known cell lies at least kMargin cells inside it.
  static constexpr int kMargin = 4;
  int x0() const { return x0_; }
  int y0() const { return y0_; }
  int width() const { return width_; }
  int height() const { return height_; }
  const std::vector<float>& data() const { return cells_; }
  int64_t known_cells() const { return known_; }
  int64_t bytes() const {
    return static_cast<int64_t>(cells_.capacity() * sizeof(float) +
                                stamp_.capacity() * sizeof(uint32_t));
  }
  // Releases what only insertion needs (a finished submap).
  void Finish();

 private:
  Status Reserve(const Eigen::Vector2i& lo,
                 const Eigen::Vector2i& hi,
                 int max_cells);
  size_t Index(int ix, int iy) const {
    return static_cast<size_t>(iy - y0_) * width_ + (ix - x0_);
  }
  void Update(size_t index, float odds_factor);

  double resolution_m_;
  int x0_ = 0, y0_ = 0, width_ = 0, height_ = 0;
  std::vector<float> cells_;
  // Per cell: the insertion that last updated it, so that a scan updates a
  // cell once (hits are applied before misses).
  std::vector<uint32_t> stamp_;
  uint32_t insertion_ = 0;
  int64_t known_ = 0;
};

}  // namespace rfs::slam::internal

#endif  // RFS_SLAM_INTERNAL_PROBABILITY_GRID_H_
