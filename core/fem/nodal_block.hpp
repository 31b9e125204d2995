#pragma once
// The symmetric dim x dim block of one node in an operator that couples the node's components
// (the implicit kick's C + w_K K, solver/implicit_kick.hpp), held as two vectors so that the
// element passes gather it like forces: the diagonal (A_xx, A_yy[, A_zz]) and the off-diagonal
// entries, 3D (A_xy, A_xz, A_yz), 2D (A_xy, 0). The nodal-block preconditioner inverts
// M + k A_nodal per node instead of its diagonal alone: on the cell's cube-sphere shell and the
// substrate's rings the elements' axes are turned against x, y, z, so a node's grad-div block
// (sum_e w_e B_a B_a^T) has off-diagonal entries as large as its diagonal ones.

#include "mesh/mesh.hpp"

#include <Eigen/Core>

namespace cellspread {

/// The off-diagonal entries of b b^T in the layout above.
template <int dim>
Vec<dim> outer_off_diagonal(const Vec<dim>& b) {
  if constexpr (dim == 3) {
    return Vec<dim>(b[0] * b[1], b[0] * b[2], b[1] * b[2]);
  } else {
    return Vec<dim>(b[0] * b[1], 0.0);
  }
}

/// A symmetric nodal block: diagonal and off-diagonal entries as above.
template <int dim>
struct SymmetricBlock {
  Vec<dim> diagonal;
  Vec<dim> off;

  Eigen::Matrix<double, dim, dim> matrix() const {
    Eigen::Matrix<double, dim, dim> a = diagonal.asDiagonal();
    a(0, 1) = a(1, 0) = off[0];
    if constexpr (dim == 3) {
      a(0, 2) = a(2, 0) = off[1];
      a(1, 2) = a(2, 1) = off[2];
    }
    return a;
  }

  /// The block with the rows and columns of the components not in `free_mask` (bit d set:
  /// component d free) replaced by those of the identity: what the kick solves on a node with
  /// fixed components, so that the inverse leaves their residual (zero) at zero.
  SymmetricBlock restricted_to(unsigned free_mask) const {
    SymmetricBlock r = *this;
    const auto free = [&](int d) { return (free_mask >> d) & 1u; };
    for (int d = 0; d < dim; ++d) {
      if (!free(d)) r.diagonal[d] = 1.0;
    }
    if (!(free(0) && free(1))) r.off[0] = 0.0;
    if constexpr (dim == 3) {
      if (!(free(0) && free(2))) r.off[1] = 0.0;
      if (!(free(1) && free(2))) r.off[2] = 0.0;
    }
    return r;
  }

  /// The inverse of a symmetric positive definite block (adjugate over determinant; the
  /// kick's blocks are M + k A with A positive semidefinite and M > 0).
  SymmetricBlock inverse() const {
    SymmetricBlock inv;
    if constexpr (dim == 3) {
      const double a = diagonal[0], d = diagonal[1], f = diagonal[2];
      const double b = off[0], c = off[1], e = off[2];
      // [[a b c] [b d e] [c e f]]: cofactors of the symmetric matrix.
      const double A = d * f - e * e, B = c * e - b * f, C = b * e - c * d;
      const double D = a * f - c * c, E = b * c - a * e, F = a * d - b * b;
      const double scale = 1.0 / (a * A + b * B + c * C);
      inv.diagonal = scale * Vec<dim>(A, D, F);
      inv.off = scale * Vec<dim>(B, C, E);
    } else {
      const double a = diagonal[0], d = diagonal[1], b = off[0];
      const double scale = 1.0 / (a * d - b * b);
      inv.diagonal = scale * Vec<dim>(d, a);
      inv.off = Vec<dim>(-scale * b, 0.0);
    }
    return inv;
  }

  /// The block times r.
  Vec<dim> apply(const Vec<dim>& r) const {
    Vec<dim> z = diagonal.cwiseProduct(r);
    z[0] += off[0] * r[1];
    z[1] += off[0] * r[0];
    if constexpr (dim == 3) {
      z[0] += off[1] * r[2];
      z[2] += off[1] * r[0];
      z[1] += off[2] * r[2];
      z[2] += off[2] * r[1];
    }
    return z;
  }
};

}  // namespace cellspread
