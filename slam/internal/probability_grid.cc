#include "slam/internal/probability_grid.h"

#include <algorithm>
#include <limits>
#include <string>

namespace rfs::slam::internal {
namespace {

float Odds(double p) { return static_cast<float>(p / (1.0 - p)); }

}  // namespace

ProbabilityGrid::ProbabilityGrid(double resolution_m)
    : resolution_m_(resolution_m) {}

Status ProbabilityGrid::Reserve(const Eigen::Vector2i& lo,
                                const Eigen::Vector2i& hi,
                                int max_cells) {
  if (width_ > 0 && lo.x() - kMargin >= x0_ && lo.y() - kMargin >= y0_ &&
      hi.x() + kMargin < x0_ + width_ && hi.y() + kMargin < y0_ + height_) {
    return Status::Ok();
  }
  // Grow to cover the new cells with room to spare on the sides that grow
  // (a robot keeps going the same way): a quarter of the current size.
  int nx0 = lo.x() - kMargin, ny0 = lo.y() - kMargin;
  int nx1 = hi.x() + kMargin + 1, ny1 = hi.y() + kMargin + 1;
  if (width_ > 0) {
    const int grow_x = std::max(16, width_ / 4);
    const int grow_y = std::max(16, height_ / 4);
    nx0 = nx0 < x0_ ? nx0 - grow_x : x0_;
    ny0 = ny0 < y0_ ? ny0 - grow_y : y0_;
    nx1 = nx1 > x0_ + width_ ? nx1 + grow_x : x0_ + width_;
    ny1 = ny1 > y0_ + height_ ? ny1 + grow_y : y0_ + height_;
  }
  const int64_t cells = static_cast<int64_t>(nx1 - nx0) * (ny1 - ny0);
  if (cells > max_cells) {
    return ResourceExhaustedError(
        "a probability grid of " + std::to_string(nx1 - nx0) + " x " +
        std::to_string(ny1 - ny0) + " cells exceeds the limit of " +
        std::to_string(max_cells));
  }
  std::vector<float> cells_new(static_cast<size_t>(cells), 0.0f);
  std::vector<uint32_t> stamp_new(static_cast<size_t>(cells), 0);
  const int new_width = nx1 - nx0;
  for (int y = 0; y < height_; ++y) {
    const size_t from = static_cast<size_t>(y) * width_;
    const size_t to =
        static_cast<size_t>(y + y0_ - ny0) * new_width + (x0_ - nx0);
    std::copy_n(cells_.begin() + from, width_, cells_new.begin() + to);
    std::copy_n(stamp_.begin() + from, width_, stamp_new.begin() + to);
  }
  cells_ = std::move(cells_new);
  stamp_ = std::move(stamp_new);
  x0_ = nx0;
  y0_ = ny0;
  width_ = new_width;
  height_ = ny1 - ny0;
  return Status::Ok();
}

void ProbabilityGrid::Update(size_t index, float odds_factor) {
  if (stamp_[index] == insertion_) return;
  stamp_[index] = insertion_;
  float& p = cells_[index];
  if (p == 0) {
    // An unknown cell starts from even odds.
    ++known_;
    p = 0.5f;
  }
  const float odds = p / (1.0f - p) * odds_factor;
  p = std::clamp(odds / (1.0f + odds), kMinProbability, kMaxProbability);
}

Status ProbabilityGrid::Insert(const Eigen::Vector2d& origin,
                               const std::vector<Eigen::Vector2d>& hits,
                               const std::vector<Eigen::Vector2d>& misses,
                               const InsertOptions& options) {
  Eigen::Vector2i lo = CellOf(origin), hi = lo;
  for (const auto* list : {&hits, &misses}) {
    for (const Eigen::Vector2d& p : *list) {
      const Eigen::Vector2i c = CellOf(p);
      lo = lo.cwiseMin(c);
      hi = hi.cwiseMax(c);
    }
  }
  RFS_RETURN_IF_ERROR(Reserve(lo, hi, options.max_cells));
  if (stamp_.size() != cells_.size()) stamp_.assign(cells_.size(), 0);
  if (++insertion_ == 0) {  // Wrapped: clear the stamps once.
    std::fill(stamp_.begin(), stamp_.end(), 0);
    insertion_ = 1;
  }
  const float hit_odds = Odds(options.hit_probability);
  const float miss_odds = Odds(options.miss_probability);
  for (const Eigen::Vector2d& p : hits) {
    const Eigen::Vector2i c = CellOf(p);
    Update(Index(c.x(), c.y()), hit_odds);
  }
  // Misses: every cell a ray crosses before its end cell (Amanatides and
  // Woo's traversal in cell units), for returns and for rays without one.
  const double inv = 1.0 / resolution_m_;
  const double ox = origin.x() * inv, oy = origin.y() * inv;
  for (const auto* list : {&hits, &misses}) {
    const bool to_hit = list == &hits;
    for (const Eigen::Vector2d& p : *list) {
      const double ex = p.x() * inv, ey = p.y() * inv;
      const double dx = ex - ox, dy = ey - oy;
      const double length = std::hypot(dx, dy);
      int ix = static_cast<int>(std::floor(ox));
      int iy = static_cast<int>(std::floor(oy));
      const int end_x = static_cast<int>(std::floor(ex));
      const int end_y = static_cast<int>(std::floor(ey));
      if (length <= 0) continue;
      const double cx = dx / length, cy = dy / length;
      constexpr double kInf = std::numeric_limits<double>::infinity();
      const int step_x = cx > 0 ? 1 : -1;
      const int step_y = cy > 0 ? 1 : -1;
      const double delta_x = cx != 0 ? 1.0 / std::abs(cx) : kInf;
      const double delta_y = cy != 0 ? 1.0 / std::abs(cy) : kInf;
      double next_x = cx > 0   ? (ix + 1 - ox) * delta_x
                      : cx < 0 ? (ox - ix) * delta_x
                               : kInf;
      double next_y = cy > 0   ? (iy + 1 - oy) * delta_y
                      : cy < 0 ? (oy - iy) * delta_y
                               : kInf;
      while (!(ix == end_x && iy == end_y)) {
        Update(Index(ix, iy), miss_odds);
        if (next_x < next_y) {
          if (next_x > length) break;
          ix += step_x;
          next_x += delta_x;
        } else {
          if (next_y > length) break;
          iy += step_y;
          next_y += delta_y;
        }
      }
      // A ray without a return frees its end cell too.
      if (!to_hit && ix == end_x && iy == end_y) {
        Update(Index(ix, iy), miss_odds);
      }
    }
  }
  return Status::Ok();
}

void ProbabilityGrid::Finish() { std::vector<uint32_t>().swap(stamp_); }

}  // namespace rfs::slam::internal
