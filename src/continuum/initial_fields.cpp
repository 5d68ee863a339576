#include "granflow/continuum/initial_fields.hpp"

#include "granflow/analysis/field_file.hpp"
#include "granflow/input_error.hpp"
#include "granflow/io/hdf5.hpp"
#include "granflow/linear_theory.hpp"
#include "granflow/random.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

namespace granflow::continuum {

namespace {

constexpr double kPi = std::numbers::pi;

[[noreturn]] void bad_file(const std::string& path, const std::string& what) {
    throw InputError("continuum.initial.path (" + path + "): " + what);
}

// "a,b,c" -> {a, b, c} (a restart frame's scalar names).
std::vector<std::string> split_names(const std::string& joined) {
    std::vector<std::string> names;
    std::size_t from = 0;
    while (from <= joined.size()) {
        const auto comma = std::min(joined.find(',', from), joined.size());
        names.push_back(joined.substr(from, comma - from));
        from = comma + 1;
    }
    return names;
}

// Equilibrium statistics of cell averages over V_c = (L/N)^d (docs/physics.md section 3):
// var(dn)/n^2 = S(0)/(n V_c), S(0) = 1/C_n (elastic), var(u~) = 1/(2 n V_c),
// var(dT)/T^2 = 2/(d n V_c). Density and temperature are drawn log-normal with those
// means and variances, so they stay positive however coarse the grid.
void equilibrium_noise(const Hydrodynamics& hydro, const ContinuumConfig& c,
                       std::vector<spectral::RealField>& f) {
    const auto& g = hydro.grid();
    const int d = hydro.dimension();
    const std::size_t np = g.real_size();
    const auto& ic = c.initial;
    const double vc = std::pow(c.system.L / g.points_per_side(), d);
    const double n_vc = c.system.n * vc;
    physics::GasModel elastic = c.hydro.model;
    elastic.alpha = 1.0;
    const double var_rho =
        ic.amplitude * ic.amplitude / (elastic.compressibility(c.system.phi) * n_vc);
    const double var_u = ic.amplitude * ic.amplitude / (2.0 * n_vc);
    const double var_T = ic.amplitude * ic.amplitude * 2.0 / (d * n_vc);
    // Velocity and temperature variances are those of the cell's own particle number
    // n0 rho V_c, so that the momentum density has variance n T/V_c exactly (S_par =
    // S_perp = 1) rather than picking up the density fluctuations as well.
    Random rng(c.system.seed);
    const double s_rho = std::sqrt(std::log1p(var_rho));
    for (std::size_t p = 0; p < np; ++p) {
        f[0][p] = -0.5 * s_rho * s_rho + s_rho * rng.normal();
        const double rho = std::exp(f[0][p]);
        for (int i = 0; i < d; ++i)
            f[static_cast<std::size_t>(1 + i)][p] = std::sqrt(var_u / rho) * rng.normal();
        const double s_T = std::sqrt(std::log1p(var_T / rho));
        f[static_cast<std::size_t>(d + 1)][p] = -0.5 * s_T * s_T + s_T * rng.normal();
    }
    // Exact mass N and zero momentum.
    double mass = 0.0;
    std::vector<double> mom(static_cast<std::size_t>(d), 0.0);
    for (std::size_t p = 0; p < np; ++p) {
        const double rho = std::exp(f[0][p]);
        mass += rho;
        for (int i = 0; i < d; ++i)
            mom[static_cast<std::size_t>(i)] += rho * f[static_cast<std::size_t>(1 + i)][p];
    }
    for (std::size_t p = 0; p < np; ++p) {
        for (int i = 0; i < d; ++i)
            f[static_cast<std::size_t>(1 + i)][p] -= mom[static_cast<std::size_t>(i)] / mass;
        f[0][p] -= std::log(mass / static_cast<double>(np));
    }
}

// One Fourier mode of amplitude A in field `field` (relative for n and T).
void single_mode(const Hydrodynamics& hydro, const InitialCondition& ic,
                 std::vector<spectral::RealField>& f) {
    const int d = hydro.dimension();
    const int n = hydro.grid().points_per_side();
    const int nz = d == 3 ? n : 1;
    const std::size_t target = field_index(ic.field, d);
    const bool logarithmic = target == 0 || target == static_cast<std::size_t>(d + 1);
    for (int z = 0; z < nz; ++z)
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x) {
                const int idx[3] = {x, y, z};
                double phase = 0.0;
                for (int a = 0; a < d; ++a)
                    phase += 2.0 * kPi * ic.wavevector[static_cast<std::size_t>(a)] * idx[a] / n;
                const double v = ic.amplitude * std::cos(phase);
                const std::size_t p = (static_cast<std::size_t>(z) * n + y) * n + x;
                f[target][p] = logarithmic ? std::log1p(v) : v;
            }
}

// What a particle frame fixes besides the fields.
struct ParticleFrame {
    double tau = 0.0, ln_energy = 0.0, Tp = 1.0, e = 1.0, mass = 1.0;
    std::vector<double> momentum;
    SamplingNoise noise; // of the fields as handed over
};

// Initial fields from a particle run's coarse-grained fields (particles.h5: n, g, e, T on an
// M^d grid with M = continuum.grid or a multiple of it, and the same L, checked by the
// configuration). The HCS
// reference starts at the frame's mass-weighted temperature T_p: theta = T/T_p,
// u~ = (g/n)/sqrt(2 T_p); empty cells get n = 1e-3 n0 and T = T_p (their number is reported).
// The collision clock continues from the frame's tau.
ParticleFrame particle_fields(const Hydrodynamics& hydro, const ContinuumConfig& c,
                              std::vector<spectral::RealField>& f, PeriodicStart& start) {
    const auto& ic = c.initial;
    const int d = hydro.dimension();
    const auto dd = static_cast<std::size_t>(d);
    const std::size_t np = hydro.grid().real_size();
    const auto file = analysis::open_field_file(ic.path);
    const auto k = static_cast<std::size_t>(ic.frame);
    const int grid = hydro.grid().points_per_side();
    if (file.kind != analysis::FieldSource::particles || file.M % grid || k >= file.frames())
        bad_file(ic.path, "not the particle frame the configuration checked");
    // A finer file grid is block-averaged onto the continuum's (the same sample for every
    // continuum grid: docs/tradeoff.md, cell sizes); on equal grids the file's T is taken as is.
    const auto fields =
        file.M == grid ? file.frame(k) : analysis::block_average(file.frame(k), file.M / grid);
    const auto T = file.M == grid ? file.cell_temperature(k) : analysis::cell_temperature(fields);
    const auto& n = fields.n;
    const auto& g = fields.g;
    ParticleFrame pf;
    pf.tau = file.tau[k];
    pf.ln_energy = file.ln_energy_ratio[k];
    start.time_offset = file.time[k];
    double mass = 0.0, energy = 0.0;
    for (std::size_t p = 0; p < np; ++p) {
        mass += n[p];
        energy += n[p] * T[p];
    }
    if (!(mass > 0)) bad_file(ic.path, "frame " + std::to_string(k) + " holds no particles");
    const double Tp = energy / mass, n_mean = mass / np, vH = std::sqrt(2.0 * Tp);
    double kinetic = 0.0;
    for (std::size_t p = 0; p < np; ++p) kinetic += fields.energy[p];
    pf.Tp = Tp;
    pf.e = kinetic / mass;
    // The particles' velocities are rescaled; their real T_p = T_p e_real/e with the real
    // energy per particle e_real = (d/2) T0 E/E(0), T0 = 1.
    start.time_scale = 1.0 / std::sqrt(Tp * 0.5 * d * std::exp(pf.ln_energy) / pf.e);
    pf.mass = n_mean / c.system.n;
    pf.momentum.assign(dd, 0.0);
    for (std::size_t p = 0; p < np; ++p)
        for (std::size_t i = 0; i < dd; ++i)
            pf.momentum[i] += g[p * dd + i] / (static_cast<double>(np) * c.system.n * vH);
    std::size_t empty = 0;
    for (std::size_t p = 0; p < np; ++p) {
        const double np_ = n[p];
        const bool hollow = !(np_ > 1e-3 * n_mean);
        empty += hollow;
        f[0][p] = std::log((hollow ? 1e-3 * n_mean : np_) / c.system.n);
        for (std::size_t i = 0; i < dd; ++i) f[1 + i][p] = hollow ? 0.0 : g[p * dd + i] / np_ / vH;
        f[dd + 1][p] = std::log(hollow || !(T[p] > 0) ? 1.0 : T[p] / Tp);
    }
    if (empty > 0)
        std::fprintf(stderr,
                     "granflow: %zu of %zu cells of %s frame %zu were empty (set to 1e-3 n0)\n",
                     empty, np, ic.path.c_str(), k);
    // The sampling noise of N_c = n V_c particles per cell (handover_filter.hpp): per-cell
    // variances averaged over the cells; that of rho = n/n0 is S(0) <rho>/(n0 V_c) whatever
    // the counts. An empty cell's velocity and temperature are set to the means and carry
    // none. The velocity's is T/(m N_c) at the gas's temperature, which is not T_p: the cells'
    // own kinetic temperatures leave out the energy of their means' sampling noise, so
    // T_p = T (1 - kappa), kappa = (non-empty cells)/N for cell averages (each cell's estimate
    // is low by (N_c - 1)/N_c), times (2/3)^d for cloud in cell (the real-space variance of
    // its weighted means of uncorrelated velocities).
    {
        const double vc = std::pow(c.system.L / grid, d);
        physics::GasModel elastic = c.hydro.model;
        elastic.alpha = 1.0;
        const double s0 = 1.0 / elastic.compressibility(c.system.phi);
        auto& nz = pf.noise;
        nz.cloud_in_cell = file.kernel == "cic" && file.M == grid;
        double occupied = 0.0, inverse_count = 0.0;
        for (std::size_t p = 0; p < np; ++p) {
            const double count = n[p] * vc;
            if (!(n[p] > 1e-3 * n_mean)) continue;
            occupied += 1.0;
            inverse_count += 1.0 / count;
            nz.log_temperature += 2.0 / (d * count);
        }
        nz.density = s0 * (n_mean / c.system.n) / (c.system.n * vc);
        // (Block averages of a finer grid: T_p is the coarse cells' own, as for cell averages.)
        const double kappa = std::min(occupied / (mass * vc), 1.0 - 1e-12) *
                             (nz.cloud_in_cell ? std::pow(2.0 / 3.0, d) : 1.0);
        nz.velocity = inverse_count / (2.0 * (1.0 - kappa));
        nz.velocity /= static_cast<double>(np);
        nz.log_temperature /= static_cast<double>(np);
    }
    return pf;
}

// Gives the state the energy `target` (per particle, units of T_H) by a uniform factor on theta
// (the k = 0 mode of b): what a start took from the flow or the log fields goes back as heat.
// Returns the means before.
FieldMeans restore_energy(const Hydrodynamics& hydro, double* state, double target,
                          const std::string& path, const std::string& too_low) {
    const auto m = field_means(hydro, state);
    if (!(target > m.flow && m.thermal > 0)) bad_file(path, too_low);
    hydro.field(state, static_cast<std::size_t>(hydro.dimension() + 1))[0] +=
        static_cast<double>(hydro.grid().real_size()) * std::log((target - m.flow) / m.thermal);
    return m;
}

// A restart state of another grid carried onto this one: each field's Fourier coefficients
// where both grids resolve the mode (below the smaller grid's Nyquist index on every axis),
// scaled by (n/n_src)^d for FFTW's unnormalised convention; zero elsewhere. The clocks and the
// booked energies are taken as they are; `s` gets the source's energies (restart_state then
// restores mass, momentum and energy on this grid).
std::vector<double> regridded(const Hydrodynamics& hydro, const ContinuumConfig& c,
                              const std::vector<double>& src, const std::string& path,
                              PeriodicStart& s) {
    HydroOptions o = c.hydro;
    o.grid = c.initial.restart_grid;
    const Hydrodynamics from(o, parallel::Communicator::single(), false); // its means only
    if (src.size() != from.size())
        bad_file(path, "restart state of " + std::to_string(src.size()) + " values, expected " +
                           std::to_string(from.size()) + " for its grid " + std::to_string(o.grid));
    const auto before = field_means(from, src.data());
    s.regrid_from = o.grid;
    s.regrid_energy = before.thermal + before.flow;
    s.regrid_flow = before.flow;
    s.first_step = 0.0; // the other grid's step limits: let the integrator choose
    const int d = hydro.dimension(), n = hydro.grid().points_per_side(), m = o.grid;
    const int keep = std::min(n, m) / 2; // |index| < keep on every axis
    const int hx = n / 2 + 1, hm = m / 2 + 1;
    const int ny = n, nz = d == 3 ? n : 1;
    const double scale = std::pow(static_cast<double>(n) / m, d);
    std::vector<double> out(hydro.size(), 0.0);
    auto signed_index = [](int j, int len) { return j <= len / 2 ? j : j - len; };
    for (std::size_t f = 0; f < hydro.field_count(); ++f) {
        const auto* a = from.field(src.data(), f);
        auto* b = hydro.field(out.data(), f);
        for (int z = 0; z < nz; ++z)
            for (int y = 0; y < ny; ++y) {
                const int iy = signed_index(y, n), iz = d == 3 ? signed_index(z, n) : 0;
                if (std::abs(iy) >= keep || std::abs(iz) >= keep) continue;
                const int sy = iy < 0 ? iy + m : iy, sz = iz < 0 ? iz + m : iz;
                for (int x = 0; x < keep; ++x)
                    b[(static_cast<std::size_t>(z) * ny + y) * hx + x] =
                        scale * a[(static_cast<std::size_t>(sz) * (d == 3 ? m : 1) + sy) * hm + x];
            }
    }
    for (std::size_t i = from.clock_index(); i < src.size(); ++i)
        out[hydro.clock_index() + (i - from.clock_index())] = src[i];
    return out;
}

// Continues from a frame of an earlier continuum.h5 (its dynamics checked by the
// configuration), on its grid or carried onto another (regridded).
PeriodicStart restart_state(const Hydrodynamics& hydro, const ContinuumConfig& c) {
    const auto& ic = c.initial;
    PeriodicStart s;
    try {
        auto file = h5::File::open(ic.path);
        auto fr = file.root().group("restart").group("frame_" + std::to_string(ic.frame));
        s.state = fr.read_doubles("state");
        {
            // The scalars after the fields by name (the frame's "scalars"; files from before
            // it held the clock, the dissipated energy and, when there were three, the
            // packed-phase store): each one this run keeps comes from its own slot, the
            // others (other dynamics, or a booking the file's run did not have) start at 0.
            const auto m = static_cast<std::size_t>(
                ic.restart_grid != 0 ? ic.restart_grid : hydro.grid().points_per_side());
            const auto dd = static_cast<std::size_t>(hydro.dimension());
            std::size_t fields = hydro.field_count() * 2 * (m / 2 + 1);
            for (std::size_t k = 1; k < dd; ++k) fields *= m;
            if (s.state.size() < fields + 2)
                bad_file(ic.path, "restart state of " + std::to_string(s.state.size()) +
                                      " values, too few for its grid " + std::to_string(m));
            std::vector<std::string> then = {"collision_clock", "dissipated"};
            if (fr.has_attribute("scalars"))
                then = split_names(fr.attribute_string("scalars"));
            else if (s.state.size() == fields + 3)
                then.push_back("packing_store");
            if (then.size() != s.state.size() - fields)
                bad_file(ic.path, "restart state of " + std::to_string(s.state.size()) +
                                      " values: " + std::to_string(s.state.size() - fields) +
                                      " after the fields of grid " + std::to_string(m) +
                                      ", but its scalars name " + std::to_string(then.size()));
            const auto now = hydro.scalar_names();
            std::vector<double> scalars(now.size(), 0.0);
            for (std::size_t i = 0; i < now.size(); ++i)
                for (std::size_t j = 0; j < then.size(); ++j)
                    if (now[i] == then[j]) scalars[i] = s.state[fields + j];
            s.state.resize(fields);
            s.state.insert(s.state.end(), scalars.begin(), scalars.end());
        }
        if (ic.restart_grid != 0 && ic.restart_grid != hydro.grid().points_per_side()) {
            s.state = regridded(hydro, c, s.state, ic.path, s);
        }
        if (s.state.size() != hydro.size())
            bad_file(ic.path, "restart state of " + std::to_string(s.state.size()) +
                                  " values, expected " + std::to_string(hydro.size()));
        s.momentum_target = fr.read_doubles("momentum_target");
        if (s.momentum_target.size() != static_cast<std::size_t>(hydro.dimension()))
            bad_file(ic.path, "restart momentum_target of " +
                                  std::to_string(s.momentum_target.size()) + " values");
        s.tau_h = fr.attribute_double("tau_H");
        s.first_step = fr.attribute_double("h_next");
        s.steps = fr.attribute_integer("steps");
        s.rhs_evaluations = fr.attribute_integer("rhs_evaluations");
        s.energy0 = fr.attribute_double("energy0");
        s.mass0 = fr.attribute_double("mass0");
        s.mass_target = fr.attribute_double("mass_target");
        s.ln_energy_offset = fr.attribute_double("ln_energy_offset");
        s.time_offset = fr.attribute_double("time_offset");
        s.time_scale = fr.attribute_double("time_scale");
        if (ic.kind == InitialKind::continuum) s.first_step = 0.0;
    } catch (const h5::Error& e) {
        bad_file(ic.path, e.what());
    }
    for (double v : s.state)
        if (!std::isfinite(v))
            bad_file(ic.path,
                     "restart frame " + std::to_string(ic.frame) + " holds a non-finite value");
    if (s.regrid_from != 0) {
        // Mass and momentum as the run had them, and its energy: what the truncation took from
        // the flow and the log fields goes to the heat, a uniform factor on theta.
        hydro.project(s.state.data(), s.mass_target, s.momentum_target);
        const double target = s.regrid_energy;
        const auto m = restore_energy(hydro, s.state.data(), target, ic.path,
                                      "regridded frame's energy below its flow energy");
        s.regrid_flow_kept = s.regrid_flow > 0 ? m.flow / s.regrid_flow : 1.0;
        s.regrid_heat = (target - m.flow - m.thermal) / target;
    }
    return s;
}

} // namespace

