#include "io/xdmf.hpp"

#include "io/atomic_file.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <system_error>

namespace cellspread::io {

namespace {

std::string escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += c;
    }
  }
  return out;
}

/// Shortest text that reads back as exactly `value`.
std::string number(double value) {
  char buffer[64];
  const auto [end, error] = std::to_chars(buffer, buffer + sizeof buffer, value);
  if (error != std::errc()) throw std::runtime_error("cannot format number for XDMF");
  return std::string(buffer, end);
}

std::string default_attribute_type(int components) {
  switch (components) {
    case 1: return "Scalar";
    case 2:
    case 3: return "Vector";
    case 6: return "Tensor6";
    case 9: return "Tensor";
    default: return "Matrix";
  }
}

[[noreturn]] void invalid(const std::string& where, const std::string& what) {
  throw std::runtime_error("XDMF index: " + where + ": " + what);
}

void validate(const std::string& h5_file_name, const std::vector<XdmfSnapshot>& snapshots) {
  if (h5_file_name.empty()) invalid("file", "empty HDF5 file name");
  for (std::size_t s = 0; s < snapshots.size(); ++s) {
    const XdmfSnapshot& snapshot = snapshots[s];
    const std::string where = "snapshot " + std::to_string(s);
    if (!std::isfinite(snapshot.time)) invalid(where, "time is not finite");
    for (const XdmfBody& body : snapshot.bodies) {
      const std::string at = where + " body '" + body.name + "'";
      if (body.name.empty()) invalid(where, "body without a name");
      if (body.dim != 2 && body.dim != 3) invalid(at, "dim must be 2 or 3");
      if (body.space_dim != 0 && body.space_dim != body.dim && body.space_dim != 3) {
        invalid(at, "space_dim must be 0, dim or 3");
      }
      if (body.node_count < 0 || body.element_count < 0) invalid(at, "negative count");
      if (body.coordinates_dataset.empty()) invalid(at, "no coordinates dataset");
      if (body.topology_dataset.empty()) invalid(at, "no topology dataset");
      for (const XdmfField& field : body.fields) {
        const std::string in = at + " field '" + field.name + "'";
        if (field.name.empty()) invalid(at, "field without a name");
        if (field.components < 1) invalid(in, "components must be >= 1");
        if (field.dataset.empty()) invalid(in, "no dataset");
      }
    }
  }
}

void data_item(std::string& out, const std::string& indent, const std::string& dimensions,
               const std::string& number_type, int precision, const std::string& h5_file_name,
               const std::string& dataset) {
  out += indent + "<DataItem Dimensions=\"" + dimensions + "\" NumberType=\"" +
         escape(number_type) + "\" Precision=\"" + std::to_string(precision) +
         "\" Format=\"HDF\">" + escape(h5_file_name) + ":" + escape(dataset) + "</DataItem>\n";
}

}  // namespace

std::string xdmf_document(const std::string& h5_file_name,
                          const std::vector<XdmfSnapshot>& snapshots) {
  validate(h5_file_name, snapshots);
  std::string out;
  out += "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n";
  out += "<Xdmf Version=\"3.0\" xmlns:xi=\"http://www.w3.org/2001/XInclude\">\n";
  out += "  <Domain>\n";
  out += "    <Grid Name=\"TimeSeries\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (std::size_t s = 0; s < snapshots.size(); ++s) {
    const XdmfSnapshot& snapshot = snapshots[s];
    const std::string time = number(snapshot.time);
    char name[32];
    std::snprintf(name, sizeof name, "snapshot_%06zu", s);
    out += "      <Grid Name=\"" + std::string(name) +
           "\" GridType=\"Collection\" CollectionType=\"Spatial\">\n";
    out += "        <Time Value=\"" + time + "\"/>\n";
    for (const XdmfBody& body : snapshot.bodies) {
      const std::string nodes = std::to_string(body.node_count);
      const std::string elements = std::to_string(body.element_count);
      const int per_element = 1 << body.dim;
      out += "        <Grid Name=\"" + escape(body.name) + "\" GridType=\"Uniform\">\n";
      out += "          <Time Value=\"" + time + "\"/>\n";
      out += std::string("          <Topology TopologyType=\"") +
             (body.dim == 2 ? "Quadrilateral" : "Hexahedron") + "\" NumberOfElements=\"" +
             elements + "\">\n";
      data_item(out, "            ", elements + " " + std::to_string(per_element), "Int", 8,
                h5_file_name, body.topology_dataset);
      out += "          </Topology>\n";
      const int space_dim = body.space_dim == 0 ? body.dim : body.space_dim;
      out += std::string("          <Geometry GeometryType=\"") + (space_dim == 2 ? "XY" : "XYZ") +
             "\">\n";
      data_item(out, "            ", nodes + " " + std::to_string(space_dim), "Float", 8,
                h5_file_name, body.coordinates_dataset);
      out += "          </Geometry>\n";
      for (const XdmfField& field : body.fields) {
        const std::string rows = field.on_nodes ? nodes : elements;
        const std::string dimensions =
            field.components == 1 ? rows : rows + " " + std::to_string(field.components);
        const std::string type = default_attribute_type(field.components);
        out += "          <Attribute Name=\"" + escape(field.name) + "\" AttributeType=\"" +
               escape(type) + "\" Center=\"" + (field.on_nodes ? "Node" : "Cell") + "\">\n";
        data_item(out, "            ", dimensions, "Float", 8, h5_file_name, field.dataset);
        out += "          </Attribute>\n";
      }
      out += "        </Grid>\n";
    }
    out += "      </Grid>\n";
  }
  out += "    </Grid>\n";
  out += "  </Domain>\n";
  out += "</Xdmf>\n";
  return out;
}

void write_xdmf(const std::filesystem::path& xdmf_path, const std::string& h5_file_name,
                const std::vector<XdmfSnapshot>& snapshots) {
  std::string document;
  try {
    document = xdmf_document(h5_file_name, snapshots);
  } catch (const std::runtime_error& error) {
    throw std::runtime_error(xdmf_path.string() + ": " + error.what());
  }
  write_file_atomically(xdmf_path, document);
}

}  // namespace cellspread::io
