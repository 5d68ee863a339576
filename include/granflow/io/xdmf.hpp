#pragma once
// XDMF 3 descriptions of granflow's HDF5 outputs (continuum.xdmf, particles.xdmf), for ParaView's
// default reader (Xdmf3ReaderS), VisIt and meshio's TimeSeriesReader. meshio reads a DataItem as
// one whole HDF5 dataset and wants explicit points and cells, so the mesh is unstructured (points
// and cells under /xdmf of the HDF5 file) and each frame's attribute is an HDF5 virtual dataset
// over that frame of the output's own series: no field is stored twice.

#include "granflow/io/hdf5.hpp"

#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

namespace granflow::io {

// One attribute of a frame: a scalar (one source), or a vector from its d component sources
// (ux, uy, uz) or from one source whose frames are [N][d] (particle velocities). Sources are
// absolute dataset paths shaped [frames][...]. Vectors get three components, 0 beyond d, as
// XDMF's Vector type has.
struct XdmfAttribute {
    std::string name;
    std::vector<std::string> sources;
    bool vector = false;
};

class XdmfSeries {
  public:
    // `root`: the open, writable HDF5 file the XDMF describes; `h5_name`: its name beside the
    // XDMF file; `dimension`: 2 or 3.
    XdmfSeries(h5::Group root, std::string h5_name, int dimension);

    // A fixed lattice, the tensor product of each axis' coordinates (x first; points in the
    // order value[z][y][x] of the fields): quadrilaterals (2D) or hexahedra (3D) between
    // neighbours. A periodic box's wrap-around cells are left out (their points are not).
    void lattice(const std::vector<std::vector<double>>& axes);
    // Points that move: frame f's points are frame f of `position` ([frames][count][d]); each
    // point is a vertex cell. The positions are also an attribute "position", as meshio's
    // TimeSeriesReader takes the points of the first frame only.
    void moving_points(const std::string& position, std::uint64_t count);

    // Frame `frame` of the sources, at `time`.
    void frame(double time, std::uint64_t frame, const std::vector<XdmfAttribute>& attributes);

    // The XDMF text; write it beside the HDF5 file once that is complete.
    std::string text() const;

  private:
    std::string item(const std::string& path, const std::vector<std::uint64_t>& dims,
                     bool integer = false) const;

    h5::Group root_;
    std::string h5_name_;
    int dimension_;
    std::uint64_t points_ = 0, cells_ = 0, nodes_per_cell_ = 0;
    std::string cell_type_, position_;
    std::ostringstream grids_;
};

} // namespace granflow::io
