// Segment trees over leaf priorities for proportional prioritized replay: SumTree (totals, prefix-sum search)
// and MinTree (the smallest priority, which gives the largest importance weight). Both use the implicit array
// layout of a complete binary tree with a power-of-two number of leaves: root at 1, children of i at 2i, 2i+1.
#pragma once

#include <cstddef>
#include <vector>

namespace snake_rl
{
class BinaryReader;
class BinaryWriter;

namespace rl
{
/// Sums of non-negative leaf values. Every internal node is recomputed as the sum of its two children (never
/// updated by deltas), so the tree is a pure function of its leaves: no drift over millions of updates, and
/// rebuilding from saved leaves restores it bit-exactly.
class SumTree
{
public:
  /// `capacity` leaves (rounded up internally to a power of two; the extra leaves stay 0). All leaves start at 0.
  explicit SumTree(size_t capacity);

  /// Sets leaf `i` to `p` (finite, >= 0) in O(log n). Throws InvalidArgument otherwise.
  void update(size_t i, double p);
  double get(size_t i) const;
  double total() const { return nodes_[1]; }

  /// The leaf whose cumulative range [sum(p[0..i-1]), sum(p[0..i])) holds `prefix_sum`, i.e. the smallest i with
  /// sum(p[0..i]) > prefix_sum. `prefix_sum` must lie in [0, total()]; total() itself (and rounding just below
  /// it) yields the last leaf with positive value, and a leaf of value 0 is never returned. Throws
  /// InvalidArgument when the tree is empty (total 0) or prefix_sum is out of range.
  size_t find(double prefix_sum) const;

  size_t capacity() const { return capacity_; }
  /// Leaves [0, capacity()), the state save() writes.
  std::vector<double> leaves() const;
  void setLeaves(const std::vector<double>& leaves);
  void clear();

private:
  size_t capacity_;
  size_t leaf_count_;          // power of two >= capacity
  std::vector<double> nodes_;  // (2 * leaf_count); nodes_[0] unused, leaves at [leaf_count, 2 * leaf_count)
};

/// Minimum over leaves; an unset leaf is +inf, so min() is the minimum of the leaves set so far.
class MinTree
{
public:
  explicit MinTree(size_t capacity);

  /// Sets leaf `i` to `p` (not NaN). Throws InvalidArgument otherwise.
  void update(size_t i, double p);
  double get(size_t i) const;
  /// +inf when no leaf was set.
  double min() const { return nodes_[1]; }

  size_t capacity() const { return capacity_; }
  void clear();

private:
  size_t capacity_;
  size_t leaf_count_;
  std::vector<double> nodes_;  // (2 * leaf_count)
};

}  // namespace rl
}  // namespace snake_rl
