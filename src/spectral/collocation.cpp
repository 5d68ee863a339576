#include "granflow/spectral/collocation.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace granflow::spectral {

namespace {
constexpr double kPi = std::numbers::pi;

// Row-major filter matrix T diag(sigma) C from a modal transform C (values -> modes) and its
// inverse T (modes -> values), both n x n.
std::vector<double> filter_matrix(const std::vector<double>& T, const std::vector<double>& C,
                                  const std::vector<double>& sigma, int n) {
    std::vector<double> F(static_cast<std::size_t>(n) * n, 0.0);
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            double s = 0.0;
            for (int k = 0; k < n; ++k)
                s += T[static_cast<std::size_t>(i) * n + k] * sigma[static_cast<std::size_t>(k)] *
                     C[static_cast<std::size_t>(k) * n + j];
            F[static_cast<std::size_t>(i) * n + j] = s;
        }
    return F;
}
} // namespace

CollocationAxis CollocationAxis::fourier(int n, double length, double filter_order) {
    if (n < 4 || n % 2 != 0)
        throw std::invalid_argument("Fourier axis needs an even number of points >= 4, got " +
                                    std::to_string(n));
    CollocationAxis a;
    a.kind = Kind::fourier;
    a.n = n;
    a.length = length;
    const auto N = static_cast<std::size_t>(n);
    a.x.resize(N);
    a.weight.assign(N, length / n);
    for (std::size_t i = 0; i < N; ++i) a.x[i] = length * static_cast<double>(i) / n;
    // D_ij = (pi/L) (-1)^(i-j) cot(pi (i-j)/n) (even n), D_ii = 0.
    a.D.assign(N * N, 0.0);
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            if (i == j) continue;
            const int m = i - j;
            const double sign = (m % 2 == 0) ? 1.0 : -1.0;
            a.D[static_cast<std::size_t>(i) * N + j] =
                (kPi / length) * sign / std::tan(kPi * m / n);
        }
    // Filter: the real DFT pair, modes k = 0 .. n/2 with cos and sin parts; sigma(n/2) = 0.
    std::vector<double> sigma(N, 1.0), T(N * N), C(N * N);
    // Mode index m: 0 -> constant, 2k-1 -> cos k, 2k -> sin k (k < n/2), n-1 -> cos n/2.
    auto wavenumber = [n](int m) { return m == 0 ? 0 : (m == n - 1 ? n / 2 : (m + 1) / 2); };
    for (int m = 0; m < n; ++m) {
        const int k = wavenumber(m);
        const bool is_sin = m != 0 && m != n - 1 && m % 2 == 0;
        const double norm = (k == 0 || k == n / 2) ? 1.0 / n : 2.0 / n;
        for (int j = 0; j < n; ++j) {
            const double ph = 2.0 * kPi * k * j / n;
            const double basis = is_sin ? std::sin(ph) : std::cos(ph);
            T[static_cast<std::size_t>(j) * N + m] = basis;
            C[static_cast<std::size_t>(m) * N + j] = norm * basis;
        }
        if (k == n / 2)
            sigma[static_cast<std::size_t>(m)] = 0.0;
        else if (filter_order > 0)
            sigma[static_cast<std::size_t>(m)] =
                std::exp(-36.0 * std::pow(static_cast<double>(k) / (n / 2), filter_order));
    }
    a.filter = filter_matrix(T, C, sigma, n);
    return a;
}

