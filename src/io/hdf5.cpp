#include "granflow/io/hdf5.hpp"

#include <hdf5.h>

#include <algorithm>
#include <sstream>

namespace granflow::h5 {

namespace {

struct Silence {
    Silence() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }
};
const Silence silence_hdf5_error_stack;

hid_t id_of(const std::shared_ptr<void>& p) {
    return *static_cast<hid_t*>(p.get());
}

std::shared_ptr<void> own(hid_t id, herr_t (*closer)(hid_t)) {
    return std::shared_ptr<void>(new hid_t(id), [closer](void* p) {
        auto* h = static_cast<hid_t*>(p);
        // A file closed with H5F_CLOSE_STRONG has closed its objects already.
        if (*h >= 0 && H5Iis_valid(*h) > 0) closer(*h);
        delete h;
    });
}

[[noreturn]] void fail(const std::string& file, const std::string& what) {
    throw Error(file + ": " + what);
}

hid_t check(hid_t id, const std::string& file, const std::string& what) {
    if (id < 0) fail(file, what);
    return id;
}

void check_status(herr_t status, const std::string& file, const std::string& what) {
    if (status < 0) fail(file, what);
}

std::vector<hsize_t> to_hsize(const Dims& d) {
    return {d.begin(), d.end()};
}

std::uint64_t product(const Dims& d) {
    std::uint64_t n = 1;
    for (auto x : d) n *= x;
    return n;
}

std::string join(const std::string& a, const std::string& b) {
    return a == "/" ? "/" + b : a + "/" + b;
}

} // namespace

