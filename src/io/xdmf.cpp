#include "granflow/io/xdmf.hpp"

#include <cstdio>
#include <stdexcept>
#include <utility>

namespace granflow::io {

namespace {
std::string number(double x) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", x);
    return buf;
}
} // namespace

XdmfSeries::XdmfSeries(h5::Group root, std::string h5_name, int dimension)
    : root_(std::move(root)), h5_name_(std::move(h5_name)), dimension_(dimension) {
    if (dimension_ != 2 && dimension_ != 3)
        throw std::invalid_argument("XDMF: dimension must be 2 or 3");
}

void XdmfSeries::lattice(const std::vector<std::vector<double>>& axes) {
    if (static_cast<int>(axes.size()) != dimension_)
        throw std::invalid_argument("XDMF: one coordinate axis per dimension");
    const std::uint64_t nx = axes[0].size(), ny = axes[1].size(),
                        nz = dimension_ == 3 ? axes[2].size() : 1;
    points_ = nx * ny * nz;
    std::vector<double> xyz;
    xyz.reserve(points_ * static_cast<std::uint64_t>(dimension_));
    for (std::uint64_t k = 0; k < nz; ++k)
        for (std::uint64_t j = 0; j < ny; ++j)
            for (std::uint64_t i = 0; i < nx; ++i) {
                xyz.push_back(axes[0][i]);
                xyz.push_back(axes[1][j]);
                if (dimension_ == 3) xyz.push_back(axes[2][k]);
            }
    auto g = root_.group("xdmf");
    g.write("points", xyz, {points_, static_cast<std::uint64_t>(dimension_)});
    auto id = [&](std::uint64_t i, std::uint64_t j, std::uint64_t k) {
        return static_cast<std::int64_t>((k * ny + j) * nx + i);
    };
    std::vector<std::int64_t> cells;
    const std::uint64_t cx = nx > 0 ? nx - 1 : 0, cy = ny > 0 ? ny - 1 : 0;
    const std::uint64_t cz = dimension_ == 3 ? (nz > 0 ? nz - 1 : 0) : 1;
    nodes_per_cell_ = dimension_ == 3 ? 8 : 4;
    cells_ = cx * cy * cz;
    cells.reserve(cells_ * nodes_per_cell_);
    for (std::uint64_t k = 0; k < cz; ++k)
        for (std::uint64_t j = 0; j < cy; ++j)
            for (std::uint64_t i = 0; i < cx; ++i)
                // Counter-clockwise, then the face above it (VTK's quad and hexahedron order).
                for (std::uint64_t layer = 0; layer < (dimension_ == 3 ? 2u : 1u); ++layer) {
                    cells.push_back(id(i, j, k + layer));
                    cells.push_back(id(i + 1, j, k + layer));
                    cells.push_back(id(i + 1, j + 1, k + layer));
                    cells.push_back(id(i, j + 1, k + layer));
                }
    g.write("cells", cells, {cells_, nodes_per_cell_});
    cell_type_ = dimension_ == 3 ? "Hexahedron" : "Quadrilateral";
}

void XdmfSeries::moving_points(const std::string& position, std::uint64_t count) {
    points_ = cells_ = count;
    nodes_per_cell_ = 1;
    std::vector<std::int64_t> vertices(count);
    for (std::uint64_t p = 0; p < count; ++p) vertices[p] = static_cast<std::int64_t>(p);
    root_.group("xdmf").write("cells", vertices, {count, 1});
    cell_type_ = "Polyvertex";
    position_ = position;
}

std::string XdmfSeries::item(const std::string& path, const std::vector<std::uint64_t>& dims,
                             bool integer) const {
    std::ostringstream s;
    s << "<DataItem Dimensions=\"";
    for (std::size_t k = 0; k < dims.size(); ++k) s << (k ? " " : "") << dims[k];
    s << "\" NumberType=\"" << (integer ? "Int" : "Float") << "\" Precision=\"8\" Format=\"HDF\">"
      << h5_name_ << ":" << path << "</DataItem>\n";
    return s.str();
}

void XdmfSeries::frame(double time, std::uint64_t frame,
                       const std::vector<XdmfAttribute>& attributes) {
    if (cell_type_.empty()) throw std::logic_error("XDMF: a frame before its mesh");
    const std::string here = "/xdmf/frame" + std::to_string(frame);
    auto g = root_.group(here);
    const auto d = static_cast<std::uint64_t>(dimension_);
    grids_ << "<Grid Name=\"frame" << frame << "\" GridType=\"Uniform\">\n<Time Value=\""
           << number(time) << "\"/>\n<Topology TopologyType=\"" << cell_type_
           << "\" NumberOfElements=\"" << cells_ << "\" NodesPerElement=\"" << nodes_per_cell_
           << "\">\n"
           << item("/xdmf/cells", {cells_, nodes_per_cell_}, true) << "</Topology>\n<Geometry "
           << "GeometryType=\"" << (dimension_ == 3 ? "XYZ" : "XY") << "\">\n";
    std::vector<XdmfAttribute> all = attributes;
    if (position_.empty()) {
        grids_ << item("/xdmf/points", {points_, d});
    } else {
        g.write_virtual("points", {points_, d}, {{position_, frame, 0}});
        grids_ << item(here + "/points", {points_, d});
        all.insert(all.begin(), XdmfAttribute{"position", {position_}, true});
    }
    grids_ << "</Geometry>\n";
    for (const auto& a : all) {
        std::vector<h5::VirtualPiece> pieces;
        for (std::size_t c = 0; c < a.sources.size(); ++c)
            pieces.push_back({a.sources[c], frame, a.vector ? c : 0});
        const std::vector<std::uint64_t> dims =
            a.vector ? std::vector<std::uint64_t>{points_, 3} : std::vector<std::uint64_t>{points_};
        g.write_virtual(a.name, dims, pieces);
        grids_ << "<Attribute Name=\"" << a.name << "\" AttributeType=\""
               << (a.vector ? "Vector" : "Scalar") << "\" Center=\"Node\">\n"
               << item(here + "/" + a.name, dims) << "</Attribute>\n";
    }
    grids_ << "</Grid>\n";
}

std::string XdmfSeries::text() const {
    return "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n<Domain>\n"
           "<Grid Name=\"" +
           std::string(position_.empty() ? "fields" : "particles") +
           "\" GridType=\"Collection\" CollectionType=\"Temporal\">\n" + grids_.str() +
           "</Grid>\n</Domain>\n</Xdmf>\n";
}

} // namespace granflow::io
