// Plain description of a wire character, as the Python layer builds it from a design spec.
// Rods are already resampled; locations are node indices of their rod. SI units.
#pragma once
#include <Eigen/Core>
#include <vector>

namespace bendit {

struct Material {
  double youngs_modulus = 2.09e11;  // Pa
  double shear_modulus = 8.0e10;    // Pa
  double yield_strength = 1.6e9;    // Pa
  double density = 7850;            // kg/m^3
  double radius = 0.0005;           // m
  double area() const { return 3.141592653589793 * radius * radius; }
  double bending_stiffness() const { return youngs_modulus * area() * radius * radius / 4; }
  double twisting_stiffness() const { return shear_modulus * area() * radius * radius / 2; }
  double stretching_stiffness() const { return youngs_modulus * area(); }
};

struct RodEnd {
  int rod = 0;
  bool at_end = false;  // false: the rod's first node, true: its last node
};

struct JointInput {
  RodEnd a, b;
};

enum class SupportType { Clamp, Pin };

struct SupportInput {
  int rod = 0;
  int node = 0;
  SupportType type = SupportType::Clamp;
};

// A point on the wire, optionally on a rigid standoff arm given in world coordinates
// in the rest shape (it turns with the material frame of an edge at that node).
struct WirePointInput {
  int rod = 0;
  int node = 0;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
};

// Cable route: attachment, then guides, towards the anchor (the anchor is per pose).
struct CableInput {
  std::vector<WirePointInput> points;
};

struct ModelInput {
  Material material;
  std::vector<Eigen::MatrixX3d> rods;
  std::vector<JointInput> joints;
  std::vector<SupportInput> supports;
  std::vector<CableInput> cables;
};

}  // namespace bendit
