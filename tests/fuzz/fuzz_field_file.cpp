// libFuzzer harness for the field-file reader (analysis/field_file.hpp), the one reader of
// particles.h5 and continuum.h5 frames: the input chooses the kind of file, the shapes of
// every dataset (frames, grid, fewer frames in one field than in n, non-square grids, empty
// series), attributes and values; granflow's own HDF5 layer writes that file, and the reader
// must refuse it with InputError or read every frame within bounds. (Random bytes as an HDF5
// file would fuzz libhdf5 itself, which is not granflow's code.)

#include "granflow/analysis/field_file.hpp"
#include "granflow/input_error.hpp"
#include "granflow/io/hdf5.hpp"

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace {
struct Bytes {
    const std::uint8_t* p;
    std::size_t n;
    std::uint8_t next() {
        if (!n) return 0;
        --n;
        return *p++;
    }
    double value() {
        std::uint8_t b[8];
        for (auto& x : b) x = next();
        double d;
        std::memcpy(&d, b, 8);
        return d;
    }
};
} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    Bytes in{data, size};
    const bool particles = in.next() & 1;
    const int d = 2 + (in.next() & 1);
    auto dim = [&] { return static_cast<std::uint64_t>(in.next() % 5); }; // 0..4
    const std::uint64_t frames = dim(), M = 1 + dim(), M2 = (in.next() & 7) ? M : 1 + dim();
    const std::string path = "/tmp/granflow_fuzz_field_" + std::to_string(::getpid()) + ".h5";
    try {
        auto file = granflow::h5::File::create(path);
        auto root = file.root();
        const std::string L = std::to_string(1 + in.next());
        root.group("parameters")
            .write("scene_effective", "[system]\ndimension = " + std::to_string(d) + "\nL = " + L +
                                          "\nphi = 0.25\nalpha = 0.9\n");
        auto fl = root.group("fields");
        auto dataset = [&](granflow::h5::Group g, const std::string& name, std::uint64_t f,
                           std::uint64_t comps) {
            granflow::h5::Dims dims{f, M2};
            for (int k = 1; k < d; ++k) dims.push_back(M);
            if (comps > 1) dims.push_back(comps);
            std::uint64_t count = 1;
            for (auto x : dims) count *= x;
            std::vector<double> v(count);
            for (auto& x : v) x = (in.next() & 3) ? 1.0 + in.next() / 64.0 : in.value();
            g.write(name, v, dims);
        };
        auto frames_of = [&] { return (in.next() & 7) ? frames : dim(); };
        dataset(fl.group("n"), "value", frames, 1);
        if (particles) {
            dataset(fl.group("g"), "value", frames_of(), static_cast<std::uint64_t>(d));
            dataset(fl.group("e"), "value", frames_of(), 1);
            dataset(fl.group("T"), "value", frames_of(), 1);
        } else {
            dataset(fl.group("theta"), "value", frames_of(), 1);
            for (int i = 0; i < d; ++i)
                dataset(fl.group(std::string("u") + char('x' + i)), "value", frames_of(), 1);
            if (in.next() & 1)
                root.group("restart/frame_0")
                    .attribute("dynamics",
                               std::string(in.next() & 1 ? "{\"continuum.transport\": \"dilute\"}"
                                                         : "{not json"));
        }
        for (const char* series : {"tau", "time", "ln_energy_ratio"}) {
            const std::uint64_t f = frames_of();
            std::vector<double> v(f);
            for (auto& x : v) x = in.next() / 8.0;
            fl.write(series, v, {f});
        }
        file.close();
    } catch (const granflow::h5::Error&) {
        ::unlink(path.c_str());
        return 0;
    }
    try {
        const auto f = granflow::analysis::open_field_file(path);
        for (std::size_t k = 0; k < f.frames(); ++k) {
            const auto g = f.frame(k);
            if (f.kind == granflow::analysis::FieldSource::particles) (void)f.cell_temperature(k);
            (void)g;
        }
    } catch (const granflow::InputError&) {
    }
    ::unlink(path.c_str());
    return 0;
}
