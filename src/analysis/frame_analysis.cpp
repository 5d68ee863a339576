#include "granflow/analysis/frame_analysis.hpp"

#include "granflow/physics/kinetic_theory.hpp"
#include "granflow/spectral/fft.hpp"

#include <cmath>
#include <complex>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <utility>

namespace granflow::analysis {

namespace {

std::size_t points(const GridFields& f) {
    std::size_t np = 1;
    for (int a = 0; a < f.d; ++a) np *= static_cast<std::size_t>(f.M);
    return np;
}

void check(const GridFields& f) {
    const std::size_t np = points(f);
    if ((f.d != 2 && f.d != 3) || f.M < 4 || f.M % 2 || !(f.L > 0) || f.n.size() != np ||
        f.g.size() != np * static_cast<std::size_t>(f.d) || f.energy.size() != np)
        throw std::invalid_argument("analysis: fields do not match their grid");
}

// Integer displacement components of grid point p (x fastest), minimum image.
void displacement(std::size_t p, int M, int d, int out[3]) {
    for (int a = 0; a < d; ++a) {
        const int i = static_cast<int>(p % static_cast<std::size_t>(M));
        p /= static_cast<std::size_t>(M);
        out[a] = i <= M / 2 ? i : i - M;
    }
}

} // namespace

Correlations correlations(const GridFields& f, double temperature, double dr) {
    check(f);
    if (!(dr > 0) || !(temperature > 0))
        throw std::invalid_argument("analysis: bin width and temperature must be positive");
    const int d = f.d, M = f.M;
    const std::size_t np = points(f), dd = static_cast<std::size_t>(d);
    const double h = f.L / M;
    double mass = 0, energy = 0;
    for (std::size_t p = 0; p < np; ++p) {
        mass += f.n[p];
        energy += f.energy[p];
    }
    const double n_mean = mass / static_cast<double>(np), e_per = energy / mass;
    spectral::RealFft fft(std::vector<int>(dd, M));
    spectral::RealField r(np);
    auto spectrum = [&](auto value) {
        for (std::size_t p = 0; p < np; ++p) r[p] = value(p);
        spectral::SpectralField c;
        fft.forward(r, c);
        return c;
    };
    // C(j) = (1/np) sum_i a(i + j) b(i) = backward(A conj(B))/np.
    auto correlate = [&](const spectral::SpectralField& A, const spectral::SpectralField& B) {
        spectral::SpectralField c(A.size());
        for (std::size_t s = 0; s < A.size(); ++s) c[s] = A[s] * std::conj(B[s]);
        spectral::RealField out;
        fft.backward(c, out);
        for (double& x : out) x /= static_cast<double>(np);
        return out;
    };
    const auto dn = spectrum([&](std::size_t p) { return f.n[p] - n_mean; });
    const auto de = spectrum([&](std::size_t p) { return f.energy[p] - f.n[p] * e_per; });
    std::vector<spectral::SpectralField> g;
    for (std::size_t a = 0; a < dd; ++a)
        g.push_back(spectrum([&](std::size_t p) { return f.g[p * dd + a]; }));
    const auto Cnn = correlate(dn, dn), Cee = correlate(de, de);
    std::vector<spectral::RealField> Cgg(dd * dd);
    for (std::size_t a = 0; a < dd; ++a)
        for (std::size_t b = a; b < dd; ++b) Cgg[a * dd + b] = correlate(g[a], g[b]);

    Correlations c;
    c.spacing = h;
    c.cells = static_cast<double>(np);
    const auto bins = static_cast<std::size_t>(std::floor(0.5 * f.L / dr)) + 1;
    c.r.resize(bins);
    for (std::size_t b = 0; b < bins; ++b) c.r[b] = (static_cast<double>(b) + 0.5) * dr;
    c.r[0] = 0.0; // the first bin holds r = 0 (and whatever else lies below dr)
    c.counts.assign(bins, 0);
    c.nn.assign(bins, 0.0);
    c.ee.assign(bins, 0.0);
    c.par.assign(bins, 0.0);
    c.perp.assign(bins, 0.0);
    std::vector<double> r_sum(bins, 0.0);
    for (std::size_t p = 0; p < np; ++p) {
        int j[3] = {0, 0, 0};
        displacement(p, M, d, j);
        double rv[3] = {0, 0, 0}, r2 = 0;
        for (int a = 0; a < d; ++a) {
            rv[a] = j[a] * h;
            r2 += rv[a] * rv[a];
        }
        const double rr = std::sqrt(r2);
        const auto b = static_cast<std::size_t>(rr / dr);
        if (b >= bins) continue;
        // Longitudinal r^_a r^_b C_ab; the transverse part is the rest of the trace per
        // transverse direction (r = 0: both are the trace/d).
        double trace = 0, along = 0;
        for (std::size_t a = 0; a < dd; ++a) {
            trace += Cgg[a * dd + a][p];
            for (std::size_t bb = 0; bb < dd; ++bb) {
                const double cab = a <= bb ? Cgg[a * dd + bb][p] : Cgg[bb * dd + a][p];
                along += rr > 0 ? rv[a] * rv[bb] * cab / r2 : (a == bb ? cab / d : 0.0);
            }
        }
        c.counts[b] += 1;
        r_sum[b] += rr;
        c.nn[b] += Cnn[p];
        c.ee[b] += Cee[p];
        c.par[b] += along;
        c.perp[b] += (trace - along) / (d - 1);
    }
    const double n2 = n_mean * n_mean;
    for (std::size_t b = 0; b < bins; ++b) {
        if (c.counts[b] == 0) {
            c.nn[b] = c.ee[b] = c.par[b] = c.perp[b] = std::numeric_limits<double>::quiet_NaN();
            continue;
        }
        const double w = 1.0 / (static_cast<double>(c.counts[b]) * n2);
        c.r[b] = r_sum[b] / static_cast<double>(c.counts[b]); // mean |r| in the bin
        c.nn[b] *= w;
        c.ee[b] *= w / (temperature * temperature);
        c.par[b] *= w / temperature;
        c.perp[b] *= w / temperature;
    }
    return c;
}

namespace {
// The vertex of a least-squares parabola G = A x^2 + B x + C (x = r - r_b) through bins
// [lo, hi], kept within half the window, and its standard error (delta method with the
// residual variance; NaN when the fit has no residual degrees of freedom or no curvature).
std::pair<double, double> parabola_vertex(const Correlations& c, std::size_t b, std::size_t lo,
                                          std::size_t hi) {
    const auto& G = c.perp;
    // Normal equations M (A B C)^T = t with M = sum row row^T, row = (x^2, x, 1).
    double M[3][3] = {}, t[3] = {};
    for (std::size_t k = lo; k <= hi; ++k) {
        const double x = c.r[k] - c.r[b];
        const double row[3] = {x * x, x, 1.0};
        for (int i = 0; i < 3; ++i) {
            t[i] += row[i] * G[k];
            for (int j = 0; j < 3; ++j) M[i][j] += row[i] * row[j];
        }
    }
    // Its inverse by cofactors (symmetric 3 x 3).
    double inv[3][3];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            const int i1 = (j + 1) % 3, i2 = (j + 2) % 3, j1 = (i + 1) % 3, j2 = (i + 2) % 3;
            inv[i][j] = M[i1][j1] * M[i2][j2] - M[i1][j2] * M[i2][j1];
        }
    const double det = M[0][0] * inv[0][0] + M[0][1] * inv[1][0] + M[0][2] * inv[2][0];
    for (auto& row : inv)
        for (double& x : row) x /= det;
    double p[3] = {};
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) p[i] += inv[i][j] * t[j];
    const double A = p[0], B = p[1];
    const double half = c.r[hi] - c.r[b];
    double x = A > 0 ? -B / (2 * A) : 0.0;
    if (!(std::abs(x) < half)) x = 0.0;
    double ssr = 0.0;
    for (std::size_t k = lo; k <= hi; ++k) {
        const double xk = c.r[k] - c.r[b];
        const double res = G[k] - (A * xk * xk + B * xk + p[2]);
        ssr += res * res;
    }
    const auto dof = static_cast<double>(hi - lo + 1) - 3.0;
    double error = std::numeric_limits<double>::quiet_NaN();
    if (dof > 0 && A > 0) {
        const double var = ssr / dof;
        // x = -B/(2A): dx/dA = B/(2A^2), dx/dB = -1/(2A).
        const double gA = B / (2 * A * A), gB = -1.0 / (2 * A);
        error = std::sqrt(std::max(
            0.0, var * (gA * gA * inv[0][0] + 2 * gA * gB * inv[0][1] + gB * gB * inv[1][1])));
        error = std::min(error, half); // the minimum lies in its window in any case
    }
    return {c.r[b] + x, error};
}
} // namespace

