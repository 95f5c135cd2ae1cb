// The closed-form stencil derivatives against an independent oracle: second-order dual
// numbers through the exact time-parallel chart (frames transported from this configuration),
// with the curvatures scaled to measure the turning angle, phi / (2 tan(phi/2)).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "rod/bend_twist_stencil.hpp"
#include "rod/dual2.hpp"

namespace bendit {
namespace {

using D = Dual2<11>;

struct Oracle {
  D kappa1, kappa2, twist;
};

Oracle exact_chart(const StencilConfig& c) {
  Vec3T<D> x0, x1, x2;
  for (int i = 0; i < 3; ++i) {
    x0[i] = D::variable(c.x0[i], i);
    x1[i] = D::variable(c.x1[i], 3 + i);
    x2[i] = D::variable(c.x2[i], 6 + i);
  }
  const D th_e = D::variable(c.theta_e, 9), th_f = D::variable(c.theta_f, 10);
  const Vec3 te0 = (c.x1 - c.x0).normalized(), tf0 = (c.x2 - c.x1).normalized();
  Vec3T<D> e = x1 - x0, f = x2 - x1;
  const Vec3T<D> te = e / sqrt(e.dot(e)), tf = f / sqrt(f.dot(f));
  const Vec3T<D> d1e = parallel_transport(Vec3T<D>(c.d1e.cast<D>()), Vec3T<D>(te0.cast<D>()), te);
  const Vec3T<D> d1f = parallel_transport(Vec3T<D>(c.d1f.cast<D>()), Vec3T<D>(tf0.cast<D>()), tf);
  const Vec3T<D> d2e = te.cross(d1e), d2f = tf.cross(d1f);
  Vec3T<D> m1e, m2e, m1f, m2f;
  material_frame(d1e, d2e, th_e, m1e, m2e);
  material_frame(d1f, d2f, th_f, m1f, m2f);
  const Vec3T<D> cross = te.cross(tf);
  const D cos_phi = te.dot(tf), sin_phi = sqrt(cross.dot(cross));
  const Vec3T<D> kb = D(2.0) * cross / (D(1.0) + cos_phi);
  const D sigma = atan2(sin_phi, cos_phi) * (D(1.0) + cos_phi) / (D(2.0) * sin_phi);
  Oracle o;
  o.kappa1 = D(0.5) * sigma * kb.dot(m2e + m2f);
  o.kappa2 = D(-0.5) * sigma * kb.dot(m1e + m1f);
  const D phi = signed_angle(Vec3T<D>(parallel_transport(d1e, te, tf)), d1f, tf);
  const double phi0 = signed_angle(Vec3(parallel_transport(c.d1e, te0, tf0)), c.d1f, tf0);
  o.twist = th_f - th_e + D(c.ref_twist) + phi - D(phi0);
  return o;
}

// `bend` scales the second edge's sideways part: 1 turns the stencil by up to about 60
// degrees, 0.05 by a few (the scale's series branch, 1 - cos(phi) < 0.02).
StencilConfig random_stencil(unsigned seed, double bend = 1.0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  StencilConfig c;
  c.x0 = Vec3(u(rng), u(rng), u(rng)) * 0.3;
  const Vec3 e(1 + 0.3 * u(rng), 0.5 * u(rng), 0.5 * u(rng));
  c.x1 = c.x0 + e;
  const Vec3 f(0.8 + 0.3 * u(rng), 0.9 * u(rng), 0.9 * u(rng));
  const Vec3 along = f.dot(e.normalized()) * e.normalized();
  c.x2 = c.x1 + along + bend * (f - along);
  const Vec3 te = (c.x1 - c.x0).normalized(), tf = (c.x2 - c.x1).normalized();
  c.d1e = any_normal(te);
  c.d2e = te.cross(c.d1e);
  c.d1f = Eigen::AngleAxisd(u(rng) * 3, tf) * any_normal(tf);
  c.d2f = tf.cross(c.d1f);
  c.theta_e = u(rng);
  c.theta_f = u(rng);
  c.ref_twist = u(rng);
  return c;
}

TEST(BendTwistStencil, GradientsAndHessiansMatchExactChartOracle) {
  for (unsigned trial = 0; trial < 40; ++trial) {
    const unsigned seed = 1 + trial % 20;
    const StencilConfig c = random_stencil(seed, trial < 20 ? 1.0 : 0.05);
    const StencilKinematics k = stencil_kinematics(c, true);
    const Oracle o = exact_chart(c);
    EXPECT_NEAR(k.kappa[0], o.kappa1.v, 1e-12);
    EXPECT_NEAR(k.kappa[1], o.kappa2.v, 1e-12);
    EXPECT_NEAR(k.twist, o.twist.v, 1e-12);
    EXPECT_LT((k.dkappa[0] - o.kappa1.g).norm(), 1e-10) << "seed " << seed;
    EXPECT_LT((k.dkappa[1] - o.kappa2.g).norm(), 1e-10) << "seed " << seed;
    EXPECT_LT((k.dtwist - o.twist.g).norm(), 1e-10) << "seed " << seed;
    EXPECT_LT((k.d2kappa[0] - o.kappa1.h).norm(), 1e-9 * (1 + o.kappa1.h.norm())) << "seed " << seed
        << "\n" << (k.d2kappa[0] - o.kappa1.h);
    EXPECT_LT((k.d2kappa[1] - o.kappa2.h).norm(), 1e-9 * (1 + o.kappa2.h.norm())) << "seed " << seed
        << "\n" << (k.d2kappa[1] - o.kappa2.h);
    EXPECT_LT((k.d2twist - o.twist.h).norm(), 1e-9 * (1 + o.twist.h.norm())) << "seed " << seed
        << "\n" << (k.d2twist - o.twist.h);
  }
}

}  // namespace
}  // namespace bendit
