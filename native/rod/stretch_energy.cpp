#include "rod/stretch_energy.hpp"

#include <algorithm>

namespace bendit {
namespace {

struct EdgeStrain {
  Vec3 t;
  double len, rest, eps;
};

EdgeStrain edge_strain(const Model& m, const State& s, int e) {
  const auto& n = m.edge_nodes()[e];
  const Vec3 d = s.q.segment<3>(3 * n[1]) - s.q.segment<3>(3 * n[0]);
  EdgeStrain r;
  r.len = d.norm();
  r.t = d / r.len;
  r.rest = m.rest_edge_length()[e];
  r.eps = r.len / r.rest - 1;
  return r;
}

}  // namespace

double stretch_energy(const Model& m, const State& s, const PoseParams& p) {
  double energy = 0;
  for (int e = 0; e < m.num_edges(); ++e) {
    const EdgeStrain es = edge_strain(m, s, e);
    energy += 0.5 * p.edge_stiffness(e, 0) * es.eps * es.eps * es.rest;
  }
  return energy;
}

void add_stretch_gradient(const Model& m, const State& s, const PoseParams& p, Eigen::VectorXd& g,
                          const std::vector<int>* only) {
  const int count = only ? static_cast<int>(only->size()) : m.num_edges();
  for (int i = 0; i < count; ++i) {
    const int e = only ? (*only)[i] : i;
    const EdgeStrain es = edge_strain(m, s, e);
    const Vec3 f = p.edge_stiffness(e, 0) * es.eps * es.t;  // dE/dx1
    const auto& n = m.edge_nodes()[e];
    g.segment<3>(3 * n[0]) -= f;
    g.segment<3>(3 * n[1]) += f;
  }
}

void add_stretch_hessian(const Model& m, const State& s, const PoseParams& p, HessianAssembler& h,
                         HessianKind kind) {
  for (int e = 0; e < m.num_edges(); ++e) {
    const EdgeStrain es = edge_strain(m, s, e);
    const double k = p.edge_stiffness(e, 0);
    // d2E/dx1^2 = k/rest t t^T + k eps/len (I - t t^T); a compressed edge's second term is < 0.
    const double eps = kind == HessianKind::Convex ? std::max(es.eps, 0.0) : es.eps;
    const Mat3 block = k / es.rest * es.t * es.t.transpose() +
                       k * eps / es.len * (Mat3::Identity() - es.t * es.t.transpose());
    const auto& n = m.edge_nodes()[e];
    Eigen::Matrix<double, 6, 6> local;
    local << block, -block, -block, block;
    const int dofs[6] = {3 * n[0], 3 * n[0] + 1, 3 * n[0] + 2, 3 * n[1], 3 * n[1] + 1, 3 * n[1] + 2};
    h.add_block(dofs, 6, local.data(), 6);
  }
}

void add_stretch_stiffness_jacobian(const Model& m, const State& s,
                                    std::vector<Eigen::Triplet<double>>& out, int column0) {
  for (int e = 0; e < m.num_edges(); ++e) {
    const EdgeStrain es = edge_strain(m, s, e);
    const Vec3 f = es.eps * es.t;
    const auto& n = m.edge_nodes()[e];
    for (int c = 0; c < 3; ++c) {
      out.emplace_back(3 * n[0] + c, column0 + 4 * e, -f[c]);
      out.emplace_back(3 * n[1] + c, column0 + 4 * e, f[c]);
    }
  }
}

}  // namespace bendit
