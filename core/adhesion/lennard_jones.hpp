#pragma once
// Lennard-Jones adhesion of the coarse-grained contact model (Fan & Li, Sec. 2.2.1, Eq. 6-12)
// and its closed-form reduction to two parallel flat surfaces. SI units throughout:
// energies in J, lengths in m, particle densities in 1/m^3.
//
// Sign convention of the flat-gap law (FlatGapLaw): the normal traction T(g) is POSITIVE when
// ATTRACTIVE, i.e. when it pulls the two surfaces together. With this convention T = dU/dg,
// where U(g) is the interaction energy per unit area, and the stiffness dT/dg is positive
// (restoring) at the equilibrium gap.
//
// Derivation (two half-spaces, body 1 below z = 0 with n1 = +e_z, body 2 above z = g with
// n2 = -e_z). Eq. 9 integrated over the whole plane of surface 2, in polar coordinates
// (rho, theta) about the foot point, with s = sqrt(rho^2 + g^2), s12 . n1 = g:
//     F1 / a1 = beta1 beta2 n2 g Int_0^inf psi(s) 2 pi rho drho
//             = -e_z 2 pi beta1 beta2 g Int_g^inf s psi(s) ds.
// F1 points away from body 2 when the integral is positive, so the attractive traction is
//     T(g) = -2 pi beta1 beta2 g Int_g^inf s psi(s) ds
//          = (4 pi / 3) beta1 beta2 eps [ s0^6 / (4 g^3) - s0^12 / (60 g^9) ].
// The same T follows from the body-body energy of Eq. 7 for two half-spaces,
//     U(g) = beta1 beta2 Int_g^inf (D - g) Phi(D) dD,  Phi(D) = 2 pi Int_D^inf phi(r) r dr
//          = 2 pi eps [ s0^12 / (10 D^10) - s0^6 / (2 D^4) ],
//     U(g) = (4 pi / 3) beta1 beta2 eps [ s0^12 / (480 g^8) - s0^6 / (8 g^2) ],
// whose derivative dU/dg equals T(g) above: for flat half-spaces the surface-surface law of
// Eq. 9-11 is exact.

#include <Eigen/Core>

