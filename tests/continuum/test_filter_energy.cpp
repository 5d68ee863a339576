// The spectral filter's energy (hydrodynamics.hpp, filter_energy): the booked rate against
// the change of the grid's energy that filtering the tendency makes, measured by central
// differences of that energy along the filtered and the unfiltered tendencies; where it is
// booked and where not.

#include "periodic_options.hpp"

#include "granflow/continuum/hydrodynamics.hpp"
#include "granflow/continuum/initial_fields.hpp"
#include "granflow/random.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

using namespace granflow;
using namespace granflow::continuum;

namespace {

HydroOptions options(double filter_order, double packing) {
    HydroOptions o = test_setup::periodic_box();
    o.filter_order = filter_order;
    o.packing_pressure = packing;
    return o;
}

// A rough state: independent values at every point (density within a factor 1.5, flow of
// half the thermal speed, temperature within a factor 1.5), so that the filter has much to do.
std::vector<double> rough_state(const Hydrodynamics& h, std::uint64_t seed) {
    std::vector<double> y(h.size(), 0.0);
    Random rng(seed);
    spectral::RealField f;
    h.to_real(y.data(), 0, f); // the n-grid's size
    for (std::size_t k = 0; k < h.field_count(); ++k) {
        const double amplitude = (k == 0 || k + 1 == h.field_count()) ? 0.4 : 0.5;
        for (double& v : f) v = amplitude * (2.0 * rng.uniform() - 1.0);
        h.from_real(f, k, y.data());
    }
    return y;
}

// The grid's energy E = <rho (u~^2 + (d/2) theta)> (field_means) at y + t v.
double energy_along(const Hydrodynamics& h, const std::vector<double>& y,
                    const std::vector<double>& v, double t) {
    std::vector<double> z(y);
    for (std::size_t i = 0; i < h.clock_index(); ++i) z[i] += t * v[i];
    const auto m = field_means(h, z.data());
    return m.thermal + m.flow;
}

double rate_along(const Hydrodynamics& h, const std::vector<double>& y,
                  const std::vector<double>& v) {
    const double t = 1e-5;
    return (energy_along(h, y, v, t) - energy_along(h, y, v, -t)) / (2 * t);
}

} // namespace

// dE/dtau_H along the filtered tendency minus that along the unfiltered one is what the filter
// does to the energy; the booked tendency of filter_energy is minus that (filter_energy = 0 in
// the state, so its own zeta* F term vanishes). With the packed-phase pressure on the booking
// sits after its store.
TEST(FilterEnergy, BookedRateIsTheFiltersChangeOfTheGridEnergy) {
    for (double packing : {0.0, 30.0}) {
        const Hydrodynamics filtered(options(36.0, packing)), plain(options(0.0, packing));
        ASSERT_TRUE(filtered.books_filter());
        ASSERT_FALSE(plain.books_filter());
        ASSERT_EQ(filtered.scalar_count(), plain.scalar_count() + 1);
        EXPECT_EQ(filtered.scalar_names().back(), "filter_energy");
        const auto y = rough_state(filtered, 7);
        std::vector<double> with(filtered.size()), without(plain.size());
        filtered.rhs(y.data(), with.data());
        const std::vector<double> y_plain(y.begin(), y.begin() + static_cast<long>(plain.size()));
        plain.rhs(y_plain.data(), without.data());
        const double change = rate_along(filtered, y, with) - rate_along(filtered, y, without);
        const double booked = -with[filtered.filter_index()];
        // The filter has work to do here: a change well above the differences' round-off.
        EXPECT_GT(std::abs(change), 1e-3 * std::abs(rate_along(filtered, y, without)))
            << "packing " << packing;
        EXPECT_NEAR(booked, change, 1e-6 * std::abs(change)) << "packing " << packing;
        // The rest of the tendency is the unfiltered form's times the filter: the clock and
        // the dissipation are untouched by the booking.
        for (std::size_t i = filtered.clock_index(); i < plain.size(); ++i)
            EXPECT_EQ(with[i], without[i]) << "scalar " << i - filtered.clock_index();
    }
}

// No filter, no booking; the linearised equations book no energy at all.
TEST(FilterEnergy, NotBookedWithoutAFilterOrForTheLinearisedEquations) {
    EXPECT_FALSE(Hydrodynamics(options(0.0, 0.0)).books_filter());
    auto lin = options(36.0, 0.0);
    lin.linearised = true;
    const Hydrodynamics linear(lin);
    EXPECT_FALSE(linear.books_filter());
    EXPECT_EQ(linear.scalar_count(), 2u);
}