File File::create(const std::string& filename) {
    File f;
    f.name_ = filename;
    // Closing the file closes every object still open in it (strong close degree): close()
    // then leaves a complete file on disk, whoever still holds a group or a series.
    const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
    H5Pset_fclose_degree(fapl, H5F_CLOSE_STRONG);
    const hid_t id = H5Fcreate(filename.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
    H5Pclose(fapl);
    f.id_ = own(check(id, filename, "cannot create HDF5 file"), H5Fclose);
    return f;
}

File File::open(const std::string& filename) {
    File f;
    f.name_ = filename;
    if (H5Fis_hdf5(filename.c_str()) <= 0) fail(filename, "not an HDF5 file (or unreadable)");
    hid_t id = check(H5Fopen(filename.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), filename,
                     "cannot open HDF5 file (corrupt or truncated?)");
    f.id_ = own(id, H5Fclose);
    return f;
}

Group File::root() const {
    Group g;
    g.file_ = name_;
    g.path_ = std::string(1, '/');
    g.id_ = own(check(H5Gopen2(id_of(id_), "/", H5P_DEFAULT), name_, "cannot open /"), H5Gclose);
    return g;
}

void File::flush() const {
    check_status(H5Fflush(id_of(id_), H5F_SCOPE_GLOBAL), name_, "flush failed");
}

void File::close() {
    if (!id_) return;
    auto* h = static_cast<hid_t*>(id_.get());
    const herr_t status = *h >= 0 && H5Iis_valid(*h) > 0 ? H5Fclose(*h) : 0;
    *h = -1;
    id_.reset();
    check_status(status, name_, "cannot close the file (is the disk full?)");
}

Group Group::group(const std::string& path) const {
    Group g;
    g.file_ = file_;
    g.path_ = join(path_, path);
    hid_t here = id_of(id_);
    if (H5Lexists(here, path.c_str(), H5P_DEFAULT) > 0) {
        g.id_ = own(
            check(H5Gopen2(here, path.c_str(), H5P_DEFAULT), file_, "cannot open group " + g.path_),
            H5Gclose);
        return g;
    }
    hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(lcpl, 1);
    hid_t id = H5Gcreate2(here, path.c_str(), lcpl, H5P_DEFAULT, H5P_DEFAULT);
    H5Pclose(lcpl);
    g.id_ = own(check(id, file_, "missing group " + g.path_), H5Gclose);
    return g;
}

bool Group::exists(const std::string& path) const {
    // Check each component, as H5Lexists requires.
    std::stringstream ss(path);
    std::string part, so_far;
    while (std::getline(ss, part, '/')) {
        if (part.empty()) continue;
        so_far = so_far.empty() ? part : so_far + "/" + part;
        if (H5Lexists(id_of(id_), so_far.c_str(), H5P_DEFAULT) <= 0) return false;
    }
    return true;
}

std::vector<std::string> Group::children() const {
    std::vector<std::string> names;
    H5Literate(
        id_of(id_), H5_INDEX_NAME, H5_ITER_INC, nullptr,
        [](hid_t, const char* name, const H5L_info_t*, void* data) -> herr_t {
            static_cast<std::vector<std::string>*>(data)->emplace_back(name);
            return 0;
        },
        &names);
    return names;
}

namespace {
void write_array(hid_t loc, const std::string& file, const std::string& path,
                 const std::string& name, const void* data, const Dims& dims, hid_t type) {
    auto hd = to_hsize(dims);
    hid_t space = dims.empty() ? H5Screate(H5S_SCALAR)
                               : H5Screate_simple(static_cast<int>(hd.size()), hd.data(), nullptr);
    hid_t ds = H5Dcreate2(loc, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Sclose(space);
    check(ds, file, "cannot create dataset " + join(path, name));
    herr_t st = H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
    H5Dclose(ds);
    check_status(st, file, "cannot write dataset " + join(path, name));
}
} // namespace

void Group::write(const std::string& name, const std::vector<double>& data,
                  const Dims& dims) const {
    if (product(dims) != data.size()) fail(file_, "shape mismatch writing " + name);
    write_array(id_of(id_), file_, path_, name, data.data(), dims, H5T_NATIVE_DOUBLE);
}

void Group::write(const std::string& name, const std::vector<std::int64_t>& data,
                  const Dims& dims) const {
    if (product(dims) != data.size()) fail(file_, "shape mismatch writing " + name);
    write_array(id_of(id_), file_, path_, name, data.data(), dims, H5T_NATIVE_INT64);
}

void Group::write(const std::string& name, const std::string& text) const {
    hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, text.empty() ? 1 : text.size());
    H5Tset_cset(type, H5T_CSET_UTF8);
    write_array(id_of(id_), file_, path_, name, text.empty() ? "" : text.data(), {}, type);
    H5Tclose(type);
}

Series Group::series(const std::string& name, const Dims& frame_dims, bool integer) const {
    std::vector<hsize_t> dims{0}, maxdims{H5S_UNLIMITED}, chunk{1};
    for (auto d : frame_dims) {
        dims.push_back(d);
        maxdims.push_back(d);
        chunk.push_back(d);
    }
    // Chunks of one frame, or of many frames for small (scalar) frames.
    if (product(frame_dims) < 1024)
        chunk[0] = 1024 / std::max<std::uint64_t>(1, product(frame_dims));
    hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), maxdims.data());
    hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl, static_cast<int>(chunk.size()), chunk.data());
    hid_t type = integer ? H5T_NATIVE_INT64 : H5T_NATIVE_DOUBLE;
    hid_t ds = H5Dcreate2(id_of(id_), name.c_str(), type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    H5Pclose(dcpl);
    H5Sclose(space);
    Series s;
    s.dataset_ = own(check(ds, file_, "cannot create dataset " + join(path_, name)), H5Dclose);
    s.frame_dims_ = frame_dims;
    s.integer_ = integer;
    s.name_ = file_ + ":" + join(path_, name);
    return s;
}

