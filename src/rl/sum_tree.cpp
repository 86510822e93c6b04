// Sum and min segment trees for prioritized replay.
#include "snake_rl/rl/sum_tree.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "snake_rl/common/error.h"

namespace snake_rl
{
namespace rl
{
namespace
{
size_t nextPowerOfTwo(size_t n)
{
  size_t p = 1;
  while (p < n)
    p <<= 1U;
  return p;
}

void checkIndex(size_t i, size_t capacity, const char* who)
{
  if (i >= capacity)
    throw InvalidArgument(std::string(who) + ": index " + std::to_string(i) + " out of range, capacity " +
                          std::to_string(capacity));
}
}  // namespace

SumTree::SumTree(size_t capacity) : capacity_(capacity), leaf_count_(nextPowerOfTwo(capacity))
{
  if (capacity == 0)
    throw InvalidArgument("SumTree: capacity must be positive");
  nodes_.assign(2 * leaf_count_, 0.0);
}

void SumTree::update(size_t i, double p)
{
  checkIndex(i, capacity_, "SumTree::update");
  if (!(p >= 0.0) || !std::isfinite(p))
    throw InvalidArgument("SumTree::update: priority of leaf " + std::to_string(i) + " is " + std::to_string(p) +
                          ", must be finite and >= 0");
  size_t node = i + leaf_count_;
  nodes_[node] = p;
  for (node >>= 1U; node >= 1; node >>= 1U)
    nodes_[node] = nodes_[2 * node] + nodes_[2 * node + 1];
}

double SumTree::get(size_t i) const
{
  checkIndex(i, capacity_, "SumTree::get");
  return nodes_[i + leaf_count_];
}

size_t SumTree::find(double prefix_sum) const
{
  const double total = nodes_[1];
  if (!(total > 0.0))
    throw InvalidArgument("SumTree::find: the tree is empty (total 0)");
  if (!(prefix_sum >= 0.0 && prefix_sum <= total))
    throw InvalidArgument("SumTree::find: prefix sum " + std::to_string(prefix_sum) + " outside [0, " +
                          std::to_string(total) + "]");
  size_t node = 1;
  while (node < leaf_count_)
  {
    const size_t left = 2 * node;
    // Going right needs mass on the right: rounding can leave prefix_sum >= left while the right subtree is
    // empty (or the caller passed total itself); then the answer is the last positive leaf on the left.
    if (nodes_[left] > prefix_sum || nodes_[left + 1] <= 0.0)
    {
      node = left;
    }
    else
    {
      prefix_sum -= nodes_[left];
      node = left + 1;
    }
  }
  return node - leaf_count_;
}

std::vector<double> SumTree::leaves() const
{
  return std::vector<double>(nodes_.begin() + static_cast<std::ptrdiff_t>(leaf_count_),
                             nodes_.begin() + static_cast<std::ptrdiff_t>(leaf_count_ + capacity_));
}

void SumTree::setLeaves(const std::vector<double>& leaves)
{
  if (leaves.size() != capacity_)
    throw InvalidArgument("SumTree::setLeaves: " + std::to_string(leaves.size()) + " leaves, capacity " +
                          std::to_string(capacity_));
  for (size_t i = 0; i < capacity_; ++i)
    if (!(leaves[i] >= 0.0) || !std::isfinite(leaves[i]))
      throw InvalidArgument("SumTree::setLeaves: leaf " + std::to_string(i) + " is " + std::to_string(leaves[i]));
  std::fill(nodes_.begin(), nodes_.end(), 0.0);
  std::copy(leaves.begin(), leaves.end(), nodes_.begin() + static_cast<std::ptrdiff_t>(leaf_count_));
  // Bottom-up, each node as the sum of its children: the same values update() would have produced.
  for (size_t node = leaf_count_ - 1; node >= 1; --node)
    nodes_[node] = nodes_[2 * node] + nodes_[2 * node + 1];
}

void SumTree::clear()
{
  std::fill(nodes_.begin(), nodes_.end(), 0.0);
}

MinTree::MinTree(size_t capacity) : capacity_(capacity), leaf_count_(nextPowerOfTwo(capacity))
{
  if (capacity == 0)
    throw InvalidArgument("MinTree: capacity must be positive");
  nodes_.assign(2 * leaf_count_, std::numeric_limits<double>::infinity());
}

void MinTree::update(size_t i, double p)
{
  checkIndex(i, capacity_, "MinTree::update");
  if (std::isnan(p))
    throw InvalidArgument("MinTree::update: value of leaf " + std::to_string(i) + " is NaN");
  size_t node = i + leaf_count_;
  nodes_[node] = p;
  for (node >>= 1U; node >= 1; node >>= 1U)
    nodes_[node] = std::min(nodes_[2 * node], nodes_[2 * node + 1]);
}

double MinTree::get(size_t i) const
{
  checkIndex(i, capacity_, "MinTree::get");
  return nodes_[i + leaf_count_];
}

void MinTree::clear()
{
  std::fill(nodes_.begin(), nodes_.end(), std::numeric_limits<double>::infinity());
}

}  // namespace rl
}  // namespace snake_rl
