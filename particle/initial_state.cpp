#include "initial_state.hpp"

#include "huge_pages.hpp"

#include "granflow/physics/kinetic_theory.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace granflow::particle {

namespace {

template <int D>
std::vector<Vec<D>> sequential_addition(std::size_t n, double L, Random& rng) {
    // Cells at least sigma wide (the 3^d neighbourhood then sees every overlap), and no more
    // than about 4 per particle: a dilute box does not allocate (L/sigma)^d of them. The
    // accepted positions do not depend on the cells.
    const double most = std::ceil(std::pow(4.0 * static_cast<double>(n) + 1.0, 1.0 / D));
    const int nc = std::max(1, static_cast<int>(std::min(std::floor(L / 1.0000001), most)));
    const double w = L / nc;
    std::size_t ncell = 1;
    for (int k = 0; k < D; ++k) ncell *= static_cast<std::size_t>(nc);
    // Flat cells of a fixed capacity (one allocation, no per-cell vectors: at N = 10^6 those
    // were most of the setup). The capacity is a packing bound: balls of radius 1/2 about points
    // at least 1 apart are disjoint and lie in the cell grown by 1/2 a side, at no more than
    // the densest packing's density, so a cell holds at most (w + 1)^D rho_max points with
    // rho_max = 2/sqrt(3) (2D), sqrt(2) (3D) per unit volume of unit-diameter spheres.
    const double rho_max = D == 2 ? 2.0 / std::sqrt(3.0) : std::sqrt(2.0);
    const auto capacity = static_cast<std::size_t>(std::pow(w + 1.0, D) * rho_max) + 1;
    HugeVector<std::uint32_t> members(ncell * capacity);
    std::vector<std::uint8_t> count(ncell, 0);
    if (capacity > 255) throw std::logic_error("sequential addition: cells too wide");
    std::vector<Vec<D>> r;
    r.reserve(n);
    const std::size_t max_attempts = 2000 * n + 10000;
    std::size_t attempts = 0;
    while (r.size() < n) {
        if (++attempts > max_attempts)
            throw std::invalid_argument("random sequential addition stalled");
        Vec<D> x;
        std::array<int, D> c;
        for (int k = 0; k < D; ++k) {
            x[k] = rng.uniform() * L;
            c[k] = std::min(static_cast<int>(x[k] / w), nc - 1);
        }
        bool free = true;
        // The 3^D neighbour cells, x fastest, their indices summed from per-axis terms (the
        // integer divisions of a modulo per axis and cell were most of an attempt's cost).
        std::array<std::array<std::size_t, 3>, D> term;
        std::size_t stride = 1;
        for (int k = 0; k < D; ++k) {
            for (int o = 0; o < 3; ++o) {
                const int cc = c[k] + o - 1;
                term[k][o] =
                    static_cast<std::size_t>(cc < 0 ? cc + nc : (cc >= nc ? cc - nc : cc)) * stride;
            }
            stride *= static_cast<std::size_t>(nc);
        }
        const int span = D == 2 ? 9 : 27;
        for (int o = 0; o < span && free; ++o) {
            std::size_t idx = 0;
            for (int k = 0, rem = o; k < D; ++k, rem /= 3) idx += term[k][rem % 3];
            const std::uint32_t* in = members.data() + idx * capacity;
            for (std::size_t q = 0; q < count[idx]; ++q) {
                const std::uint32_t j = in[q];
                double d2 = 0.0;
                for (int k = 0; k < D; ++k) {
                    double d = x[k] - r[j][k];
                    d -= L * std::nearbyint(d / L);
                    d2 += d * d;
                }
                if (d2 < 1.0) {
                    free = false;
                    break;
                }
            }
        }
        if (!free) continue;
        std::size_t idx = 0;
        for (int k = D - 1; k >= 0; --k) idx = idx * static_cast<std::size_t>(nc) + c[k];
        if (count[idx] >= capacity) throw std::logic_error("sequential addition: cell overfull");
        members[idx * capacity + count[idx]++] = static_cast<std::uint32_t>(r.size());
        r.push_back(x);
    }
    return r;
}

// Lattice sites: 2D rows of nx sites, ny rows (ny even), alternate rows shifted by half a
// spacing; 3D fcc with m^3 cubic cells. Returns the sites and the nearest-neighbour distance.
template <int D>
std::vector<Vec<D>> lattice_sites(std::size_t n, double L, double& spacing) {
    std::vector<Vec<D>> sites;
    if constexpr (D == 2) {
        int best_nx = 0, best_ny = 0;
        spacing = 0.0;
        const int max_rows =
            static_cast<int>(std::ceil(2.0 * std::sqrt(static_cast<double>(n)))) + 4;
        for (int ny = 2; ny <= max_rows; ny += 2) {
            const int nx = static_cast<int>((n + ny - 1) / ny);
            const double ax = L / nx, ay = L / ny;
            const double d = std::min({ax, std::sqrt(0.25 * ax * ax + ay * ay), 2.0 * ay});
            if (d > spacing) {
                spacing = d;
                best_nx = nx;
                best_ny = ny;
            }
        }
        const double ax = L / best_nx, ay = L / best_ny;
        for (int j = 0; j < best_ny; ++j)
            for (int i = 0; i < best_nx; ++i)
                sites.push_back(Vec<D>{(i + 0.5 * (j % 2) + 0.25) * ax, (j + 0.5) * ay});
    } else {
        int m = 1;
        while (4ull * m * m * m < n) ++m;
        const double a = L / m;
        spacing = a / std::sqrt(2.0);
        const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
        for (int z = 0; z < m; ++z)
            for (int y = 0; y < m; ++y)
                for (int x = 0; x < m; ++x)
                    for (const auto& b : basis)
                        sites.push_back(Vec<D>{(x + b[0] + 0.25) * a, (y + b[1] + 0.25) * a,
                                               (z + b[2] + 0.25) * a});
    }
    return sites;
}

template <int D>
std::vector<Vec<D>> diluted_lattice(std::size_t n, double L, Random& rng) {
    double spacing = 0.0;
    std::vector<Vec<D>> sites = lattice_sites<D>(n, L, spacing);
    if (spacing < 1.0 + 1e-6) {
        const double phi = physics::volume_fraction(D, static_cast<double>(n) / std::pow(L, D));
        throw std::invalid_argument("volume fraction phi = " + std::to_string(phi) +
                                    " cannot be reached by the initial-state generator "
                                    "(lattice spacing " +
                                    std::to_string(spacing) + " < sigma)");
    }
    // Random vacancies: a partial Fisher-Yates shuffle picks n of the sites.
    for (std::size_t i = 0; i < n; ++i) {
        const std::size_t j = i + rng.below(sites.size() - i);
        std::swap(sites[i], sites[j]);
    }
    sites.resize(n);
    // Random displacement inside a ball of radius (spacing - 1)/2 keeps every pair apart.
    const double radius = 0.499 * (spacing - 1.0);
    for (auto& s : sites) {
        Vec<D> d;
        double d2;
        do {
            d2 = 0.0;
            for (int k = 0; k < D; ++k) {
                d[k] = 2.0 * rng.uniform() - 1.0;
                d2 += d[k] * d[k];
            }
        } while (d2 > 1.0);
        for (int k = 0; k < D; ++k) {
            s[k] += radius * d[k];
            s[k] = std::fmod(s[k] + L, L);
        }
    }
    return sites;
}

} // namespace