VortexSize vortex_size(const Correlations& c) {
    // The binned G_perp carries small bin-to-bin scatter from the grid's sampling of
    // directions, so a minimum must be the lowest point within +-w bins.
    const auto& G = c.perp;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    VortexSize v{nan, nan, nan, 0.0};
    const double bins_per_cell = c.r.size() > 1 ? c.spacing / (c.r[1] - c.r[0]) : 1.0;
    const auto w = static_cast<std::size_t>(std::max(3.0, std::ceil(3.0 * bins_per_cell)));
    const double unit = G.empty() ? 0.0 : std::abs(G[0]) / std::sqrt(std::max(1.0, c.cells));
    double deepest = 0.0;
    for (std::size_t b = w; b + w < G.size(); ++b) {
        if (!(G[b] < 0)) continue;
        bool lowest = true;
        for (std::size_t k = b - w; k <= b + w; ++k) lowest = lowest && !(G[k] < G[b]);
        if (!lowest) continue;
        const auto [at, error] = parabola_vertex(c, b, b - w, b + w);
        if (G[b] < deepest) {
            deepest = G[b];
            v.deepest = at;
            v.significance = unit > 0 ? -G[b] / unit : 0.0;
        }
        if (std::isnan(v.xi) && G[b] < -3.0 * unit) {
            v.xi = at;
            v.error = error;
        }
    }
    return v;
}