CollocationAxis CollocationAxis::chebyshev(int intervals, double length, double filter_order) {
    if (intervals < 2)
        throw std::invalid_argument("Chebyshev axis needs at least 2 intervals, got " +
                                    std::to_string(intervals));
    const int N = intervals, n = N + 1;
    const auto M = static_cast<std::size_t>(n);
    CollocationAxis a;
    a.kind = Kind::chebyshev;
    a.n = n;
    a.length = length;
    // xi_j = cos(pi j/N) in [-1, 1], x = L (1 - xi)/2: x_0 = 0, x_N = L, d/dx = -(2/L) d/dxi.
    std::vector<double> xi(M);
    a.x.resize(M);
    for (int j = 0; j < n; ++j) {
        // sin form: symmetric and exact at the ends and the middle.
        xi[static_cast<std::size_t>(j)] = std::sin(kPi * (N - 2.0 * j) / (2.0 * N));
        a.x[static_cast<std::size_t>(j)] = 0.5 * length * (1.0 - xi[static_cast<std::size_t>(j)]);
    }
    // Collocation derivative (Trefethen, Spectral Methods in MATLAB, cheb.m), diagonal by the
    // negative-sum trick so that constants differentiate to zero to round-off.
    a.D.assign(M * M, 0.0);
    auto c = [N](int j) { return (j == 0 || j == N) ? 2.0 : 1.0; };
    for (int i = 0; i < n; ++i) {
        double sum = 0.0;
        for (int j = 0; j < n; ++j) {
            if (i == j) continue;
            const double sign = ((i + j) % 2 == 0) ? 1.0 : -1.0;
            const double dij = c(i) / c(j) * sign /
                               (xi[static_cast<std::size_t>(i)] - xi[static_cast<std::size_t>(j)]);
            a.D[static_cast<std::size_t>(i) * M + j] = -2.0 / length * dij;
            sum += dij;
        }
        a.D[static_cast<std::size_t>(i) * M + i] = -2.0 / length * (-sum);
    }
    // Clenshaw-Curtis weights on [-1, 1] (clencurt.m), times L/2.
    a.weight.assign(M, 0.0);
    {
        std::vector<double> w(M, 0.0);
        const std::vector<double> theta = [&] {
            std::vector<double> t(M);
            for (int j = 0; j < n; ++j) t[static_cast<std::size_t>(j)] = kPi * j / N;
            return t;
        }();
        if (N % 2 == 0) {
            w[0] = w[M - 1] = 1.0 / (N * N - 1.0);
            for (int j = 1; j < N; ++j) {
                double v = 1.0;
                for (int k = 1; k < N / 2; ++k)
                    v -= 2.0 * std::cos(2.0 * k * theta[static_cast<std::size_t>(j)]) /
                         (4.0 * k * k - 1.0);
                v -= std::cos(N * theta[static_cast<std::size_t>(j)]) / (N * N - 1.0);
                w[static_cast<std::size_t>(j)] = 2.0 * v / N;
            }
        } else {
            w[0] = w[M - 1] = 1.0 / (N * N);
            for (int j = 1; j < N; ++j) {
                double v = 1.0;
                for (int k = 1; k <= (N - 1) / 2; ++k)
                    v -= 2.0 * std::cos(2.0 * k * theta[static_cast<std::size_t>(j)]) /
                         (4.0 * k * k - 1.0);
                w[static_cast<std::size_t>(j)] = 2.0 * v / N;
            }
        }
        for (std::size_t j = 0; j < M; ++j) a.weight[j] = 0.5 * length * w[j];
    }
    // Modal transform: f_j = sum_k a_k T_k(xi_j), T_k(xi_j) = cos(pi j k/N);
    // a_k = (2/(N c_k)) sum_j f_j T_k(xi_j)/c_j.
    std::vector<double> T(M * M), C(M * M), sigma(M, 1.0);
    for (int j = 0; j < n; ++j)
        for (int k = 0; k < n; ++k) {
            const double t = std::cos(kPi * j * k / N);
            T[static_cast<std::size_t>(j) * M + k] = t;
            C[static_cast<std::size_t>(k) * M + j] = 2.0 / (N * c(k)) * t / c(j);
        }
    if (filter_order > 0)
        for (int k = 0; k < n; ++k)
            sigma[static_cast<std::size_t>(k)] =
                std::exp(-36.0 * std::pow(static_cast<double>(k) / N, filter_order));
    a.filter = filter_matrix(T, C, sigma, n);
    return a;
}

double CollocationAxis::interpolate(const std::vector<double>& f, double at) const {
    const auto M = static_cast<std::size_t>(n);
    if (f.size() != M) throw std::invalid_argument("interpolate: wrong number of values");
    if (kind == Kind::fourier) {
        // Trigonometric interpolant (Nyquist cosine halved, as in the real DFT pair).
        double s = 0.0;
        for (int k = 0; k <= n / 2; ++k) {
            double ck = 0.0, sk = 0.0;
            for (int j = 0; j < n; ++j) {
                const double ph = 2.0 * kPi * k * j / n;
                ck += f[static_cast<std::size_t>(j)] * std::cos(ph);
                sk += f[static_cast<std::size_t>(j)] * std::sin(ph);
            }
            const double w = (k == 0 || k == n / 2) ? 1.0 / n : 2.0 / n;
            const double ph = 2.0 * kPi * k * at / length;
            s += w * (ck * std::cos(ph) + sk * std::sin(ph));
        }
        return s;
    }
    // Barycentric formula on Chebyshev-Gauss-Lobatto points: weights (-1)^j, halved at ends.
    double num = 0.0, den = 0.0;
    for (int j = 0; j < n; ++j) {
        const double diff = at - x[static_cast<std::size_t>(j)];
        if (diff == 0.0) return f[static_cast<std::size_t>(j)];
        double w = (j % 2 == 0) ? 1.0 : -1.0;
        if (j == 0 || j == n - 1) w *= 0.5;
        num += w / diff * f[static_cast<std::size_t>(j)];
        den += w / diff;
    }
    return num / den;
}

} // namespace granflow::spectral