template <int D>
std::vector<Vec<D>> random_positions(std::size_t n, double L, Random& rng) {
    const double phi = physics::volume_fraction(D, static_cast<double>(n) / std::pow(L, D));
    const double rsa_limit = D == 2 ? 0.40 : 0.30;
    if (phi <= rsa_limit) return sequential_addition<D>(n, L, rng);
    return diluted_lattice<D>(n, L, rng);
}

template <int D>
std::vector<Vec<D>> maxwellian_velocities(std::size_t n, double T, Random& rng) {
    std::vector<Vec<D>> v(n);
    Vec<D> mean{};
    for (auto& vi : v)
        for (int k = 0; k < D; ++k) {
            vi[k] = rng.normal();
            mean[k] += vi[k] / static_cast<double>(n);
        }
    double sum2 = 0.0;
    for (auto& vi : v)
        for (int k = 0; k < D; ++k) {
            vi[k] -= mean[k];
            sum2 += vi[k] * vi[k];
        }
    const double scale = std::sqrt(D * T * static_cast<double>(n) / sum2);
    for (auto& vi : v)
        for (int k = 0; k < D; ++k) vi[k] *= scale;
    return v;
}

template std::vector<Vec<2>> random_positions<2>(std::size_t, double, Random&);
template std::vector<Vec<3>> random_positions<3>(std::size_t, double, Random&);
template std::vector<Vec<2>> maxwellian_velocities<2>(std::size_t, double, Random&);
template std::vector<Vec<3>> maxwellian_velocities<3>(std::size_t, double, Random&);

} // namespace granflow::particle