void Group::write_virtual(const std::string& name, const Dims& dims,
                          const std::vector<VirtualPiece>& pieces) const {
    const std::string where = join(path_, name);
    if (dims.empty() || dims.size() > 2) fail(file_, where + ": virtual datasets are 1-D or 2-D");
    const std::uint64_t rows = dims[0], columns = dims.size() == 2 ? dims[1] : 1;
    const auto vd = to_hsize(dims);
    hid_t vspace = H5Screate_simple(static_cast<int>(vd.size()), vd.data(), nullptr);
    hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    const double zero = 0.0;
    H5Pset_fill_value(dcpl, H5T_NATIVE_DOUBLE, &zero);
    auto release = [&] {
        H5Pclose(dcpl);
        H5Sclose(vspace);
    };
    for (const auto& p : pieces) {
        const std::string what = where + " from " + p.source;
        hid_t src = H5Dopen2(id_of(id_), p.source.c_str(), H5P_DEFAULT);
        if (src < 0) {
            release();
            fail(file_, "missing dataset " + p.source + " for " + where);
        }
        hid_t sspace = H5Dget_space(src);
        H5Dclose(src);
        const int rank = H5Sget_simple_extent_ndims(sspace);
        std::vector<hsize_t> sd(static_cast<std::size_t>(std::max(rank, 0)));
        H5Sget_simple_extent_dims(sspace, sd.data(), nullptr);
        std::uint64_t frame_elements = 1;
        for (std::size_t k = 1; k < sd.size(); ++k) frame_elements *= sd[k];
        const std::uint64_t width = frame_elements / std::max<std::uint64_t>(rows, 1);
        if (rank < 1 || p.frame >= sd[0] || width * rows != frame_elements ||
            p.column + width > columns) {
            H5Sclose(sspace);
            release();
            fail(file_, what + ": frame " + std::to_string(p.frame) + " does not fit");
        }
        std::vector<hsize_t> start(sd.size(), 0), count(sd);
        start[0] = p.frame;
        count[0] = 1;
        H5Sselect_hyperslab(sspace, H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
        std::vector<hsize_t> vstart{0}, vcount{rows};
        if (dims.size() == 2) {
            vstart.push_back(p.column);
            vcount.push_back(width);
        }
        H5Sselect_hyperslab(vspace, H5S_SELECT_SET, vstart.data(), nullptr, vcount.data(), nullptr);
        // "." is this file, wherever it is later moved or renamed to.
        const herr_t st = H5Pset_virtual(dcpl, vspace, ".", p.source.c_str(), sspace);
        H5Sclose(sspace);
        if (st < 0) {
            release();
            fail(file_, what + ": cannot map");
        }
    }
    H5Sselect_all(vspace);
    hid_t ds = H5Dcreate2(id_of(id_), name.c_str(), H5T_NATIVE_DOUBLE, vspace, H5P_DEFAULT, dcpl,
                          H5P_DEFAULT);
    release();
    check(ds, file_, "cannot create virtual dataset " + where);
    H5Dclose(ds);
}

namespace {
void append_frame(hid_t ds, const Dims& frame_dims, std::uint64_t& frames, const void* data,
                  hid_t type, const std::string& name) {
    std::vector<hsize_t> size{frames + 1}, start{frames}, count{1};
    for (auto d : frame_dims) {
        size.push_back(d);
        start.push_back(0);
        count.push_back(d);
    }
    if (H5Dset_extent(ds, size.data()) < 0) throw Error(name + ": cannot extend");
    hid_t file_space = H5Dget_space(ds);
    H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
    hid_t mem_space = H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr);
    herr_t st = H5Dwrite(ds, type, mem_space, file_space, H5P_DEFAULT, data);
    H5Sclose(mem_space);
    H5Sclose(file_space);
    if (st < 0) throw Error(name + ": cannot write frame");
    ++frames;
}
} // namespace

void Series::append(const double* frame) {
    if (integer_) throw Error(name_ + ": integer series given doubles");
    append_frame(id_of(dataset_), frame_dims_, frames_, frame, H5T_NATIVE_DOUBLE, name_);
}

void Series::append(const std::int64_t* frame) {
    if (!integer_) throw Error(name_ + ": double series given integers");
    append_frame(id_of(dataset_), frame_dims_, frames_, frame, H5T_NATIVE_INT64, name_);
}

namespace {
void write_attribute(hid_t loc, const std::string& file, const std::string& name, hid_t type,
                     const void* data, hsize_t count, bool scalar) {
    if (H5Aexists(loc, name.c_str()) > 0) H5Adelete(loc, name.c_str());
    hid_t space = scalar ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &count, nullptr);
    hid_t a = H5Acreate2(loc, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
    H5Sclose(space);
    check(a, file, "cannot create attribute " + name);
    herr_t st = H5Awrite(a, type, data);
    H5Aclose(a);
    check_status(st, file, "cannot write attribute " + name);
}
} // namespace

void Group::attribute(const std::string& name, double value) const {
    write_attribute(id_of(id_), file_, name, H5T_NATIVE_DOUBLE, &value, 1, true);
}

void Group::attribute(const std::string& name, std::int64_t value) const {
    write_attribute(id_of(id_), file_, name, H5T_NATIVE_INT64, &value, 1, true);
}

void Group::attribute(const std::string& name, const std::string& value) const {
    hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, value.empty() ? 1 : value.size());
    H5Tset_cset(type, H5T_CSET_UTF8);
    write_attribute(id_of(id_), file_, name, type, value.empty() ? "" : value.data(), 1, true);
    H5Tclose(type);
}

void Group::attribute(const std::string& name, const std::vector<std::int64_t>& value) const {
    write_attribute(id_of(id_), file_, name, H5T_NATIVE_INT64, value.data(), value.size(), false);
}

