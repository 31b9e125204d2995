// NematicTerm, the output fields of the dipole and the order parameter (Fan & Li, Eq. 43-46):
// element means of the nematic stress and its dipole m (Eq. 43), the polarization p = m - R m0
// (Eq. 44) with the element rotation R, the orientation order cos(theta-bar) (Eq. 46), and the
// nodal h and s. Declared in cell/nematic_term.hpp.

#include "cell/nematic_term.hpp"

#include "cell/nematic_kernels.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>

namespace cellspread {

using namespace nematic_detail;

template <int dim>
std::vector<DipoleMoment<dim>> NematicTerm<dim>::element_dipoles(std::span<const Vec<dim>> x,
                                                                 std::span<const Vec<dim>> h,
                                                                 std::span<const Vec<dim>> s,
                                                                 std::vector<Tensor>* stresses) const {
  std::vector<DipoleMoment<dim>> dipoles(elements_.size());
  if (stresses) stresses->resize(elements_.size());
  const int count = element_count();
#pragma omp parallel for schedule(static) if (count > kParallelElements)
  for (int e = 0; e < count; ++e) {
    const auto& nodes = elements_[e];
    const NodalVectors corners_x = gather_corners<dim>(x, nodes);
    const NodalVectors corners_h = gather_corners<dim>(h, nodes);
    const NodalVectors corners_s = gather_corners<dim>(s, nodes);
    Tensor integral = Tensor::Zero();
    double volume = 0.0;
    for (int q = 0; q < Element::gauss_point_count; ++q) {
      const GaussGeometry<dim> g = gauss_geometry<dim>(corners_x, reference_gradients_[q]);
      integral += g.weighted_volume *
                  nematic_stress<dim>(corners_h * shape_values_[q], corners_s * shape_values_[q], constants_);
      volume += g.weighted_volume;
    }
    const Tensor mean = integral / volume;
    dipoles[e] = dipole_moment<dim>(mean);
    if (stresses) (*stresses)[e] = mean;
  }
  return dipoles;
}

template <int dim>
NematicElementFields<dim> NematicTerm<dim>::element_fields(const SystemState<dim>& state, NematicAxis axis) {
  const std::vector<Vec<dim>>& x = state.bodies[body_].x;
  molecular_field_into(x, h_);
  NematicElementFields<dim> fields;
  fields.dipole = element_dipoles(x, h_, molecular_, &fields.stress);
  fields.polarization.resize(elements_.size());
  fields.orientation_order.resize(elements_.size());
  for (int e = 0; e < element_count(); ++e) {
    const Tensor rotation = element_rotation(x, e);
    // The dipole is an axial vector: a proper rotation carries it like a vector in 3D and
    // leaves the out-of-plane component of plane strain unchanged.
    if constexpr (dim == 3) {
      fields.polarization[e] = fields.dipole[e] - rotation * initial_dipole_[e];
    } else {
      fields.polarization[e] = fields.dipole[e] - initial_dipole_[e];
    }
    Vec<dim> n = rotation * initial_axis_[e];
    if (axis == NematicAxis::current) {
      n = gather_corners<dim>(std::span<const Vec<dim>>(h_), elements_[e]).rowwise().mean();
    }
    fields.orientation_order[e] = orientation_order<dim>(fields.polarization[e], n);
  }
  return fields;
}

template <int dim>
typename NematicTerm<dim>::Tensor NematicTerm<dim>::element_rotation(std::span<const Vec<dim>> x, int element) const {
  const auto& nodes = elements_[element];
  const typename Element::NodalGradients centre_gradients = Element::reference_gradients(Vec<dim>::Zero());
  const NodalVectors corners_x0 = gather_corners<dim>(std::span<const Vec<dim>>(reference_nodes_), nodes);
  const Tensor reference_jacobian = Element::jacobian(corners_x0, centre_gradients);
  const Tensor current_jacobian = Element::jacobian(gather_corners<dim>(x, nodes), centre_gradients);
  const Tensor deformation_gradient = current_jacobian * reference_jacobian.inverse();
  const Eigen::JacobiSVD<Tensor> svd(deformation_gradient, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Tensor u = svd.matrixU();
  const Tensor v = svd.matrixV();
  if ((u * v.transpose()).determinant() < 0.0) u.col(dim - 1) *= -1.0;  // keep R proper
  return u * v.transpose();
}

template <int dim>
NematicNodalFields<dim> NematicTerm<dim>::nodal_fields(const SystemState<dim>& state) {
  molecular_field_into(state.bodies[body_].x, h_);
  return NematicNodalFields<dim>{h_, molecular_};
}

template class NematicTerm<2>;
template class NematicTerm<3>;

}  // namespace cellspread