FieldMeans field_means(const Hydrodynamics& hydro, const double* state) {
    const int d = hydro.dimension();
    std::vector<spectral::RealField> f(hydro.field_count());
    for (std::size_t k = 0; k < f.size(); ++k) hydro.to_real(state, k, f[k]);
    const std::size_t np = f[0].size();
    FieldMeans m;
    m.momentum.assign(static_cast<std::size_t>(d), 0.0);
    for (std::size_t p = 0; p < np; ++p) {
        const double rho = std::exp(f[0][p]),
                     theta = std::exp(f[static_cast<std::size_t>(d + 1)][p]);
        m.mass += rho / np;
        m.thermal += 0.5 * d * rho * theta / np;
        for (int i = 0; i < d; ++i) {
            const double u = f[static_cast<std::size_t>(1 + i)][p];
            m.momentum[static_cast<std::size_t>(i)] += rho * u / np;
            m.flow += rho * u * u / np; // (1/2) rho u^2 v_H^2 = rho u~^2 T_H
        }
    }
    return m;
}

namespace {

// Whether the scene asks the start to filter its fields at all.
bool filters(const InitialCondition& ic) {
    return ic.filter != HandoverFilter::gaussian || ic.smoothing > 0;
}

// The start's filter as the scene chose it (handover_filter.hpp), against `noise` when known:
// the Gaussian's length in units of l0 and, with keep_unstable, k_c = max(k_perp*, k_H*) of the
// linear theory. Returns what it removed, with k and k_c in 1/sigma.
HandoverReport apply_filter(const Hydrodynamics& hydro, const ContinuumConfig& c, double* state,
                            const std::optional<SamplingNoise>& noise) {
    const auto& ic = c.initial;
    FilterSettings fs;
    fs.filter = ic.filter;
    fs.smoothing = ic.smoothing / hydro.length_unit();
    if (ic.keep_unstable && c.hydro.model.alpha < 1) {
        const LinearTheory lt(c.hydro.model, c.hydro.phi0);
        const double q = std::max(lt.q_perp_star(), lt.q_heat_star().value_or(0.0));
        fs.k_c = q * std::sqrt(lt.gamma0()) * hydro.length_unit(); // 1/sigma -> 1/l0
    }
    fs.noise = noise;
    auto report = filter_handover(hydro, state, fs);
    for (double& k : report.k) k /= hydro.length_unit();
    report.k_c /= hydro.length_unit();
    return report;
}

// The noise a fluctuating continuum keeps at its cells: the equilibrium statistics of cell
// averages over N_c = rho n0 V_c particles (docs/physics.md section 3), per cell of the
// state's fields, in the variables of SamplingNoise (T_H is the state's own: no kappa).
SamplingNoise fluctuation_noise(const Hydrodynamics& hydro, const ContinuumConfig& c,
                                const double* state) {
    const int d = hydro.dimension();
    const auto dd = static_cast<std::size_t>(d);
    spectral::RealField a, b;
    hydro.to_real(state, 0, a);
    hydro.to_real(state, dd + 1, b);
    const double vc = std::pow(c.system.L / hydro.grid().points_per_side(), d);
    const double n0vc = c.system.n * vc;
    physics::GasModel elastic = c.hydro.model;
    elastic.alpha = 1.0;
    const double s0 = 1.0 / elastic.compressibility(c.system.phi);
    SamplingNoise nz;
    const double np = static_cast<double>(a.size());
    for (std::size_t p = 0; p < a.size(); ++p) {
        const double rho = std::exp(a[p]), theta = std::exp(b[p]);
        nz.density += s0 * rho / n0vc / np;
        nz.velocity += theta / (2.0 * rho * n0vc) / np;
        nz.log_temperature += 2.0 / (d * rho * n0vc) / np;
    }
    return nz;
}

// A continuum frame run on with other dynamics, optionally filtered first (a fluctuating
// run's frame carries the cells' noise, which the deterministic equations do not resolve):
// mass, momentum and energy are kept, what the filter takes from the flow goes to the heat.
PeriodicStart continued_state(const Hydrodynamics& hydro, const ContinuumConfig& c) {
    auto s = restart_state(hydro, c);
    const auto& ic = c.initial;
    if (!filters(ic)) return s;
    double* state = s.state.data();
    const auto before = field_means(hydro, state);
    s.handover = apply_filter(hydro, c, state, fluctuation_noise(hydro, c, state));
    hydro.project(state, s.mass_target, s.momentum_target);
    (void)restore_energy(hydro, state, before.thermal + before.flow, ic.path,
                         "filtered frame's energy below its flow energy");
    return s;
}

} // namespace

