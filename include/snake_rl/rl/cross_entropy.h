// The cross-entropy method's update, shared by the gait searches (wave, steer_wave): the next search
// distribution is the mean and the spread of the generation's best candidates.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <numeric>
#include <vector>

namespace snake_rl::rl
{
/// From one generation of candidates and their episode returns: `mean` = the mean of the `elites` best,
/// `spread` = their standard deviation per parameter, at least `min_spread` (a floor per parameter, so the
/// search never collapses to a point). 1 <= elites <= candidates.size() == returns.size().
template <typename Params>
void crossEntropyUpdate(const std::vector<Params>& candidates, const std::vector<double>& returns, int elites,
                        const Params& min_spread, Params* mean, Params* spread)
{
  std::vector<size_t> order(candidates.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return returns[a] > returns[b]; });
  Params m = Params::Zero(min_spread.size());
  for (int e = 0; e < elites; ++e)
    m += candidates[order[e]];
  m /= elites;
  Params var = Params::Zero(min_spread.size());
  for (int e = 0; e < elites; ++e)
    var += (candidates[order[e]] - m).cwiseAbs2();
  var /= elites;
  *mean = m;
  *spread = var.cwiseSqrt().cwiseMax(min_spread);
}

}  // namespace snake_rl::rl
