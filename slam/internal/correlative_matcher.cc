#include "slam/internal/correlative_matcher.h"

#include <algorithm>
#include <cmath>
#include <functional>

namespace rfs::slam::internal {
namespace {

constexpr float kSpan =
    ProbabilityGrid::kMaxProbability - ProbabilityGrid::kMinProbability;

uint8_t ToByte(float p) {
  const float v = (p - ProbabilityGrid::kMinProbability) * (255.0f / kSpan);
  return static_cast<uint8_t>(std::lround(std::clamp(v, 0.0f, 255.0f)));
}

// The scan rotated by each angle of the window and placed at the initial
// translation, as cells.
struct DiscreteScans {
  double angular_step = 0;
  int half_angles = 0;
  std::vector<std::vector<Eigen::Vector2i>> cells;  // Per angle.
};

DiscreteScans Discretize(const std::vector<Eigen::Vector2d>& points,
                         const Rigid2d& initial,
                         double resolution_m,
                         double angular_window_rad) {
  DiscreteScans d;
  d.angular_step = AngularStepRad(points, resolution_m);
  d.half_angles =
      d.angular_step > 0
          ? static_cast<int>(std::ceil(angular_window_rad / d.angular_step))
          : 0;
  const double inv = 1.0 / resolution_m;
  d.cells.resize(static_cast<size_t>(2 * d.half_angles + 1));
  for (int k = -d.half_angles; k <= d.half_angles; ++k) {
    const double theta = initial.theta() + k * d.angular_step;
    const double c = std::cos(theta), s = std::sin(theta);
    std::vector<Eigen::Vector2i>& out =
        d.cells[static_cast<size_t>(k + d.half_angles)];
    out.reserve(points.size());
    for (const Eigen::Vector2d& p : points) {
      const double x = c * p.x() - s * p.y() + initial.x();
      const double y = s * p.x() + c * p.y() + initial.y();
      out.emplace_back(static_cast<int>(std::floor(x * inv)),
                       static_cast<int>(std::floor(y * inv)));
    }
  }
  return d;
}

}  // namespace

double AngularStepRad(const std::vector<Eigen::Vector2d>& points,
                      double resolution_m) {
  double max_range = 0;
  for (const Eigen::Vector2d& p : points) {
    max_range = std::max(max_range, p.norm());
  }
  if (max_range <= resolution_m) return 0;
  constexpr double kSafetyMargin = 1.0 - 1e-3;
  return kSafetyMargin * std::acos(1.0 - resolution_m * resolution_m /
                                             (2.0 * max_range * max_range));
}

CorrelativeResult RealTimeCorrelativeMatch(
    const ProbabilityGrid& grid,
    const std::vector<Eigen::Vector2d>& points,
    const Rigid2d& initial,
    const RealTimeSearchOptions& options) {
  CorrelativeResult best;
  best.grid_T_base = initial;
  if (points.empty()) return best;
  const double res = grid.resolution_m();
  const DiscreteScans scans =
      Discretize(points, initial, res, options.angular_window_rad);
  const int m = static_cast<int>(std::ceil(options.linear_window_m / res));
  const double n = static_cast<double>(points.size());
  double best_weighted = -1;
  for (int k = -scans.half_angles; k <= scans.half_angles; ++k) {
    const std::vector<Eigen::Vector2i>& cells =
        scans.cells[static_cast<size_t>(k + scans.half_angles)];
    const double dtheta = k * scans.angular_step;
    for (int dy = -m; dy <= m; ++dy) {
      for (int dx = -m; dx <= m; ++dx) {
        double sum = 0;
        for (const Eigen::Vector2i& c : cells) {
          sum += grid.Probability(c.x() + dx, c.y() + dy);
        }
        ++best.evaluated;
        const double raw = sum / n;
        const double penalty =
            std::hypot(dx * res, dy * res) * options.translation_cost_weight +
            std::abs(dtheta) * options.rotation_cost_weight;
        const double weighted = raw * std::exp(-penalty * penalty);
        if (weighted > best_weighted) {
          best_weighted = weighted;
          best.raw_score = raw;
          best.score = weighted;
          best.grid_T_base = Rigid2d(initial.x() + dx * res,
                                     initial.y() + dy * res,
                                     initial.theta() + dtheta);
        }
      }
    }
  }
  return best;
}

PrecomputedGridStack::PrecomputedGridStack(const ProbabilityGrid& grid,
                                           int depth)
    : resolution_m_(grid.resolution_m()) {
  Level base;
  base.x0 = grid.x0();
  base.y0 = grid.y0();
  base.width = grid.width();
  base.height = grid.height();
  base.values.resize(static_cast<size_t>(base.width) * base.height);
  for (int y = 0; y < base.height; ++y) {
    for (int x = 0; x < base.width; ++x) {
      base.values[static_cast<size_t>(y) * base.width + x] =
          ToByte(grid.Probability(base.x0 + x, base.y0 + y));
    }
  }
  levels_.push_back(std::move(base));
  for (int h = 1; h < depth; ++h) {
    const int w = 1 << h, half = w / 2;
    const Level& below = levels_.back();
    Level l;
    l.x0 = grid.x0() - w + 1;
    l.y0 = grid.y0() - w + 1;
    l.width = grid.width() + w - 1;
    l.height = grid.height() + w - 1;
    l.values.resize(static_cast<size_t>(l.width) * l.height);
    const auto at = [&below](int ix, int iy) -> uint8_t {
      const int x = ix - below.x0, y = iy - below.y0;
      if (x < 0 || y < 0 || x >= below.width || y >= below.height) return 0;
      return below.values[static_cast<size_t>(y) * below.width + x];
    };
    for (int y = 0; y < l.height; ++y) {
      for (int x = 0; x < l.width; ++x) {
        const int ix = l.x0 + x, iy = l.y0 + y;
        l.values[static_cast<size_t>(y) * l.width + x] =
            std::max(std::max(at(ix, iy), at(ix + half, iy)),
                     std::max(at(ix, iy + half), at(ix + half, iy + half)));
      }
    }
    levels_.push_back(std::move(l));
  }
}

int64_t PrecomputedGridStack::bytes() const {
  int64_t b = 0;
  for (const Level& l : levels_) b += static_cast<int64_t>(l.values.size());
  return b;
}

std::optional<CorrelativeResult> BranchAndBoundMatch(
    const PrecomputedGridStack& stack,
    const std::vector<Eigen::Vector2d>& points,
    const Rigid2d& initial,
    const BranchAndBoundOptions& options) {
  if (points.empty() || stack.depth() < 1) return std::nullopt;
  const double res = stack.resolution_m();
  const DiscreteScans scans =
      Discretize(points, initial, res, options.angular_window_rad);
  const int wx = static_cast<int>(std::ceil(options.linear_window_m / res));
  const double n = static_cast<double>(points.size());
  struct Candidate {
    int angle = 0;  // Index into scans.cells.
    int x = 0, y = 0;
    double score = 0;
  };
  int64_t evaluated = 0;
  const auto score_at = [&](Candidate& c, int level) {
    const std::vector<Eigen::Vector2i>& cells =
        scans.cells[static_cast<size_t>(c.angle)];
    int64_t sum = 0;
    for (const Eigen::Vector2i& p : cells) {
      sum += stack.Value(level, p.x() + c.x, p.y() + c.y);
    }
    ++evaluated;
    c.score = ProbabilityGrid::kMinProbability +
              kSpan * static_cast<double>(sum) / (255.0 * n);
  };
  const auto by_score = [](const Candidate& a, const Candidate& b) {
    return a.score > b.score;
  };
  const int top = stack.depth() - 1;
  const int top_step = 1 << top;
  std::vector<Candidate> candidates;
  for (size_t a = 0; a < scans.cells.size(); ++a) {
    for (int y = -wx; y <= wx; y += top_step) {
      for (int x = -wx; x <= wx; x += top_step) {
        Candidate c{static_cast<int>(a), x, y, 0};
        score_at(c, top);
        candidates.push_back(c);
      }
    }
  }
  std::sort(candidates.begin(), candidates.end(), by_score);
  std::function<Candidate(std::vector<Candidate>&, int, double)> search =
      [&](std::vector<Candidate>& list, int level, double min_score) {
        Candidate best{-1, 0, 0, min_score};
        if (level == 0) {
          if (!list.empty() && list.front().score > min_score) {
            return list.front();
          }
          return best;
        }
        const int step = 1 << (level - 1);
        for (const Candidate& c : list) {
          if (c.score <= best.score) break;
          std::vector<Candidate> children;
          children.reserve(4);
          for (int dy : {0, step}) {
            if (c.y + dy > wx) continue;
            for (int dx : {0, step}) {
              if (c.x + dx > wx) continue;
              Candidate child{c.angle, c.x + dx, c.y + dy, 0};
              score_at(child, level - 1);
              children.push_back(child);
            }
          }
          std::sort(children.begin(), children.end(), by_score);
          const Candidate found = search(children, level - 1, best.score);
          if (found.angle >= 0 && found.score > best.score) best = found;
        }
        return best;
      };
  const Candidate best = search(candidates, top, options.min_score);
  if (best.angle < 0) return std::nullopt;
  CorrelativeResult r;
  const double dtheta = (best.angle - scans.half_angles) * scans.angular_step;
  r.grid_T_base = Rigid2d(initial.x() + best.x * res,
                          initial.y() + best.y * res,
                          initial.theta() + dtheta);
  r.score = best.score;
  r.raw_score = best.score;
  r.evaluated = evaluated;
  return r;
}

}  // namespace rfs::slam::internal
