#include "cell/director_remap.hpp"

#include "fem/q1.hpp"

#include <vector>

namespace cellspread {

template <int dim>
void remap_director_after_rezone(NematicTerm<dim>& nematic, const Mesh<dim>& mesh, std::span<const Vec<dim>> x_old,
                                 std::span<const Vec<dim>> x_new) {
  using Element = Q1<dim>;
  using Tensor = typename Element::Tensor;
  const std::vector<Vec<dim>>& h = nematic.director();
  const typename Element::NodalGradients centre = Element::reference_gradients(Vec<dim>::Zero());
  std::vector<Tensor> gradient_sum(h.size(), Tensor::Zero());
  std::vector<double> volume_sum(h.size(), 0.0);
  for (const auto& element : mesh.elements) {
    typename Element::NodalVectors corners_x, corners_h;
    for (int a = 0; a < Element::node_count; ++a) {
      corners_x.col(a) = x_old[element[a]];
      corners_h.col(a) = h[element[a]];
    }
    const Tensor jacobian = Element::jacobian(corners_x, centre);
    const double volume = jacobian.determinant();
    if (!(volume > 0.0)) continue;  // an inverted element carries no gradient; the integrator reports it
    const Tensor grad_h = corners_h * (jacobian.inverse().transpose() * centre).transpose();  // dh_i/dx_j
    for (int a = 0; a < Element::node_count; ++a) {
      gradient_sum[element[a]] += volume * grad_h;
      volume_sum[element[a]] += volume;
    }
  }
  std::vector<Vec<dim>> remapped = h;
  for (std::size_t n = 0; n < h.size(); ++n) {
    const Vec<dim> move = x_new[n] - x_old[n];
    if (move.isZero(0.0) || volume_sum[n] <= 0.0) continue;
    remapped[n] += (gradient_sum[n] / volume_sum[n]) * move;
  }
  nematic.set_director(std::move(remapped));
}

template <int dim>
void NematicTerm<dim>::remap_after_rezone(const Mesh<dim>& mesh, std::span<const Vec<dim>> x_old,
                                          std::span<const Vec<dim>> x_new) {
  remap_director_after_rezone<dim>(*this, mesh, x_old, x_new);
}

template void NematicTerm<2>::remap_after_rezone(const Mesh<2>&, std::span<const Vec<2>>, std::span<const Vec<2>>);
template void NematicTerm<3>::remap_after_rezone(const Mesh<3>&, std::span<const Vec<3>>, std::span<const Vec<3>>);
template void remap_director_after_rezone<2>(NematicTerm<2>&, const Mesh<2>&, std::span<const Vec<2>>,
                                              std::span<const Vec<2>>);
template void remap_director_after_rezone<3>(NematicTerm<3>&, const Mesh<3>&, std::span<const Vec<3>>,
                                              std::span<const Vec<3>>);

}  // namespace cellspread
