#include "rdesign/core/frequency.h"

#include <cassert>
#include <cmath>

namespace rdesign {

std::vector<double> MakeFrequencyGrid(double min, double max, int count, GridSpacing spacing) {
  assert(count >= 2 && min < max && (spacing == GridSpacing::kLinear || min > 0.0));
  std::vector<double> grid(static_cast<size_t>(count));
  for (int i = 0; i < count; ++i) {
    const double t = static_cast<double>(i) / (count - 1);
    grid[i] = spacing == GridSpacing::kLog
                  ? std::exp(std::log(min) + t * (std::log(max) - std::log(min)))
                  : min + t * (max - min);
  }
  grid.front() = min;  // exact end points, free of exp/log rounding
  grid.back() = max;
  return grid;
}

std::vector<double> DenseLogGrid(const std::vector<double>& grid, int factor) {
  assert(!grid.empty() && grid.front() > 0.0 && factor >= 1);
  if (grid.size() == 1) return grid;
  const int count = static_cast<int>(grid.size() - 1) * factor + 1;
  return MakeFrequencyGrid(grid.front(), grid.back(), count, GridSpacing::kLog);
}

}  // namespace rdesign
