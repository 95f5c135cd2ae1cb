#include "rod/bend_twist_stencil.hpp"

namespace bendit {
namespace {

struct Geometry {
  Vec3 e, f, te, tf, kb, m1e, m2e, m1f, m2f;
  double ne, nf, chi;
};

Geometry geometry(const StencilConfig& c) {
  Geometry g;
  g.e = c.x1 - c.x0;
  g.f = c.x2 - c.x1;
  g.ne = g.e.norm();
  g.nf = g.f.norm();
  g.te = g.e / g.ne;
  g.tf = g.f / g.nf;
  g.chi = 1.0 + g.te.dot(g.tf);
  g.kb = 2.0 * g.te.cross(g.tf) / g.chi;  // curvature binormal
  material_frame(c.d1e, c.d2e, c.theta_e, g.m1e, g.m2e);
  material_frame(c.d1f, c.d2f, c.theta_f, g.m1f, g.m2f);
  return g;
}

// Scatter d/de and d/df (3-vectors) into node gradients of the 11-vector.
void scatter_edge_gradient(const Vec3& de, const Vec3& df, Vec11& out) {
  out.segment<3>(0) = -de;
  out.segment<3>(3) = de - df;
  out.segment<3>(6) = df;
}

// Scatter edge-space second derivatives into node space: H_nodes = C^T H_edges C.
void scatter_edge_hessian(const Mat3& ee, const Mat3& ef, const Mat3& ff, Mat11& h) {
  const Mat3 fe = ef.transpose();
  h.block<3, 3>(0, 0) += ee;
  h.block<3, 3>(0, 3) += -ee + ef;
  h.block<3, 3>(0, 6) += -ef;
  h.block<3, 3>(3, 0) += -ee + fe;
  h.block<3, 3>(3, 3) += ee - ef - fe + ff;
  h.block<3, 3>(3, 6) += ef - ff;
  h.block<3, 3>(6, 0) += -fe;
  h.block<3, 3>(6, 3) += fe - ff;
  h.block<3, 3>(6, 6) += ff;
}

// Mixed second derivatives edge x angle into node x angle (column `col`).
void scatter_edge_angle(const Vec3& de, const Vec3& df, int col, Mat11& h) {
  Vec11 v = Vec11::Zero();
  scatter_edge_gradient(de, df, v);
  h.col(col).head<9>() += v.head<9>();
  h.row(col).head<9>() += v.head<9>().transpose();
}

// Hessian of one curvature component. `d_other` is m2~ for kappa1, m1~ for kappa2 with
// sign s = +1 for kappa1, -1 for kappa2 (kappa1 = kb.m2~, kappa2 = -kb.m1~).
Mat11 curvature_hessian(const Geometry& g, double kappa, const Vec3& tt, const Vec3& dt,
                        const Vec3& de_vec, const Vec3& df_vec, double s) {
  const Mat3 I = Mat3::Identity();
  const Mat3 tt_tt = tt * tt.transpose();
  const Mat3 tf_dt_tt = g.tf.cross(dt) * tt.transpose();
  const Mat3 te_dt_tt = g.te.cross(dt) * tt.transpose();
  const double ne2 = g.ne * g.ne, nf2 = g.nf * g.nf;
  const Mat3 kb_de = g.kb * de_vec.transpose();
  const Mat3 kb_df = g.kb * df_vec.transpose();

  const Mat3 ee = (2 * kappa * tt_tt - s * (tf_dt_tt + tf_dt_tt.transpose())) / ne2 -
                  kappa / (g.chi * ne2) * (I - g.te * g.te.transpose()) +
                  s / (4 * ne2) * (kb_de + kb_de.transpose());
  const Mat3 ff = (2 * kappa * tt_tt + s * (te_dt_tt + te_dt_tt.transpose())) / nf2 -
                  kappa / (g.chi * nf2) * (I - g.tf * g.tf.transpose()) +
                  s / (4 * nf2) * (kb_df + kb_df.transpose());
  const Mat3 ef = -kappa / (g.chi * g.ne * g.nf) * (I + g.te * g.tf.transpose()) +
                  (2 * kappa * tt_tt - s * tf_dt_tt + s * te_dt_tt.transpose() -
                   s * cross_matrix(dt)) / (g.ne * g.nf);
  Mat11 h = Mat11::Zero();
  scatter_edge_hessian(ee, ef, ff, h);
  return h;
}

}  // namespace

void stencil_strains(const StencilConfig& c, Eigen::Vector2d& kappa, double& twist) {
  const Geometry g = geometry(c);
  kappa[0] = 0.5 * g.kb.dot(g.m2e + g.m2f);
  kappa[1] = -0.5 * g.kb.dot(g.m1e + g.m1f);
  twist = c.theta_f - c.theta_e + c.ref_twist;
}

StencilKinematics stencil_kinematics(const StencilConfig& c, bool with_hessian) {
  const Geometry g = geometry(c);
  StencilKinematics k;
  k.kappa[0] = 0.5 * g.kb.dot(g.m2e + g.m2f);
  k.kappa[1] = -0.5 * g.kb.dot(g.m1e + g.m1f);
  k.twist = c.theta_f - c.theta_e + c.ref_twist;

  const Vec3 tt = (g.te + g.tf) / g.chi;
  const Vec3 d1t = (g.m1e + g.m1f) / g.chi;
  const Vec3 d2t = (g.m2e + g.m2f) / g.chi;

  // First derivatives with respect to the edges and the angles.
  const Vec3 dk1_de = (-k.kappa[0] * tt + g.tf.cross(d2t)) / g.ne;
  const Vec3 dk1_df = (-k.kappa[0] * tt - g.te.cross(d2t)) / g.nf;
  const Vec3 dk2_de = (-k.kappa[1] * tt - g.tf.cross(d1t)) / g.ne;
  const Vec3 dk2_df = (-k.kappa[1] * tt + g.te.cross(d1t)) / g.nf;
  for (auto& v : k.dkappa) v.setZero();
  scatter_edge_gradient(dk1_de, dk1_df, k.dkappa[0]);
  scatter_edge_gradient(dk2_de, dk2_df, k.dkappa[1]);
  k.dkappa[0][9] = -0.5 * g.kb.dot(g.m1e);
  k.dkappa[0][10] = -0.5 * g.kb.dot(g.m1f);
  k.dkappa[1][9] = -0.5 * g.kb.dot(g.m2e);
  k.dkappa[1][10] = -0.5 * g.kb.dot(g.m2f);

  k.dtwist.setZero();
  scatter_edge_gradient(0.5 * g.kb / g.ne, 0.5 * g.kb / g.nf, k.dtwist);
  k.dtwist[9] = -1;
  k.dtwist[10] = 1;
  if (!with_hessian) return k;

  k.d2kappa[0] = curvature_hessian(g, k.kappa[0], tt, d2t, g.m2e, g.m2f, +1);
  k.d2kappa[1] = curvature_hessian(g, k.kappa[1], tt, d1t, g.m1e, g.m1f, -1);

  // Angle-angle and edge-angle terms.
  k.d2kappa[0](9, 9) = -0.5 * g.kb.dot(g.m2e);
  k.d2kappa[0](10, 10) = -0.5 * g.kb.dot(g.m2f);
  k.d2kappa[1](9, 9) = 0.5 * g.kb.dot(g.m1e);
  k.d2kappa[1](10, 10) = 0.5 * g.kb.dot(g.m1f);
  const auto edge_angle = [&](const Vec3& m, double kb_m) {
    const Vec3 de = (0.5 * kb_m * tt - g.tf.cross(m) / g.chi) / g.ne;
    const Vec3 df = (0.5 * kb_m * tt + g.te.cross(m) / g.chi) / g.nf;
    return std::make_pair(de, df);
  };
  {
    auto [de, df] = edge_angle(g.m1e, g.kb.dot(g.m1e));
    scatter_edge_angle(de, df, 9, k.d2kappa[0]);
    std::tie(de, df) = edge_angle(g.m1f, g.kb.dot(g.m1f));
    scatter_edge_angle(de, df, 10, k.d2kappa[0]);
    std::tie(de, df) = edge_angle(g.m2e, g.kb.dot(g.m2e));
    scatter_edge_angle(de, df, 9, k.d2kappa[1]);
    std::tie(de, df) = edge_angle(g.m2f, g.kb.dot(g.m2f));
    scatter_edge_angle(de, df, 10, k.d2kappa[1]);
  }

  // Reference twist Hessian.
  const Mat3 ee = -0.25 / (g.ne * g.ne) *
                  (g.kb * (g.te + tt).transpose() + (g.te + tt) * g.kb.transpose());
  const Mat3 ff = -0.25 / (g.nf * g.nf) *
                  (g.kb * (g.tf + tt).transpose() + (g.tf + tt) * g.kb.transpose());
  const Mat3 ef = 0.5 / (g.ne * g.nf) * (2.0 / g.chi * cross_matrix(g.te) - g.kb * tt.transpose());
  k.d2twist.setZero();
  scatter_edge_hessian(ee, ef, ff, k.d2twist);
  return k;
}

}  // namespace bendit
