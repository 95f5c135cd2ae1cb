#include "solve/hessian_assembler.hpp"

#include <algorithm>
#include <stdexcept>

namespace bendit {

HessianAssembler::HessianAssembler(std::vector<int> free_index, int num_free, Triangle triangle)
    : free_index_(std::move(free_index)), num_free_(num_free), triangle_(triangle), matrix_(num_free, num_free) {}

void HessianAssembler::begin() {
  cursor_ = 0;
  if (recording_) {
    pending_.clear();
    pending_values_.clear();
    // Every free dof gets a diagonal entry, so regularisation never changes the pattern.
    for (int i = 0; i < num_free_; ++i) {
      pending_.emplace_back(i, i, 0.0);
      pending_values_.push_back(0.0);
    }
  } else {
    std::fill(values_, values_ + matrix_.nonZeros(), 0.0);
  }
}

void HessianAssembler::add_block(const int* dofs, int n, const double* h, int ld) {
  // Map the block's dofs once (same add order as add() entry by entry).
  constexpr int kStack = 32;
  int stack[kStack];
  std::vector<int> heap;
  int* rows = stack;
  if (n > kStack) {
    heap.resize(n);
    rows = heap.data();
  }
  for (int a = 0; a < n; ++a) rows[a] = free_index_[dofs[a]];
  if (!recording_) {
    // Replay: the slots of this block's free entries are consecutive in slots_.
    const int* slot = slots_.data() + cursor_;
    for (int a = 0; a < n; ++a) {
      if (rows[a] < 0) continue;
      for (int b = 0; b <= a; ++b)
        if (rows[b] >= 0) values_[*slot++] += h[a + b * ld];
    }
    cursor_ = static_cast<size_t>(slot - slots_.data());
    return;
  }
  for (int a = 0; a < n; ++a) {
    if (rows[a] < 0) continue;
    for (int b = 0; b <= a; ++b)
      if (rows[b] >= 0) add_free(rows[a], rows[b], h[a + b * ld]);
  }
}

void HessianAssembler::finish() {
  if (!recording_) {
    if (cursor_ != slots_.size()) throw std::logic_error("Hessian assembly order changed");
    return;
  }
  matrix_.setFromTriplets(pending_.begin(), pending_.end());
  matrix_.makeCompressed();
  values_ = matrix_.valuePtr();
  slots_.resize(pending_.size() - num_free_);
  const int* outer = matrix_.outerIndexPtr();
  const int* inner = matrix_.innerIndexPtr();
  for (size_t k = 0; k < pending_.size(); ++k) {
    const int row = pending_[k].row(), col = pending_[k].col();
    const int* pos = std::lower_bound(inner + outer[col], inner + outer[col + 1], row);
    const int slot = static_cast<int>(pos - inner);
    if (k >= static_cast<size_t>(num_free_)) slots_[k - num_free_] = slot;
    values_[slot] += pending_values_[k];
  }
  // Subsequent passes skip the diagonal seeding and replay only the recorded adds.
  recording_ = false;
  pending_.clear();
  pending_.shrink_to_fit();
  pending_values_.clear();
  pending_values_.shrink_to_fit();
}

}  // namespace bendit