void Group::attribute(const std::string& name, const std::vector<std::string>& value) const {
    // Fixed-length strings, padded to the longest (H5MD's boundary attribute is read this way).
    std::size_t width = 1;
    for (const auto& s : value) width = std::max(width, s.size());
    std::string buffer(width * value.size(), '\0');
    for (std::size_t i = 0; i < value.size(); ++i)
        buffer.replace(i * width, value[i].size(), value[i]);
    hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, width);
    H5Tset_strpad(type, H5T_STR_NULLPAD);
    write_attribute(id_of(id_), file_, name, type, buffer.data(), value.size(), false);
    H5Tclose(type);
}

namespace {
template <class T>
std::vector<T> read_array(hid_t loc, const std::string& file, const std::string& path,
                          const std::string& name, Dims* dims, hid_t type) {
    hid_t ds = H5Dopen2(loc, name.c_str(), H5P_DEFAULT);
    check(ds, file, "missing dataset " + join(path, name));
    hid_t space = H5Dget_space(ds);
    int rank = H5Sget_simple_extent_ndims(space);
    std::vector<hsize_t> hd(static_cast<std::size_t>(std::max(rank, 0)));
    if (rank > 0) H5Sget_simple_extent_dims(space, hd.data(), nullptr);
    H5Sclose(space);
    Dims d(hd.begin(), hd.end());
    std::vector<T> out(product(d));
    herr_t st = out.empty() ? 0 : H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data());
    H5Dclose(ds);
    check_status(st, file, "cannot read dataset " + join(path, name) + " (corrupt?)");
    if (dims) *dims = d;
    return out;
}
} // namespace

std::vector<double> Group::read_doubles(const std::string& name, Dims* dims) const {
    return read_array<double>(id_of(id_), file_, path_, name, dims, H5T_NATIVE_DOUBLE);
}

std::vector<std::int64_t> Group::read_integers(const std::string& name, Dims* dims) const {
    return read_array<std::int64_t>(id_of(id_), file_, path_, name, dims, H5T_NATIVE_INT64);
}

std::string Group::read_string(const std::string& name) const {
    hid_t ds = check(H5Dopen2(id_of(id_), name.c_str(), H5P_DEFAULT), file_,
                     "missing dataset " + join(path_, name));
    // Read in the file's own string type: HDF5 does not convert between character sets.
    hid_t type = H5Dget_type(ds);
    if (H5Tget_class(type) != H5T_STRING || H5Tis_variable_str(type) > 0) {
        H5Tclose(type);
        H5Dclose(ds);
        fail(file_, join(path_, name) + " is not a fixed-length string");
    }
    std::string out(H5Tget_size(type), '\0');
    herr_t st = H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data());
    H5Tclose(type);
    H5Dclose(ds);
    check_status(st, file_, "cannot read " + join(path_, name));
    while (!out.empty() && out.back() == '\0') out.pop_back();
    return out;
}

bool Group::has_attribute(const std::string& name) const {
    return H5Aexists(id_of(id_), name.c_str()) > 0;
}

namespace {
template <class T>
T read_scalar_attribute(hid_t loc, const std::string& file, const std::string& path,
                        const std::string& name, hid_t type) {
    hid_t a = check(H5Aopen(loc, name.c_str(), H5P_DEFAULT), file,
                    "missing attribute " + join(path, name));
    T v{};
    herr_t st = H5Aread(a, type, &v);
    H5Aclose(a);
    check_status(st, file, "cannot read attribute " + name);
    return v;
}
} // namespace

double Group::attribute_double(const std::string& name) const {
    return read_scalar_attribute<double>(id_of(id_), file_, path_, name, H5T_NATIVE_DOUBLE);
}

std::int64_t Group::attribute_integer(const std::string& name) const {
    return read_scalar_attribute<std::int64_t>(id_of(id_), file_, path_, name, H5T_NATIVE_INT64);
}

std::string Group::attribute_string(const std::string& name) const {
    hid_t a = check(H5Aopen(id_of(id_), name.c_str(), H5P_DEFAULT), file_,
                    "missing attribute " + join(path_, name));
    hid_t type = H5Aget_type(a);
    if (H5Tget_class(type) != H5T_STRING || H5Tis_variable_str(type) > 0) {
        H5Tclose(type);
        H5Aclose(a);
        fail(file_, "attribute " + name + " is not a fixed-length string");
    }
    std::string out(H5Tget_size(type), '\0');
    herr_t st = H5Aread(a, type, out.data());
    H5Tclose(type);
    H5Aclose(a);
    check_status(st, file_, "cannot read attribute " + name);
    while (!out.empty() && out.back() == '\0') out.pop_back();
    return out;
}

} // namespace granflow::h5
