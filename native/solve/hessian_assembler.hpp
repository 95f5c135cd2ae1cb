// Sparse symmetric assembly onto the free degrees of freedom, lower triangle only.
//
// The first pass records the sparsity pattern; later passes must add the same entries in
// the same order and write straight into the compressed value array (no allocation).
#pragma once
#include <Eigen/Sparse>
#include <vector>

namespace bendit {

class HessianAssembler {
 public:
  // free_index[d] = row of global dof d in the reduced system, or -1 if d is fixed.
  HessianAssembler(std::vector<int> free_index, int num_free);

  void begin();
  void add(int dof_i, int dof_j, double value) {
    const int i = free_index_[dof_i], j = free_index_[dof_j];
    if (i < 0 || j < 0) return;
    if (recording_) {
      pending_.emplace_back(std::max(i, j), std::min(i, j), 0.0);
      pending_values_.push_back(value);
    } else {
      values_[slots_[cursor_++]] += value;
    }
  }
  // Symmetric pair (i, j) and (j, i), added once to the lower triangle.
  void add_block(const int* dofs, int n, const double* h, int ld);
  void finish();

  const Eigen::SparseMatrix<double>& matrix() const { return matrix_; }
  int num_free() const { return num_free_; }
  const std::vector<int>& free_index() const { return free_index_; }

 private:
  std::vector<int> free_index_;
  int num_free_;
  bool recording_ = true;
  std::vector<Eigen::Triplet<double>> pending_;
  std::vector<double> pending_values_;
  std::vector<int> slots_;
  size_t cursor_ = 0;
  double* values_ = nullptr;
  Eigen::SparseMatrix<double> matrix_;
};

}  // namespace bendit
