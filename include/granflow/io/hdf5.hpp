#pragma once
// Thin RAII layer over the HDF5 C API: the only file that includes hdf5.h is src/io/hdf5.cpp.
// Errors become granflow::h5::Error naming the file and the object.

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace granflow::h5 {

struct Error : std::runtime_error {
    using std::runtime_error::runtime_error;
};

using Dims = std::vector<std::uint64_t>;

class Group;

// One piece of a virtual dataset (Group::write_virtual): frame `frame` of the dataset `source`
// (an absolute path in the same file, shaped [frames][...]), laid row by row into the virtual
// dataset from column `column` on.
struct VirtualPiece {
    std::string source;
    std::uint64_t frame = 0;
    std::uint64_t column = 0;
};

// A dataset whose first dimension grows by one frame per append (chunked, unlimited).
class Series {
  public:
    Series() = default;
    void append(const double* frame);
    void append(const std::int64_t* frame);
    std::uint64_t frames() const { return frames_; }

  private:
    friend class Group;

    // One piece of a virtual dataset (Group::write_virtual): frame `frame` of the dataset `source`
    // (an absolute path in the same file, shaped [frames][...]), laid row by row into the virtual
    // dataset from column `column` on.
    struct VirtualPiece {
        std::string source;
        std::uint64_t frame = 0;
        std::uint64_t column = 0;
    };
    std::shared_ptr<void> dataset_;
    Dims frame_dims_;
    std::uint64_t frames_ = 0;
    bool integer_ = false;
    std::string name_;
};

class Group {
  public:
    // Opens the subgroup, creating it (and its parents) when missing and the file is writable.
    Group group(const std::string& path) const;
    bool exists(const std::string& path) const;
    std::vector<std::string> children() const;

    void write(const std::string& name, const std::vector<double>& data, const Dims& dims) const;
    void write(const std::string& name, const std::vector<std::int64_t>& data,
               const Dims& dims) const;
    void write(const std::string& name, const std::string& text) const;
    Series series(const std::string& name, const Dims& frame_dims, bool integer = false) const;
    // A dataset of doubles shaped `dims` ([rows] or [rows][columns]) that stores nothing itself:
    // its elements are frames of other datasets of this file (an HDF5 virtual dataset), so a
    // reader that wants one frame as a whole dataset (XDMF readers) gets it without a copy.
    // Elements no piece covers read as 0.
    void write_virtual(const std::string& name, const Dims& dims,
                       const std::vector<VirtualPiece>& pieces) const;

    void attribute(const std::string& name, double value) const;
    void attribute(const std::string& name, std::int64_t value) const;
    void attribute(const std::string& name, const std::string& value) const;
    void attribute(const std::string& name, const std::vector<std::int64_t>& value) const;
    void attribute(const std::string& name, const std::vector<std::string>& value) const;

    // Reading: the shape goes to `dims`.
    std::vector<double> read_doubles(const std::string& name, Dims* dims = nullptr) const;
    std::vector<std::int64_t> read_integers(const std::string& name, Dims* dims = nullptr) const;
    std::string read_string(const std::string& name) const;
    double attribute_double(const std::string& name) const;
    std::int64_t attribute_integer(const std::string& name) const;
    std::string attribute_string(const std::string& name) const;
    bool has_attribute(const std::string& name) const;

    const std::string& path() const { return path_; }

  private:
    friend class File;
    std::shared_ptr<void> id_;
    std::string file_;
    std::string path_;
};

class File {
  public:
    static File create(const std::string& filename); // truncates
    static File open(const std::string& filename);   // read-only
    Group root() const;
    void flush() const;
    void close();
    const std::string& name() const { return name_; }

  private:
    std::shared_ptr<void> id_;
    std::string name_;
};

} // namespace granflow::h5