double vortex_diameter(const Correlations& c) {
    return vortex_size(c).xi;
}

FrameAnalysis analyse_frame(const GridFields& f, const AnalysisOptions& o) {
    check(f);
    if (o.model.d != f.d)
        throw std::invalid_argument("analysis: the gas model's dimension is not the frame's");
    const int d = f.d, M = f.M;
    const std::size_t np = points(f), dd = static_cast<std::size_t>(d);
    FrameAnalysis a;
    // Mass, energy, flow energy and the cells' Enskog collision rate sum n omega(n, T), in one
    // pass.
    double mass = 0, energy = 0, flow = 0, local_rate = 0;
    for (std::size_t p = 0; p < np; ++p) {
        mass += f.n[p];
        energy += f.energy[p];
        if (f.n[p] > 0) {
            double g2 = 0;
            for (std::size_t i = 0; i < dd; ++i) g2 += f.g[p * dd + i] * f.g[p * dd + i];
            flow += 0.5 * g2 / f.n[p];
            const double T = 2.0 / d * (f.energy[p] - 0.5 * g2 / f.n[p]) / f.n[p];
            if (T > 0) local_rate += f.n[p] * o.model.collision_frequency(f.n[p], T);
        }
    }
    if (!(mass > 0) || !(energy > flow))
        throw std::invalid_argument("analysis: a frame without particles or thermal energy");
    const double n_mean = mass / static_cast<double>(np);
    a.temperature = 2.0 / d * (energy - flow) / mass;
    a.clock_ratio = local_rate / (static_cast<double>(np) * n_mean *
                                  o.model.collision_frequency(n_mean, a.temperature));
    a.flow_fraction = flow / energy;
    double var = 0; // two passes: no cancellation for nearly uniform frames
    for (std::size_t p = 0; p < np; ++p) var += (f.n[p] - n_mean) * (f.n[p] - n_mean);
    a.density_contrast = std::sqrt(var / static_cast<double>(np)) / n_mean;
    double dense = 0;
    a.pdf_edges.resize(static_cast<std::size_t>(o.pdf_bins) + 1);
    a.pdf.assign(static_cast<std::size_t>(o.pdf_bins), 0.0);
    const double width = o.pdf_max / o.pdf_bins;
    for (int b = 0; b <= o.pdf_bins; ++b) a.pdf_edges[static_cast<std::size_t>(b)] = b * width;
    for (std::size_t p = 0; p < np; ++p) {
        const double x = f.n[p] / n_mean;
        if (x > o.dense_threshold) dense += f.n[p];
        const auto b = static_cast<long>(x / width);
        if (b >= 0 && b < o.pdf_bins) a.pdf[static_cast<std::size_t>(b)] += 1.0;
    }
    for (double& v : a.pdf) v /= static_cast<double>(np) * width;
    a.dense_mass_fraction = dense / mass;

    // Shear indicator: with w = g/sqrt(n), sum |w_k|^2 is the flow energy (Parseval); the
    // fraction in the transverse parts of the 2d (2D: 4, 3D: 6) modes with |k| = 2 pi/L.
    spectral::RealFft fft(std::vector<int>(dd, M));
    std::vector<spectral::SpectralField> w(dd);
    spectral::RealField r(np);
    for (std::size_t i = 0; i < dd; ++i) {
        for (std::size_t p = 0; p < np; ++p)
            r[p] = f.n[p] > 0 ? f.g[p * dd + i] / std::sqrt(f.n[p]) : 0.0;
        fft.forward(r, w[i]);
    }
    const int hx = M / 2 + 1;
    double total = 0, shear = 0;
    for (std::size_t s = 0; s < w[0].size(); ++s) {
        const int ix = static_cast<int>(s % static_cast<std::size_t>(hx));
        const std::size_t rest = s / static_cast<std::size_t>(hx);
        auto wrap = [M](int i) { return i <= M / 2 ? i : i - M; };
        const int k[3] = {ix, wrap(static_cast<int>(rest % static_cast<std::size_t>(M))),
                          d == 3 ? wrap(static_cast<int>(rest / static_cast<std::size_t>(M))) : 0};
        const int k2 = k[0] * k[0] + k[1] * k[1] + k[2] * k[2];
        if (k2 == 0) continue;
        const double weight = (ix == 0 || ix == M / 2) ? 1.0 : 2.0;
        double all = 0;
        std::complex<double> along = 0;
        for (std::size_t i = 0; i < dd; ++i) {
            all += std::norm(w[i][s]);
            along += w[i][s] * (k[i] / std::sqrt(static_cast<double>(k2)));
        }
        total += weight * all;
        if (k2 == 1) shear += weight * (all - std::norm(along));
    }
    a.shear_fraction = total > 0 ? shear / total : 0.0;

    a.G = correlations(f, a.temperature, o.dr);
    a.vortex = vortex_size(a.G);
    a.xi = a.vortex.xi;
    a.S = structure_factors(f, a.temperature);
    return a;
}

} // namespace granflow::analysis
