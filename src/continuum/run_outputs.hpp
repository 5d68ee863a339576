#pragma once
// Pieces of a continuum run's output that the periodic and the wall-bounded drivers share:
// the energy-balance stop message, the XDMF HyperSlab of one frame, and the end of a run
// (summary into the file, file renamed into place, summary.json).

#include "granflow/io/hdf5.hpp"
#include "granflow/output.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <sstream>
#include <string>

namespace granflow::continuum {

// A residual of physics.md section 8's balance beyond continuum.max_energy_error means the
// filter is removing the energy of unresolved gradients.
inline std::string energy_balance_message(double tau, double residual, double limit) {
    char msg[320];
    std::snprintf(msg, sizeof msg,
                  "continuum: stopped at tau = %.6g: energy balance broken by %.3g "
                  "(continuum.max_energy_error = %.3g): the fields are not resolved on this grid "
                  "(refine it, or smooth the initial fields)",
                  tau, residual, limit);
    return msg;
}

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

// The summary goes into parameters/summary, the file is closed and renamed into place (on
// failure too: the frames written so far are complete and stay), `after_commit` writes what
// refers to it (XDMF), then summary.json. Returns the summary text.
inline std::string finish_outputs(h5::File& file, h5::Group& parameters, PendingFile& pending,
                                  const nlohmann::json& summary,
                                  const std::filesystem::path& out_dir,
                                  const std::function<void()>& after_commit) {
    parameters.write("summary", summary.dump(2));
    file.close();
    pending.commit();
    after_commit();
    const std::string text = summary.dump(2) + "\n";
    write_text_file(out_dir / "summary.json", text);
    return text;
}

} // namespace granflow::continuum
