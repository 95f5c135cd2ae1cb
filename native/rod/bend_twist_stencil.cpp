#include "rod/bend_twist_stencil.hpp"

#include <cmath>

namespace bendit {
namespace {

// The curvature binormal kb = 2 te x tf / (1 + te.tf) has magnitude 2 tan(phi/2) for a
// turning angle phi. The strains scale it by sigma = phi / (2 tan(phi/2)), a function of the
// cosine c = te.tf alone, so that they measure the turning angle itself: d|kappa|/dphi is 1
// at every angle, and a sharp rest corner is as compliant as the wire it stands for (with
// 2 tan(phi/2) its Voronoi stretch was sec^4(psi/2) too stiff: 4x at 90 degrees, 16x at 120,
// a cantilever error of order h/L). Smooth wires change at O(phi^2): sigma = 1 - phi^2/12.
struct AngleScale {
  double sigma = 1, d1 = 1.0 / 6, d2 = -1.0 / 15;  // sigma and its first two c-derivatives
};

AngleScale angle_scale(double c, double sin_phi) {
  const double u = sin_phi * sin_phi / (1.0 + c);  // 1 - c without cancellation
  AngleScale a;
  if (u < 0.02) {  // series in u (closed forms cancel); error below 1e-12 here
    const double u2 = u * u, u3 = u2 * u, u4 = u3 * u, u5 = u4 * u;
    a.sigma = 1 - u / 6 - u2 / 30 - u3 / 105 - u4 / 315 - 4 * u5 / 3465;
    a.d1 = 1.0 / 6 + u / 15 + u2 / 35 + 4 * u3 / 315 + 4 * u4 / 693 + 8 * u5 / 3003;
    a.d2 = -(1.0 / 15 + 2 * u / 35 + 4 * u2 / 105 + 16 * u3 / 693 + 40 * u4 / 3003 + 16 * u5 / 2145);
    return a;
  }
  const double s = sin_phi, phi = std::atan2(s, c), s3 = s * s * s;
  a.sigma = phi * (1 + c) / (2 * s);
  a.d1 = s * (phi - s) / (2 * u * u * (1 + c));
  a.d2 = -(2 * c * c * c * phi + c * c * phi - 2 * c * phi + c * s3 - phi + 2 * s3) / (2 * s3 * u * u * (1 + c));
  return a;
}

struct Geometry {
  Vec3 e, f, te, tf, kb, m1e, m2e, m1f, m2f;
  double ne, nf, chi, cos_phi;
  AngleScale scale;
};

Geometry geometry(const StencilConfig& c) {
  Geometry g;
  g.e = c.x1 - c.x0;
  g.f = c.x2 - c.x1;
  g.ne = g.e.norm();
  g.nf = g.f.norm();
  g.te = g.e / g.ne;
  g.tf = g.f / g.nf;
  g.cos_phi = g.te.dot(g.tf);
  g.chi = 1.0 + g.cos_phi;
  const Vec3 cross = g.te.cross(g.tf);
  g.kb = 2.0 * cross / g.chi;  // curvature binormal
  g.scale = angle_scale(g.cos_phi, cross.norm());
  material_frame(c.d1e, c.d2e, c.theta_e, g.m1e, g.m2e);
  material_frame(c.d1f, c.d2f, c.theta_f, g.m1f, g.m2f);
  return g;
}

// d c / d e and d c / d f of the cosine c = te . tf.
Vec3 dcos_de(const Geometry& g) { return (g.tf - g.cos_phi * g.te) / g.ne; }
Vec3 dcos_df(const Geometry& g) { return (g.te - g.cos_phi * g.tf) / g.nf; }

// Its second derivatives in edge space (the e-e, e-f and f-f blocks).
void cos_hessian(const Geometry& g, Mat3& ee, Mat3& ef, Mat3& ff) {
  const Mat3 I = Mat3::Identity();
  const Mat3 pe = I - g.te * g.te.transpose(), pf = I - g.tf * g.tf.transpose();
  const Vec3 ge = g.tf - g.cos_phi * g.te, gf = g.te - g.cos_phi * g.tf;
  ee = -(g.te * ge.transpose() + ge * g.te.transpose() + g.cos_phi * pe) / (g.ne * g.ne);
  ff = -(g.tf * gf.transpose() + gf * g.tf.transpose() + g.cos_phi * pf) / (g.nf * g.nf);
  ef = pe * pf / (g.ne * g.nf);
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

// Hessian of one curvature component. `dt` is m2~ for kappa1, m1~ for kappa2 with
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
  kappa[0] = 0.5 * g.scale.sigma * g.kb.dot(g.m2e + g.m2f);
  kappa[1] = -0.5 * g.scale.sigma * g.kb.dot(g.m1e + g.m1f);
  twist = c.theta_f - c.theta_e + c.ref_twist;
}

namespace {

// The kinematics of the unscaled curvatures kb . m2~ and -kb . m1~ (Bergou's).
StencilKinematics binormal_kinematics(const Geometry& g, const StencilConfig& c, bool with_hessian) {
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

}  // namespace

StencilKinematics stencil_kinematics(const StencilConfig& c, bool with_hessian) {
  // kappa = sigma(c) k: d kappa = sigma dk + k sigma' dc, and
  // d2 kappa = sigma d2k + sigma' (dk dc^T + dc dk^T) + k (sigma'' dc dc^T + sigma' d2c).
  const Geometry g = geometry(c);
  StencilKinematics k = binormal_kinematics(g, c, with_hessian);
  const AngleScale& a = g.scale;
  Vec11 dc = Vec11::Zero();
  scatter_edge_gradient(dcos_de(g), dcos_df(g), dc);
  Mat11 d2c = Mat11::Zero();
  if (with_hessian) {
    Mat3 ee, ef, ff;
    cos_hessian(g, ee, ef, ff);
    scatter_edge_hessian(ee, ef, ff, d2c);
  }
  for (int i = 0; i < 2; ++i) {
    const double ki = k.kappa[i];
    const Vec11 dki = k.dkappa[i];
    k.kappa[i] = a.sigma * ki;
    k.dkappa[i] = a.sigma * dki + ki * a.d1 * dc;
    if (with_hessian)
      k.d2kappa[i] = a.sigma * k.d2kappa[i] + a.d1 * (dki * dc.transpose() + dc * dki.transpose()) +
                     ki * (a.d2 * dc * dc.transpose() + a.d1 * d2c);
  }
  return k;
}

namespace {

using Vec8 = Eigen::Matrix<double, 8, 1>;
using Mat8 = Eigen::Matrix<double, 8, 8>;

inline Mat3 sym_outer(const Vec3& a, const Vec3& b) {
  const Mat3 m = a * b.transpose();
  return m + m.transpose();
}

// Edge-space vector [d/de, d/df, d/dtheta_e, d/dtheta_f] to the 11 local variables.
inline void scatter_edge_vector(const Vec8& v, Vec11& out) {
  out.segment<3>(0) = -v.segment<3>(0);
  out.segment<3>(3) = v.segment<3>(0) - v.segment<3>(3);
  out.segment<3>(6) = v.segment<3>(3);
  out.segment<2>(9) = v.segment<2>(6);
}

}  // namespace

void stencil_energy_derivatives(const StencilConfig& c, const Eigen::Matrix3d& w, const Eigen::Vector3d& rest,
                                Vec11* gradient, Mat11* hessian, bool gauss_newton) {
  const Geometry g = geometry(c);
  const AngleScale& sc = g.scale;
  const double kb_m1e = g.kb.dot(g.m1e), kb_m1f = g.kb.dot(g.m1f);
  const double kb_m2e = g.kb.dot(g.m2e), kb_m2f = g.kb.dot(g.m2f);
  const double k1 = 0.5 * (kb_m2e + kb_m2f);  // Bergou's curvatures; the strains are sigma k
  const double k2 = -0.5 * (kb_m1e + kb_m1f);
  const double twist = c.theta_f - c.theta_e + c.ref_twist;
  const Vec3 tt = (g.te + g.tf) / g.chi;
  const Vec3 d1t = (g.m1e + g.m1f) / g.chi;
  const Vec3 d2t = (g.m2e + g.m2f) / g.chi;
  const double ine = 1.0 / g.ne, inf = 1.0 / g.nf;

  // Edge-space first derivatives of k1, k2, twist (columns) and of the cosine c.
  Eigen::Matrix<double, 8, 3> G;
  G.col(0) << (-k1 * tt + g.tf.cross(d2t)) * ine, (-k1 * tt - g.te.cross(d2t)) * inf, -0.5 * kb_m1e, -0.5 * kb_m1f;
  G.col(1) << (-k2 * tt - g.tf.cross(d1t)) * ine, (-k2 * tt + g.te.cross(d1t)) * inf, -0.5 * kb_m2e, -0.5 * kb_m2f;
  G.col(2) << 0.5 * ine * g.kb, 0.5 * inf * g.kb, -1.0, 1.0;
  Vec8 gc;
  gc << dcos_de(g), dcos_df(g), 0.0, 0.0;
  // The strains' derivatives: d(sigma k) = sigma dk + k sigma' dc.
  Eigen::Matrix<double, 8, 3> Gs = G;
  Gs.col(0) = sc.sigma * G.col(0) + k1 * sc.d1 * gc;
  Gs.col(1) = sc.sigma * G.col(1) + k2 * sc.d1 * gc;
  const Eigen::Vector3d strain(sc.sigma * k1, sc.sigma * k2, twist);
  const Eigen::Vector3d alpha = w * (strain - rest);  // dE/ds

  if (gradient) scatter_edge_vector(Gs * alpha, *gradient);
  if (!hessian) return;

  // Gauss-Newton part Gs W Gs^T; then sum_c alpha_c d2 s_c: Bergou's closed form
  // of sum beta_c d2 k_c with beta = (sigma alpha_1, sigma alpha_2, alpha_3), plus the scale's
  // sigma' (dK dc^T + dc dK^T) + (alpha_1 k1 + alpha_2 k2)(sigma'' dc dc^T + sigma' d2c).
  Mat8 h8 = Gs * w * Gs.transpose();
  if (!gauss_newton) {
    const Vec8 dK = alpha[0] * G.col(0) + alpha[1] * G.col(1);
    const double ak = alpha[0] * k1 + alpha[1] * k2;
    h8 += sc.d1 * (dK * gc.transpose() + gc * dK.transpose()) + ak * sc.d2 * gc * gc.transpose();
    Mat3 cee, cef, cff;
    cos_hessian(g, cee, cef, cff);
    h8.block<3, 3>(0, 0) += ak * sc.d1 * cee;
    h8.block<3, 3>(0, 3) += ak * sc.d1 * cef;
    h8.block<3, 3>(3, 0) += ak * sc.d1 * cef.transpose();
    h8.block<3, 3>(3, 3) += ak * sc.d1 * cff;
    const Eigen::Vector3d beta(sc.sigma * alpha[0], sc.sigma * alpha[1], alpha[2]);
    const double K = beta[0] * k1 + beta[1] * k2;
    const double a3 = beta[2];
    const Vec3 D = beta[0] * d2t - beta[1] * d1t;
    const Vec3 u = g.tf.cross(D), up = g.te.cross(D);
    const Vec3 ve = beta[0] * g.m2e - beta[1] * g.m1e;
    const Vec3 vf = beta[0] * g.m2f - beta[1] * g.m1f;
    const Vec3 ae = 0.25 * (ve - a3 * (g.te + tt));
    const Vec3 af = 0.25 * (vf - a3 * (g.tf + tt));
    const double kc = K / g.chi;
    const Mat3 I = Mat3::Identity();
    const Mat3 ee = (sym_outer(K * tt - u, tt) + sym_outer(g.kb, ae) - kc * (I - g.te * g.te.transpose())) * (ine * ine);
    const Mat3 ff = (sym_outer(K * tt + up, tt) + sym_outer(g.kb, af) - kc * (I - g.tf * g.tf.transpose())) * (inf * inf);
    const Mat3 ef = (-kc * (I + g.te * g.tf.transpose()) + (2 * K * tt - u - 0.5 * a3 * g.kb) * tt.transpose() +
                     tt * up.transpose() + cross_matrix(a3 / g.chi * g.te - D)) * (ine * inf);
    h8.block<3, 3>(0, 0) += ee;
    h8.block<3, 3>(0, 3) += ef;
    h8.block<3, 3>(3, 0) += ef.transpose();
    h8.block<3, 3>(3, 3) += ff;
    // Edge-angle terms: the curvatures' mixed derivatives, weighted.
    const auto edge_angle = [&](const Vec3& m, int col) {
      const double kb_m = g.kb.dot(m);
      const Vec3 de = (0.5 * kb_m * tt - g.tf.cross(m) / g.chi) * ine;
      const Vec3 df = (0.5 * kb_m * tt + g.te.cross(m) / g.chi) * inf;
      h8.block<3, 1>(0, col) += de;
      h8.block<3, 1>(3, col) += df;
      h8.block<1, 3>(col, 0) += de.transpose();
      h8.block<1, 3>(col, 3) += df.transpose();
    };
    edge_angle(beta[0] * g.m1e + beta[1] * g.m2e, 6);
    edge_angle(beta[0] * g.m1f + beta[1] * g.m2f, 7);
    h8(6, 6) += -0.5 * g.kb.dot(ve);
    h8(7, 7) += -0.5 * g.kb.dot(vf);
  }

  // Node space: H = C^T h8 C with e = x1 - x0, f = x2 - x1.
  Mat11& h = *hessian;
  const Mat3 E = h8.block<3, 3>(0, 0), F = h8.block<3, 3>(3, 3), X = h8.block<3, 3>(0, 3);
  const Mat3 Xt = X.transpose();
  h.block<3, 3>(0, 0) = E;
  h.block<3, 3>(0, 3) = X - E;
  h.block<3, 3>(0, 6) = -X;
  h.block<3, 3>(3, 0) = Xt - E;
  h.block<3, 3>(3, 3) = E - X - Xt + F;
  h.block<3, 3>(3, 6) = X - F;
  h.block<3, 3>(6, 0) = -Xt;
  h.block<3, 3>(6, 3) = Xt - F;
  h.block<3, 3>(6, 6) = F;
  for (int k = 0; k < 2; ++k) {
    const Vec3 a = h8.block<3, 1>(0, 6 + k), b = h8.block<3, 1>(3, 6 + k);
    h.block<3, 1>(0, 9 + k) = -a;
    h.block<3, 1>(3, 9 + k) = a - b;
    h.block<3, 1>(6, 9 + k) = b;
    h.block<1, 3>(9 + k, 0) = -a.transpose();
    h.block<1, 3>(9 + k, 3) = (a - b).transpose();
    h.block<1, 3>(9 + k, 6) = b.transpose();
  }
  h.block<2, 2>(9, 9) = h8.block<2, 2>(6, 6);
}

}  // namespace bendit
