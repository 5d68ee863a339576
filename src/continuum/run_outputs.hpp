#pragma once
// The XDMF HyperSlab of one frame, shared by the periodic and the wall-bounded drivers' XDMF
// (the rest of their common output is ContinuumOutput, run_loop.hpp).

#include <cstdint>
#include <sstream>
#include <string>

namespace granflow::continuum {

// Frame `frame` of an HDF5 dataset [frames][ny][nx] in continuum.h5, as an XDMF DataItem.
inline std::string xdmf_frame(const std::string& path, std::int64_t frame, std::int64_t frames,
                              int ny, int nx) {
    std::ostringstream s;
    s << "<DataItem ItemType=\"HyperSlab\" Dimensions=\"1 " << ny << " " << nx
      << "\" Type=\"HyperSlab\">\n<DataItem Dimensions=\"3 3\" Format=\"XML\">" << frame
      << " 0 0 1 1 1 1 " << ny << " " << nx << "</DataItem>\n<DataItem Dimensions=\"" << frames
      << " " << ny << " " << nx << "\" NumberType=\"Float\" Precision=\"8\" "
      << "Format=\"HDF\">continuum.h5:" << path << "</DataItem>\n</DataItem>\n";
    return s.str();
}

} // namespace granflow::continuum
