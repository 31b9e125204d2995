#include "observe/traction.hpp"

#include <stdexcept>
#include <string>

namespace cellspread {

template <int dim>
std::vector<double> tributary_areas(const Mesh<dim>& reference, const std::vector<typename Mesh<dim>::Face>& faces,
                                    SurfaceGeometry geometry) {
  check_surface_geometry<dim>(geometry);
  // Two Gauss points per direction integrate N_a |a| exactly: |a| is constant on a straight
  // segment (linear in r when revolved) and linear in each direction on a flat quad.
  constexpr int order = 2;
  std::vector<double> area(reference.nodes.size(), 0.0);
  for (const auto& face : faces) {
    const FaceCorners<dim> corners = face_corners<dim>(reference.nodes, face);
    for (int q = 0; q < face_point_count<dim>(order); ++q) {
      const FacePoint<dim> point = face_point<dim>(corners, order, q, geometry);
      const double length = point.area.norm();
      for (int a = 0; a < Mesh<dim>::nodes_per_face; ++a) area[face[a]] += point.shape[a] * length;
    }
  }
  return area;
}

template <int dim>
SurfaceTraction<dim> surface_traction(const BodyState<dim>& body, const std::vector<typename Mesh<dim>::Face>& faces,
                                      std::span<const Vec<dim>> forces, SurfaceGeometry geometry) {
  if (forces.size() != body.x.size()) {
    throw std::invalid_argument("surface_traction: " + std::to_string(forces.size()) + " forces for " +
                                std::to_string(body.x.size()) + " nodes of body " + body.name);
  }
  SurfaceTraction<dim> view;
  view.traction.assign(body.x.size(), Vec<dim>::Zero());
  view.displacement.resize(body.x.size());
  for (std::size_t i = 0; i < body.x.size(); ++i) view.displacement[i] = body.x[i] - body.reference.nodes[i];
  const std::vector<double> area = tributary_areas<dim>(body.reference, faces, geometry);
  for (const int node : face_set_nodes<dim>(faces)) {
    // A held component's load goes to the support (the rollers of the substrate's side), not
    // into the bulk: it is no traction.
    Vec<dim> f = forces[node];
    for (int d = 0; d < dim; ++d) {
      if (!body.fixed.empty() && (body.fixed[node] & (1u << d))) f[d] = 0.0;
    }
    if (area[node] > 0.0) view.traction[node] = f / area[node];
    view.net_force += f;
    view.strain_energy += 0.5 * f.dot(view.displacement[node]);
  }
  if (geometry == SurfaceGeometry::revolved) view.net_force[0] = 0.0;  // rings: radial forces cancel
  return view;
}

template std::vector<double> tributary_areas<2>(const Mesh<2>&, const std::vector<Mesh<2>::Face>&, SurfaceGeometry);
template std::vector<double> tributary_areas<3>(const Mesh<3>&, const std::vector<Mesh<3>::Face>&, SurfaceGeometry);
template SurfaceTraction<2> surface_traction<2>(const BodyState<2>&, const std::vector<Mesh<2>::Face>&,
                                                std::span<const Vec<2>>, SurfaceGeometry);
template SurfaceTraction<3> surface_traction<3>(const BodyState<3>&, const std::vector<Mesh<3>::Face>&,
                                                std::span<const Vec<3>>, SurfaceGeometry);

}  // namespace cellspread
