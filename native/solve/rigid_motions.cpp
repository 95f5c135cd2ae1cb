#include "solve/rigid_motions.hpp"

#include "rod/frames.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/QR>
#include <algorithm>
#include <numeric>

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

using Row6 = Eigen::Matrix<double, 1, 6>;

// How the 6 motions (v, w length) move position coordinate c of a node at offset r from the centre.
Row6 position_row(const Eigen::Vector3d& r, int c, double length) {
  Row6 row = Row6::Zero();
  row[c] = 1.0;
  for (int k = 0; k < 3; ++k) row[3 + k] = Eigen::Vector3d(Eigen::Vector3d::Unit(k)).cross(r)[c] / length;
  return row;
}

// How they spin the material frame of an edge along unit tangent t.
Row6 angle_row(const Eigen::Vector3d& t, double length) {
  Row6 row = Row6::Zero();
  row.tail<3>() = t.transpose() / length;
  return row;
}

}  // namespace

FreeRigidMotions::FreeRigidMotions(const Model& model)
    : length_(std::max(model.rest_edge_length().sum(), 1e-300)) {
  const std::vector<int> piece = piece_of_node(model);
  const Eigen::MatrixX3d& x = model.rest_positions();
  const auto& fixed = model.fixed_dofs();
  for (int p = 0; p < model.num_nodes(); ++p) {
    if (piece[p] != p) continue;  // once per piece, at its root
    Piece out;
    for (int i = 0; i < model.num_nodes(); ++i)
      if (piece[i] == p) out.nodes.push_back(i);
    for (int e = 0; e < model.num_edges(); ++e)
      if (piece[model.edge_nodes()[e][0]] == p) out.edges.push_back(e);
    out.centre = Eigen::Vector3d::Zero();
    for (const int i : out.nodes) out.centre += x.row(i).transpose() / static_cast<double>(out.nodes.size());
    std::vector<Row6> rows;
    for (const int i : out.nodes)
      for (int c = 0; c < 3; ++c)
        if (fixed[3 * i + c]) rows.push_back(position_row(x.row(i).transpose() - out.centre, c, length_));
    for (const int e : out.edges) {
      if (!fixed[model.theta_dof(e)]) continue;
      const auto [a, b] = model.edge_nodes()[e];
      rows.push_back(angle_row((x.row(b) - x.row(a)).normalized().transpose(), length_));
    }
    Eigen::MatrixXd held(static_cast<Eigen::Index>(rows.size()), 6);
    for (size_t r = 0; r < rows.size(); ++r) held.row(static_cast<Eigen::Index>(r)) = rows[r];
    // The free motions: the null space of the held rows (all six where nothing is held).
    Eigen::FullPivLU<Eigen::MatrixXd> lu(held.rows() > 0 ? held : Eigen::MatrixXd::Zero(1, 6));
    lu.setThreshold(1e-9);
    const Eigen::MatrixXd free = lu.kernel();
    if (lu.rank() == 6) continue;
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(free);  // an orthonormal basis of it
    out.basis = qr.householderQ() * Eigen::MatrixXd::Identity(6, free.cols());
    count_ += static_cast<int>(out.basis.cols());
    pieces_.push_back(std::move(out));
  }
}

Eigen::MatrixXd FreeRigidMotions::fields(const Model& model, const State& state) const {
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(model.num_dofs(), count_);
  int column = 0;
  for (const Piece& piece : pieces_) {
    for (const int i : piece.nodes) {
      const Eigen::Vector3d r = state.q.segment<3>(3 * i) - piece.centre;
      for (int c = 0; c < 3; ++c)
        out.block(3 * i + c, column, 1, piece.basis.cols()) = position_row(r, c, length_) * piece.basis;
    }
    for (const int e : piece.edges) {
      const auto [a, b] = model.edge_nodes()[e];
      const Eigen::Vector3d t = (state.q.segment<3>(3 * b) - state.q.segment<3>(3 * a)).normalized();
      out.block(model.theta_dof(e), column, 1, piece.basis.cols()) = angle_row(t, length_) * piece.basis;
    }
    column += static_cast<int>(piece.basis.cols());
  }
  return out;
}

Eigen::VectorXd FreeRigidMotions::part_of(const Model& model, const Eigen::MatrixXd& fields,
                                          const Eigen::VectorXd& step) {
  const int rows = 3 * model.num_nodes();
  return fields.topRows(rows).colPivHouseholderQr().solve(step.head(rows));
}

namespace {

// exp of the twist (v, w) about the origin: x -> R x + V v (V from the SE(3) exponential).
struct Screw {
  Mat3 rotation, v_map;
};

Screw screw(const Vec3& w) {
  const double angle = w.norm();
  const Mat3 k = cross_matrix(w), k2 = k * k;
  if (angle < 1e-8) return {Mat3::Identity() + k + 0.5 * k2, Mat3::Identity() + 0.5 * k + k2 / 6};
  const double a2 = angle * angle;
  return {Mat3::Identity() + std::sin(angle) / angle * k + (1 - std::cos(angle)) / a2 * k2,
          Mat3::Identity() + (1 - std::cos(angle)) / a2 * k + (angle - std::sin(angle)) / (a2 * angle) * k2};
}

Vec3 edge_tangent(const Model& model, const Eigen::VectorXd& q, int e) {
  const auto [a, b] = model.edge_nodes()[e];
  return (q.segment<3>(3 * b) - q.segment<3>(3 * a)).normalized();
}

}  // namespace

Eigen::VectorXd FreeRigidMotions::moved(const Model& model, const State& from, const Eigen::VectorXd& q,
                                        const Eigen::VectorXd& coefficients, double alpha) const {
  Eigen::VectorXd out = q;
  int column = 0;
  for (const Piece& piece : pieces_) {
    const Eigen::Matrix<double, 6, 1> twist = alpha * piece.basis * coefficients.segment(column, piece.basis.cols());
    column += static_cast<int>(piece.basis.cols());
    const Screw m = screw(twist.tail<3>() / length_);
    const Vec3 shift = m.v_map * twist.head<3>();
    for (const int i : piece.nodes)
      out.segment<3>(3 * i) = piece.centre + m.rotation * (q.segment<3>(3 * i) - piece.centre) + shift;
    for (const int e : piece.edges) {
      const Vec3 d1 = from.ref_d1.row(e).transpose(), t_from = from.tangent.row(e).transpose();
      const Vec3 t_q = edge_tangent(model, q, e), t_out = edge_tangent(model, out, e);
      const Vec3 turned = m.rotation * parallel_transport(d1, t_from, t_q);
      out[model.theta_dof(e)] += signed_angle(parallel_transport(d1, t_from, t_out), turned, t_out);
    }
  }
  for (int d = 0; d < model.num_dofs(); ++d)
    if (model.fixed_dofs()[d]) out[d] = q[d];  // on the axis to round-off: kept exactly
  return out;
}

}  // namespace bendit
