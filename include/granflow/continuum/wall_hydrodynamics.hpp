#pragma once
// The nonlinear granular hydrodynamics of hydrodynamics.hpp (same unknowns a = ln(n/n0),
// u~, b = ln theta, same pointwise terms, local_terms.hpp) between walls, in 2D: a
// Chebyshev-Gauss-Lobatto collocation across each axis that has walls and Fourier collocation
// along the periodic one (spectral/collocation.hpp). The state holds the values at the points.
//
// Wall conditions (docs/physics.md section 7), imposed at the boundary points:
//   every wall:      normal velocity 0 (value fixed, tendency 0);
//   specular wall:   zero normal gradients of a, b and the tangential velocity (the gradients
//                    the pointwise terms see are set to 0 there, so the shear stress and heat
//                    flux through the wall vanish consistently in every term);
//   thermal wall:    b = ln(T_w/T0) fixed, or with boundary.temperature_jump the
//                    Maxwell-Smoluchowski jump T - T_w = zeta_T dT/dn (a Robin condition,
//                    imposed like the Neumann ones through the gradient); tangential velocity 0
//                    (no slip) or, with boundary.slip, zero normal gradient (no shear stress);
//                    the heat flux is free and is integrated as the walls' heat.
// Density has no wall condition (the continuity equation's characteristics are tangent there).
//
// Scaling: with thermal walls there is no homogeneous cooling state, so the reference is fixed
// (T0 = 1, time tau_H = omega0 t); with specular walls only, HCS-scaled as the periodic solver
// (so the linear theory's rates apply unchanged to wall-bounded modes). The last four
// unknowns are the collision clock, the dissipated energy W, the walls' heat Q and the energy F
// the filter took from the free points' tendencies (per particle, units of T0 or T_H; F as
// in the periodic solver, hydrodynamics.hpp filter_energy, here at no cost since the filter
// acts on the points): E + W - Q + F = E(0) in the fixed scaling, (E + W + F) T_H = E(0) in the
// HCS one.

#include "granflow/continuum/local_terms.hpp"
#include "granflow/physics/gas_model.hpp"
#include "granflow/spectral/collocation.hpp"
#include "granflow/system.hpp"

#include <array>
#include <memory>
#include <vector>

namespace granflow::continuum {

struct WallHydroOptions {
    physics::GasModel model;
    double phi0 = 0.25;
    double L = 100.0; // box side in sigma (walls at 0 and L)
    // Per axis: Chebyshev intervals across walls (grid + 1 points), Fourier points along a
    // periodic axis (a channel's profiles need few).
    std::array<int, 2> grid{32, 32};
    double filter_order = 36.0;
    // TC model: collisions within tc mean free times (at the gas's current temperature) of a
    // partner's last one are elastic (local_terms.hpp); 0 switches it off.
    double tc = 0.0;
    bool mu_term = true;
    bool viscous_heating = true;
    bool cooling = true;
    bool energy_equation = true;
    WallConfig walls; // boundary.kind channel or box; temperatures in units of T0
};

class WallHydrodynamics {
  public:
    explicit WallHydrodynamics(const WallHydroOptions& options);

    static constexpr int kDimension = 2;
    bool hcs_scaling() const { return hcs_; }
    double length_unit() const { return units_.l0; } // l0 in sigma
    double zeta_star() const { return units_.zeta_star; }
    const spectral::CollocationAxis& axis(int k) const {
        return axis_[static_cast<std::size_t>(k)];
    }
    std::size_t points() const { return np_; }    // nx * ny, x fastest
    std::size_t field_count() const { return 4; } // a, ux, uy, b
    std::size_t size() const { return 4 * np_ + 4; }
    double* field(double* y, std::size_t f) const { return y + f * np_; }
    const double* field(const double* y, std::size_t f) const { return y + f * np_; }
    double& collision_clock(double* y) const { return y[4 * np_]; }
    double& dissipated(double* y) const { return y[4 * np_ + 1]; }
    double& wall_heat(double* y) const { return y[4 * np_ + 2]; }
    double& filter_energy(double* y) const { return y[4 * np_ + 3]; }
    double wall_b(std::size_t w) const { return wall_b_[w]; } // ln(T_w/T0) (thermal walls)

    // The uniform state that meets the wall conditions: rho = 1, u = 0, b the walls'
    // (linear between two thermal walls of an axis, uniform from a single one, 0 without).
    std::vector<double> rest_state() const;
    // Sets the fixed boundary values (normal velocity 0, no-slip tangential 0, thermal b) in y.
    void impose_walls(double* y) const;
    void rhs(const double* y, double* ydot) const;
    long rhs_evaluations() const { return evaluations_; }

    // ImEx split, as in the periodic solver: the implicit part is constant-coefficient
    // diffusion, c_u lap u and c_b lap b, with the walls' conditions built into the
    // second-derivative matrices (fixed values: rows of zeros; Neumann-type walls: D Z D with
    // the wall gradients zeroed; jump walls: a Robin row); the explicit part is the rest.
    // (I - gamma L) x = r is solved directly (Bartels-Stewart): the free block of each axis'
    // operator is brought to complex Schur form once, so a solve is a few dense products and
    // triangular solves per field. The coefficients are the largest local ones of the state given
    // to set_implicit_coefficients (an implicit part at least as diffusive as the true one keeps
    // the explicit remainder from limiting the step); call it before integrating and whenever
    // the integrator is reset.
    void set_implicit_coefficients(const double* y);
    void explicit_rhs(const double* y, double* ydot) const;
    void implicit_rhs(const double* y, double* ydot) const;
    void solve_implicit(double gamma, const double* b, double* x) const;

    // Volume averages by the axes' quadratures (Clenshaw-Curtis across walls).
    double mean(const std::vector<double>& values) const;
    double mass(const double* y) const;                                // <rho>
    void energy(const double* y, double& thermal, double& flow) const; // per <rho>, units T_ref
    std::array<double, 2> momentum(const double* y) const;             // <rho u~>
    // A uniform shift of a that restores the mass (log variables do not conserve it exactly).
    void project(double* y, double mass_target) const;

  private:
    WallHydroOptions o_;
    std::array<spectral::CollocationAxis, 2> axis_;
    std::size_t nx_, ny_, np_;
    bool hcs_;
    ReducedUnits units_; // n0, omega0, l0 and the coefficient scales (local_terms.hpp)
    double volume_;
    std::array<double, 4> wall_b_{};
    mutable LocalConstants local_; // tc_rate follows the state (the TC model)
    std::vector<double> wxy_;      // quadrature weight of each point
    std::vector<double> fixed_;    // values of ux, uy, b the walls fix (NaN where free)
    mutable long evaluations_ = 0;
    struct Implicit; // the diagonalised operators (Eigen types, in the .cpp)
    std::shared_ptr<Implicit> implicit_;
    // All operators (y = nullptr), or those that depend on the state y (jump walls' b).
    void build_implicit(const double* y = nullptr);
    mutable std::vector<std::vector<double>> work_; // gradients, outputs, scratch
    mutable std::vector<double> linear_;            // L y in explicit_rhs
    void dx(const double* in, double* out) const;   // d/dx along the x lines
    void dy(const double* in, double* out) const;   // d/dy along the y lines
    void filter(double* inout, double* tmp) const;
    // The normal gradient of b at the points of wall (axis, side) from the temperature jump.
    void jump_gradient(const double* y, int axis, std::size_t side, double* grad_b) const;
    double jump_length(double rho) const; // zeta_T in sigma at density n0 rho
};

} // namespace granflow::continuum
