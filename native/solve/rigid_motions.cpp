#include "solve/rigid_motions.hpp"

#include <Eigen/Geometry>
#include <Eigen/QR>
#include <numeric>
#include <vector>

namespace bendit {
namespace {

// Connected pieces: nodes joined by edges (joints share their node).
std::vector<int> piece_of_node(const Model& model) {
  std::vector<int> parent(model.num_nodes());
  std::iota(parent.begin(), parent.end(), 0);
  const auto root = [&parent](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (const auto& [a, b] : model.edge_nodes()) parent[root(a)] = root(b);
  std::vector<int> piece(model.num_nodes());
  for (int i = 0; i < model.num_nodes(); ++i) piece[i] = root(i);
  return piece;
}

// Rows: the fixed dofs of piece `p`; columns: how each of the 6 rigid motions moves them
// (rotations scaled by the wire's length, so that both kinds of column weigh alike).
Eigen::MatrixXd fixed_motions(const Model& model, const std::vector<int>& piece, int p, double length) {
  const Eigen::MatrixX3d& x = model.rest_positions();
  const auto& fixed = model.fixed_dofs();
  std::vector<Eigen::Matrix<double, 1, 6>> rows;
  for (int i = 0; i < model.num_nodes(); ++i) {
    if (piece[i] != p) continue;
    for (int c = 0; c < 3; ++c) {
      if (!fixed[3 * i + c]) continue;
      Eigen::Matrix<double, 1, 6> row = Eigen::Matrix<double, 1, 6>::Zero();
      row[c] = 1.0;
      const Eigen::Vector3d xi = x.row(i).transpose();
      for (int k = 0; k < 3; ++k)  // (e_k x x_i)_c
        row[3 + k] = Eigen::Vector3d(Eigen::Vector3d::Unit(k)).cross(xi)[c] / length;
      rows.push_back(row);
    }
  }
  for (int e = 0; e < model.num_edges(); ++e) {
    const auto [a, b] = model.edge_nodes()[e];
    if (piece[a] != p || !fixed[model.theta_dof(e)]) continue;
    // A rigid turn w spins each material frame about its edge by w . t.
    const Eigen::Vector3d t = (x.row(b) - x.row(a)).normalized();
    Eigen::Matrix<double, 1, 6> row = Eigen::Matrix<double, 1, 6>::Zero();
    row.tail<3>() = t.transpose();
    rows.push_back(row);
  }
  Eigen::MatrixXd m(static_cast<Eigen::Index>(rows.size()), 6);
  for (size_t r = 0; r < rows.size(); ++r) m.row(static_cast<Eigen::Index>(r)) = rows[r];
  return m;
}

}  // namespace

bool admits_rigid_motion(const Model& model) {
  const std::vector<int> piece = piece_of_node(model);
  const double length = std::max(model.rest_edge_length().sum(), 1e-300);
  for (int p = 0; p < model.num_nodes(); ++p) {
    if (piece[p] != p) continue;  // once per piece, at its root
    const Eigen::MatrixXd m = fixed_motions(model, piece, p, length);
    if (m.rows() < 6) return true;
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(m);
    qr.setThreshold(1e-9);
    if (qr.rank() < 6) return true;
  }
  return false;
}

}  // namespace bendit
