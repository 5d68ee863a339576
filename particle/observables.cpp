#include "observables.hpp"

#include <cmath>
#include <stdexcept>

namespace granflow::particle {

template <int D>
VelocityHistogram velocity_histogram(const std::vector<Vec<D>>& v, int bins, double range) {
    VelocityHistogram h;
    h.range = range;
    h.component_pdf.assign(static_cast<std::size_t>(bins), 0.0);
    h.speed_pdf.assign(static_cast<std::size_t>(bins), 0.0);
    Vec<D> mean{};
    for (const auto& vi : v)
        for (int k = 0; k < D; ++k) mean[k] += vi[k] / static_cast<double>(v.size());
    double c2 = 0.0;
    for (const auto& vi : v)
        for (int k = 0; k < D; ++k) c2 += (vi[k] - mean[k]) * (vi[k] - mean[k]);
    const double T = c2 / (D * static_cast<double>(v.size()));
    const double v0 = std::sqrt(2.0 * T);
    const double wc = 2.0 * range / bins, ws = range / bins;
    for (const auto& vi : v) {
        double s2 = 0.0;
        for (int k = 0; k < D; ++k) {
            const double c = (vi[k] - mean[k]) / v0;
            s2 += c * c;
            const int b = static_cast<int>(std::floor((c + range) / wc));
            if (b >= 0 && b < bins) h.component_pdf[static_cast<std::size_t>(b)] += 1.0;
        }
        const int b = static_cast<int>(std::floor(std::sqrt(s2) / ws));
        if (b >= 0 && b < bins) h.speed_pdf[static_cast<std::size_t>(b)] += 1.0;
    }
    const double nc = static_cast<double>(v.size()) * D * wc;
    const double ns = static_cast<double>(v.size()) * ws;
    for (auto& x : h.component_pdf) x /= nc;
    for (auto& x : h.speed_pdf) x /= ns;
    return h;
}

template <int D>
CoarseFields coarse_grain(const std::vector<Vec<D>>& r, const std::vector<Vec<D>>& v, double L,
                          int M, const std::string& kernel) {
    if (kernel != "bin" && kernel != "cic")
        throw std::invalid_argument("unknown coarse-graining kernel '" + kernel + "'");
    CoarseFields f;
    f.M = M;
    f.L = L;
    std::size_t cells = 1;
    for (int k = 0; k < D; ++k) cells *= static_cast<std::size_t>(M);
    f.n.assign(cells, 0.0);
    f.g.assign(cells * D, 0.0);
    f.e.assign(cells, 0.0);
    f.T.assign(cells, 0.0);
    std::vector<double> energy(cells, 0.0);
    const double h = L / M;
    const bool cic = kernel == "cic";
    auto deposit = [&](std::size_t c, double w, const Vec<D>& vi) {
        f.n[c] += w;
        double v2 = 0.0;
        for (int k = 0; k < D; ++k) {
            f.g[c * D + k] += w * vi[k];
            v2 += vi[k] * vi[k];
        }
        energy[c] += w * 0.5 * v2;
    };
    for (std::size_t i = 0; i < r.size(); ++i) {
        std::array<int, D> base{};
        std::array<double, D> frac{};
        for (int k = 0; k < D; ++k) {
            double x = r[i][k] / h;
            if (cic) x -= 0.5; // distance from the lower cell centre
            const double fl = std::floor(x);
            base[k] = static_cast<int>(fl);
            frac[k] = x - fl;
        }
        const int corners = cic ? (1 << D) : 1;
        for (int corner = 0; corner < corners; ++corner) {
            double w = 1.0;
            std::size_t c = 0;
            for (int k = D - 1; k >= 0; --k) {
                const int bit = (corner >> k) & 1;
                int ck = base[k] + bit;
                ck = ((ck % M) + M) % M;
                if (cic) w *= bit ? frac[k] : 1.0 - frac[k];
                c = c * static_cast<std::size_t>(M) + static_cast<std::size_t>(ck);
            }
            deposit(c, w, v[i]);
        }
    }
    const double vc = std::pow(h, D);
    for (std::size_t c = 0; c < cells; ++c) {
        if (f.n[c] > 0.0) {
            f.e[c] = energy[c] / f.n[c];
            double u2 = 0.0;
            for (int k = 0; k < D; ++k) u2 += std::pow(f.g[c * D + k] / f.n[c], 2);
            f.T[c] = std::max(0.0, (2.0 / D) * (f.e[c] - 0.5 * u2));
        }
        f.n[c] /= vc;
        for (int k = 0; k < D; ++k) f.g[c * D + k] /= vc;
    }
    return f;
}

template VelocityHistogram velocity_histogram<2>(const std::vector<Vec<2>>&, int, double);
template VelocityHistogram velocity_histogram<3>(const std::vector<Vec<3>>&, int, double);
template CoarseFields coarse_grain<2>(const std::vector<Vec<2>>&, const std::vector<Vec<2>>&,
                                      double, int, const std::string&);
template CoarseFields coarse_grain<3>(const std::vector<Vec<3>>&, const std::vector<Vec<3>>&,
                                      double, int, const std::string&);

} // namespace granflow::particle