namespace cellspread {

/// The 12-6 Lennard-Jones pair potential of Eq. 6.
struct LennardJones {
  double epsilon;  ///< potential well depth, J
  double sigma0;   ///< equilibrium pair distance (minimum of phi), m
};

/// Eq. 6: phi(r) = eps (s0/r)^12 - 2 eps (s0/r)^6. r in m, returns J. Minimum -eps at r = s0.
double lj_potential(const LennardJones& lj, double r);

/// Eq. 11, the closed form of the Eq. 10 definition psi(s) = s^-3 Int_s^inf phi(r) r^2 dr:
///   psi(s) = (2/3) eps [ (1/6)(s0/s)^12 - (s0/s)^6 ].
/// s in m, returns J (phi in J times r^2 dr in m^3 over s^3 in m^3). psi(s0) = -(5/9) eps;
/// psi changes sign at s = 6^(-1/6) s0.
double psi(const LennardJones& lj, double s);

/// Derivative of Eq. 11: dpsi/ds = (4/3)(eps/s) [ 3 (s0/s)^6 - (s0/s)^12 ]. s in m, returns J/m.
double dpsi_ds(const LennardJones& lj, double s);

/// Eq. 9: force on surface element da1 of body 1 due to surface element da2 of body 2,
/// per unit area of each (N/m^4, i.e. N per m^2 of da1 per m^2 of da2):
///   dF1 / (da1 da2) = beta1 beta2 [(n2 (x) s12) . n1] psi(s) = beta1 beta2 n2 (s12 . n1) psi(s),
/// the dyad (a (x) b) . c = a (b . c) contracting its SECOND factor s12 with n1, so the force
/// acts along the other surface's normal n2. n1, n2: unit outward normals at s1, s2;
/// s12 = s2 - s1 (m), s = |s12|; beta1, beta2 in 1/m^3. psi is the 3D kernel of Eq. 11 whatever
/// dim is; dim = 2 only reuses the vector algebra (a plane-strain law needs its own kernel).
template <int dim>
Eigen::Matrix<double, dim, 1> surface_force_on_1(const Eigen::Matrix<double, dim, 1>& n1,
                                                 const Eigen::Matrix<double, dim, 1>& n2,
                                                 const Eigen::Matrix<double, dim, 1>& s12,
                                                 double beta1, double beta2,
                                                 const LennardJones& lj) {
  return (beta1 * beta2 * s12.dot(n1) * psi(lj, s12.norm())) * n2;
}

/// Eq. 12: force on surface element da2 of body 2 due to da1 of body 1, per unit area of each
/// (N/m^4):
///   dF2 / (da2 da1) = beta1 beta2 [(n1 (x) s21) . n2] psi(s) = beta1 beta2 n1 (s21 . n2) psi(s),
/// with s21 = -s12. Takes the same s12 = s2 - s1 (m) as surface_force_on_1 so that one pair
/// (s1, s2) is described once. For facing parallel surfaces (n2 = -n1) the two forces are
/// equal and opposite pointwise; in general their sum is psi(s) s12 x (n2 x n1) beta1 beta2,
/// which vanishes only when n1 and n2 are parallel.
template <int dim>
Eigen::Matrix<double, dim, 1> surface_force_on_2(const Eigen::Matrix<double, dim, 1>& n1,
                                                 const Eigen::Matrix<double, dim, 1>& n2,
                                                 const Eigen::Matrix<double, dim, 1>& s12,
                                                 double beta1, double beta2,
                                                 const LennardJones& lj) {
  return (beta1 * beta2 * (-s12).dot(n2) * psi(lj, s12.norm())) * n1;
}

/// Surface-surface law between two parallel flat surfaces (Eq. 9-11 integrated over a plane).
struct FlatGapLaw {
  double beta_1;    ///< particle density of body 1, 1/m^3
  double beta_2;    ///< particle density of body 2, 1/m^3
  LennardJones lj;  ///< pair potential between the particles of the two bodies
};

/// Normal traction at gap g (m), Pa, POSITIVE = ATTRACTIVE (from Eq. 9-11, see the file
/// comment): T(g) = -2 pi b1 b2 g Int_g^inf s psi(s) ds
///               = (4 pi/3) b1 b2 eps [ s0^6/(4 g^3) - s0^12/(60 g^9) ].
double flat_traction(const FlatGapLaw& law, double g);

/// Interaction energy per unit area at gap g (m), J/m^2, zero at infinite separation (Eq. 7 for
/// two half-spaces): U(g) = b1 b2 Int_g^inf (D - g) Phi(D) dD
///                        = (4 pi/3) b1 b2 eps [ s0^12/(480 g^8) - s0^6/(8 g^2) ], T = dU/dg.
double flat_energy(const FlatGapLaw& law, double g);

/// dT/dg at gap g (m), Pa/m: (4 pi/3) b1 b2 eps [ 3 s0^12/(20 g^10) - 3 s0^6/(4 g^4) ].
double flat_stiffness(const FlatGapLaw& law, double g);

/// Zero of T: g* = 15^(-1/6) s0, m.
double flat_equilibrium_gap(const FlatGapLaw& law);

/// Work to separate the surfaces from g* to infinity, J/m^2:
///   W = -U(g*) = (pi/8) 15^(1/3) b1 b2 eps s0^4.
double flat_adhesion_work(const FlatGapLaw& law);

/// Gap of the maximum attractive traction (zero of dT/dg beyond g*): 5^(-1/6) s0, m.
double flat_peak_traction_gap(const FlatGapLaw& law);

/// Maximum attractive traction, Pa: T(5^(-1/6) s0) = (2 pi/9) sqrt(5) b1 b2 eps s0^3.
double flat_peak_traction(const FlatGapLaw& law);

/// Stiffness at the equilibrium gap, Pa/m (positive: restoring):
///   dT/dg (g*) = 2 pi 15^(2/3) b1 b2 eps s0^2.
/// A face of lumped mass per unit area m_a (kg/m^2) held by it against a rigid partner is an
/// oscillator of angular frequency sqrt(k / m_a): central differences need dt < 2 sqrt(m_a / k).
double flat_stiffness_at_equilibrium(const FlatGapLaw& law);

}  // namespace cellspread
