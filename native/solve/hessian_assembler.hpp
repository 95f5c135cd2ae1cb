// Sparse symmetric assembly onto the free degrees of freedom, one triangle only (the lower
// one by default; the upper one is what Eigen's simplicial factorisations read without a copy).
//
// The first pass records the sparsity pattern; later passes must add the same entries in
// the same order and write straight into the compressed value array (no allocation).
#pragma once
#include <utility>
#include <Eigen/Sparse>
#include <algorithm>
#include <vector>

namespace bendit {

// Exact: the energy's Hessian. Convex: each term's positive semi-definite part (stretch with
// compressed edges' transverse term dropped, bending and twisting Gauss-Newton, cables without
// the curvature of their standoff arms), a descent model where the exact one is indefinite.
enum class HessianKind { Exact, Convex };

class HessianAssembler {
 public:
  enum class Triangle { Lower, Upper };
  // free_index[d] = row of global dof d in the reduced system, or -1 if d is fixed.
  HessianAssembler(std::vector<int> free_index, int num_free, Triangle triangle = Triangle::Lower);
  // values_ points into matrix_: copies and moves point into their own (Eigen 3.4's SparseMatrix
  // has no move constructor, so a move copies the buffer too).
  HessianAssembler(const HessianAssembler& other)
      : free_index_(other.free_index_), num_free_(other.num_free_), triangle_(other.triangle_),
        recording_(other.recording_), pending_(other.pending_), pending_values_(other.pending_values_),
        slots_(other.slots_), cursor_(other.cursor_), matrix_(other.matrix_) {
    values_ = other.values_ ? matrix_.valuePtr() : nullptr;
  }
  HessianAssembler(HessianAssembler&& other) noexcept
      : free_index_(std::move(other.free_index_)), num_free_(other.num_free_), triangle_(other.triangle_),
        recording_(other.recording_), pending_(std::move(other.pending_)),
        pending_values_(std::move(other.pending_values_)), slots_(std::move(other.slots_)),
        cursor_(other.cursor_), matrix_(std::move(other.matrix_)) {
    values_ = other.values_ ? matrix_.valuePtr() : nullptr;
  }
  HessianAssembler& operator=(const HessianAssembler&) = delete;
  HessianAssembler& operator=(HessianAssembler&&) = delete;

  void begin();
  void add(int dof_i, int dof_j, double value) {
    const int i = free_index_[dof_i], j = free_index_[dof_j];
    if (i < 0 || j < 0) return;
    add_free(i, j, value);
  }
  // Symmetric pair (i, j) and (j, i), added once to the lower triangle.
  void add_block(const int* dofs, int n, const double* h, int ld);
  void finish();

  const Eigen::SparseMatrix<double>& matrix() const { return matrix_; }
  int num_free() const { return num_free_; }
  const std::vector<int>& free_index() const { return free_index_; }
  Triangle triangle() const { return triangle_; }

 private:
  // (i, j) already mapped to free rows, both >= 0.
  void add_free(int i, int j, double value) {
    if (recording_) {
      const int hi = std::max(i, j), lo = std::min(i, j);
      if (triangle_ == Triangle::Lower) pending_.emplace_back(hi, lo, 0.0);
      else pending_.emplace_back(lo, hi, 0.0);
      pending_values_.push_back(value);
    } else {
      values_[slots_[cursor_++]] += value;
    }
  }

  std::vector<int> free_index_;
  int num_free_;
  Triangle triangle_;
  bool recording_ = true;
  std::vector<Eigen::Triplet<double>> pending_;
  std::vector<double> pending_values_;
  std::vector<int> slots_;
  size_t cursor_ = 0;
  double* values_ = nullptr;
  Eigen::SparseMatrix<double> matrix_;
};

}  // namespace bendit