PeriodicStart periodic_start(const Hydrodynamics& hydro, const ContinuumConfig& c) {
    const auto& ic = c.initial;
    if (ic.kind == InitialKind::restart) return restart_state(hydro, c);
    if (ic.kind == InitialKind::continuum) return continued_state(hydro, c);
    const auto& g = hydro.grid();
    const int d = hydro.dimension();
    PeriodicStart start;
    start.state.assign(hydro.size(), 0.0);
    double* state = start.state.data();
    std::vector<spectral::RealField> f(hydro.field_count(), g.real_field());
    ParticleFrame particles;
    const bool from_particles = ic.kind == InitialKind::file;
    if (ic.kind == InitialKind::noise)
        equilibrium_noise(hydro, c, f);
    else if (from_particles)
        particles = particle_fields(hydro, c, f, start);
    else if (ic.kind == InitialKind::mode)
        single_mode(hydro, ic, f);
    for (std::size_t k = 0; k < f.size(); ++k) hydro.from_real(f[k], k, state);
    hydro.collision_clock(state) = particles.tau;
    hydro.dissipated(state) = 0.0;
    if ((ic.kind == InitialKind::noise || from_particles) && filters(ic)) {
        // The start's filter (handover_filter.hpp). Gaussian: exp(-k^2 s^2/2) (s in units of
        // l0 on the grid), the statistics of averages over a larger volume, with no grid-scale
        // noise left for the filter; with keep_unstable only above k_c, exp(-(k^2 - k_c^2)
        // s^2/2): the shells the linear theory says grow are handed over whole. Wiener and
        // subtraction: per shell, from the frame's known sampling noise.
        start.handover = apply_filter(
            hydro, c, state, from_particles ? std::optional(particles.noise) : std::nullopt);
    }
    // Restore mass and momentum exactly: the file's (cell averages conserve both; the log, the
    // floor of empty cells, the smoothing and the dropped Nyquist modes do not), otherwise
    // <n> = n0 and zero momentum.
    hydro.project(state, from_particles ? particles.mass : 1.0,
                  from_particles ? particles.momentum
                                 : std::vector<double>(static_cast<std::size_t>(d), 0.0));
    if (from_particles) {
        // And the particles' energy: the smoothing removes the kinetic energy of grid-scale
        // velocity noise (about 1/(n V_c) of the thermal energy) and lowers the mean of
        // exp(b); both go back as heat, a uniform factor on theta (the k = 0 mode of b).
        const double mass = field_means(hydro, state).mass;
        (void)restore_energy(hydro, state, mass * particles.e / particles.Tp, ic.path,
                             "frame energy below its flow energy");
    }
    const auto m = field_means(hydro, state);
    start.energy0 = m.thermal + m.flow;
    start.mass0 = m.mass;
    // From particles: the continuum's initial energy per particle, in the particles' units,
    // over theirs at that frame (smoothing and the dropped grid modes change it a little).
    if (from_particles)
        start.ln_energy_offset =
            particles.ln_energy +
            std::log(particles.Tp * (start.energy0 / start.mass0) / particles.e);
    start.mass_target = hydro.mass(state);
    start.momentum_target = hydro.scaled_momentum(state);
    return start;
}

