#include "granflow/analysis/structure_factors.hpp"

#include "granflow/spectral/fft.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <stdexcept>
#include <string>

namespace granflow::analysis {

ShellSpectra structure_factors(const GridFields& f, double temperature) {
    const int d = f.d, M = f.M;
    if ((d != 2 && d != 3) || M < 4 || M % 2 || !(f.L > 0) || !(temperature > 0))
        throw std::invalid_argument("structure_factors: bad grid or temperature");
    std::size_t np = 1;
    for (int a = 0; a < d; ++a) np *= static_cast<std::size_t>(M);
    if (f.n.size() != np || f.g.size() != np * static_cast<std::size_t>(d) ||
        (!f.energy.empty() && f.energy.size() != np))
        throw std::invalid_argument("structure_factors: field sizes do not match the grid");
    const double cell = std::pow(f.L / M, d);
    double mass = 0.0, energy = 0.0;
    for (std::size_t p = 0; p < np; ++p) mass += f.n[p];
    for (double e : f.energy) energy += e;
    const double N = mass * cell, n_mean = mass / static_cast<double>(np);
    const double e_per_particle = f.energy.empty() ? 0.0 : energy / mass;

    spectral::RealFft fft(std::vector<int>(static_cast<std::size_t>(d), M));
    spectral::RealField r(np);
    auto transform = [&](auto value) {
        for (std::size_t p = 0; p < np; ++p) r[p] = value(p) * cell;
        spectral::SpectralField c;
        fft.forward(r, c);
        return c;
    };
    const auto dn = transform([&](std::size_t p) { return f.n[p] - n_mean; });
    std::vector<spectral::SpectralField> g;
    for (int a = 0; a < d; ++a)
        g.push_back(transform([&](std::size_t p) {
            return f.g[p * static_cast<std::size_t>(d) + static_cast<std::size_t>(a)];
        }));
    spectral::SpectralField de;
    if (!f.energy.empty())
        de = transform([&](std::size_t p) { return f.energy[p] - f.n[p] * e_per_particle; });

    const int shells = M / 2;
    ShellSpectra s;
    s.k.resize(static_cast<std::size_t>(shells));
    s.modes.assign(static_cast<std::size_t>(shells), 0);
    s.nn.assign(static_cast<std::size_t>(shells), 0.0);
    s.par.assign(static_cast<std::size_t>(shells), 0.0);
    s.perp.assign(static_cast<std::size_t>(shells), 0.0);
    if (!f.energy.empty()) s.ee.assign(static_cast<std::size_t>(shells), 0.0);
    const double k1 = 2.0 * std::numbers::pi / f.L;
    for (int m = 0; m < shells; ++m) s.k[static_cast<std::size_t>(m)] = (m + 1) * k1;
    const int hx = M / 2 + 1;
    const std::size_t ns = dn.size();
    for (std::size_t idx = 0; idx < ns; ++idx) {
        // r2c layout [z][y][x] with x halved; the other half of the spectrum is the complex
        // conjugate, so interior x columns count twice.
        const int ix = static_cast<int>(idx % static_cast<std::size_t>(hx));
        const std::size_t rest = idx / static_cast<std::size_t>(hx);
        const int iy = static_cast<int>(rest % static_cast<std::size_t>(M));
        const int iz = static_cast<int>(rest / static_cast<std::size_t>(M));
        auto wrap = [M](int i) { return i <= M / 2 ? i : i - M; };
        const double kv[3] = {static_cast<double>(ix), static_cast<double>(wrap(iy)),
                              d == 3 ? static_cast<double>(wrap(iz)) : 0.0};
        double k2 = 0.0;
        for (int a = 0; a < d; ++a) k2 += kv[a] * kv[a];
        const long shell = std::lround(std::sqrt(k2));
        if (shell < 1 || shell > shells) continue;
        const int weight = (ix == 0 || ix == M / 2) ? 1 : 2;
        const auto b = static_cast<std::size_t>(shell - 1);
        s.modes[b] += weight;
        s.nn[b] += weight * std::norm(dn[idx]);
        std::complex<double> along = 0.0;
        double total = 0.0;
        const double kk = std::sqrt(k2);
        for (int a = 0; a < d; ++a) {
            along += g[static_cast<std::size_t>(a)][idx] * (kv[a] / kk);
            total += std::norm(g[static_cast<std::size_t>(a)][idx]);
        }
        s.par[b] += weight * std::norm(along);
        s.perp[b] += weight * (total - std::norm(along)) / (d - 1);
        if (!s.ee.empty()) s.ee[b] += weight * std::norm(de[idx]);
    }
    for (std::size_t b = 0; b < s.k.size(); ++b) {
        const double w = s.modes[b] > 0 ? 1.0 / (static_cast<double>(s.modes[b]) * N) : 0.0;
        s.nn[b] *= w;
        s.par[b] *= w / temperature;
        s.perp[b] *= w / temperature;
        if (!s.ee.empty()) s.ee[b] *= w / (temperature * temperature);
    }
    return s;
}

GridFields block_average(const GridFields& f, int factor) {
    const int d = f.d;
    if ((d != 2 && d != 3) || factor < 1 || f.M % factor)
        throw std::invalid_argument("block_average: grid " + std::to_string(f.M) +
                                    " is not divisible by " + std::to_string(factor));
    GridFields c;
    c.d = d;
    c.M = f.M / factor;
    c.L = f.L;
    const auto dd = static_cast<std::size_t>(d);
    const auto M = static_cast<std::size_t>(f.M), Mc = static_cast<std::size_t>(c.M);
    const std::size_t nz = d == 3 ? M : 1, ncz = d == 3 ? Mc : 1;
    const bool energy = !f.energy.empty();
    c.n.assign(Mc * Mc * ncz, 0.0);
    c.g.assign(c.n.size() * dd, 0.0);
    if (energy) c.energy.assign(c.n.size(), 0.0);
    const double w = 1.0 / std::pow(static_cast<double>(factor), d);
    const auto r = static_cast<std::size_t>(factor);
    for (std::size_t z = 0; z < nz; ++z)
        for (std::size_t y = 0; y < M; ++y)
            for (std::size_t x = 0; x < M; ++x) {
                const std::size_t p = (z * M + y) * M + x;
                const std::size_t q = ((z / r) * Mc + y / r) * Mc + x / r;
                c.n[q] += w * f.n[p];
                for (std::size_t i = 0; i < dd; ++i) c.g[q * dd + i] += w * f.g[p * dd + i];
                if (energy) c.energy[q] += w * f.energy[p];
            }
    return c;
}

std::vector<double> cell_temperature(const GridFields& f) {
    const auto dd = static_cast<std::size_t>(f.d);
    std::vector<double> T(f.n.size(), 0.0);
    if (f.energy.size() != f.n.size())
        throw std::invalid_argument("cell_temperature: the fields carry no energy density");
    for (std::size_t p = 0; p < T.size(); ++p) {
        if (!(f.n[p] > 0.0)) continue;
        double u2 = 0.0;
        for (std::size_t i = 0; i < dd; ++i) u2 += std::pow(f.g[p * dd + i] / f.n[p], 2);
        T[p] = std::max(0.0, (2.0 / f.d) * (f.energy[p] / f.n[p] - 0.5 * u2));
    }
    return T;
}

} // namespace granflow::analysis