std::vector<double> wall_start(const WallHydrodynamics& h, const WallContinuumConfig& c) {
    auto y = h.rest_state();
    const auto& ax = h.axis(0);
    const auto& ay = h.axis(1);
    const auto nx = static_cast<std::size_t>(ax.n), ny = static_cast<std::size_t>(ay.n);
    // Wall-compatible basis along an axis: across walls cos (even fields) or sin (the normal
    // velocity, and a no-slip tangential one) of m pi x/L; along a periodic axis cos(2 pi m x/L).
    auto basis = [](const spectral::CollocationAxis& a, double x, int m, bool odd) {
        if (!a.walls()) return std::cos(2 * kPi * m * x / a.length);
        return odd ? std::sin(m * kPi * x / a.length) : std::cos(m * kPi * x / a.length);
    };
    const bool noslip = h.hcs_scaling() ? false : !c.hydro.walls.slip;
    auto odd_along = [&](std::size_t f, int axis) {
        if (f == 1) return axis == 0 || (axis == 1 && noslip); // ux: normal to x walls
        if (f == 2) return axis == 1 || (axis == 0 && noslip);
        return false;
    };
    auto add_mode = [&](std::size_t f, int mx, int my, double A, double phase_y) {
        double* v = h.field(y.data(), f);
        for (std::size_t j = 0; j < ny; ++j)
            for (std::size_t i = 0; i < nx; ++i) {
                const double bx = basis(ax, ax.x[i], mx, odd_along(f, 0));
                const double by = ay.walls()
                                      ? basis(ay, ay.x[j], my, odd_along(f, 1))
                                      : std::cos(2 * kPi * my * ay.x[j] / ay.length + phase_y);
                v[i + nx * j] += A * bx * by;
            }
    };
    const auto& ic = c.initial;
    if (ic.kind == InitialKind::mode) {
        add_mode(field_index(ic.field, 2), ic.wavevector[0], ic.wavevector[1], ic.amplitude, 0.0);
    } else if (ic.kind == InitialKind::noise) {
        // Random amplitudes of the low modes (mode numbers 1..6 across, 0..6 along) of every
        // field, with a random phase along a periodic axis; each field's rms is `amplitude`.
        Random rng(c.system.seed * 0x9E3779B97F4A7C15ull + 29);
        for (std::size_t f = 0; f < 4; ++f)
            for (int mx = 0; mx <= 6; ++mx)
                for (int my = 0; my <= 6; ++my) {
                    if (mx == 0 && my == 0) continue;
                    add_mode(f, mx, my, ic.amplitude * rng.normal() / 7.0, 2 * kPi * rng.uniform());
                }
    }
    h.impose_walls(y.data());
    return y;
}

} // namespace granflow::continuum
