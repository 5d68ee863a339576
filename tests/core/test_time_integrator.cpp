// Each integrator's measured order of convergence within 0.3 of its nominal order on a smooth
// nonlinear problem: a damped pendulum y0' = y1 + lambda y0, y1' = -sin(y0) + lambda y1, with
// lambda y treated implicitly by the ImEx methods through the same kind of direct solve the
// continuum solver uses. The order comes from three step sizes (Richardson), so no exact
// solution is needed. The logistic equation below checks the adaptive mode against its exact
// solution.

#include "granflow/continuum/time_integrator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

using namespace granflow::continuum;

namespace {
const double lambdas[2] = {-2.0, -0.5};
const double y0s[2] = {1.5, 0.7};

double exact(int i, double t) {
    const double l = lambdas[i], y0 = y0s[i];
    return l * y0 * std::exp(l * t) / (l + y0 * (std::exp(l * t) - 1.0));
}

std::vector<double> pendulum(const std::string& method, double h) {
    const double damping = -0.3;
    IntegratorConfig c;
    c.method = parse_method(method);
    c.fixed_step = h;
    const bool imex = is_imex(c.method);
    TimeIntegrator::Rhs fe = [imex, damping](double, const double* y, double* f) {
        const double l = imex ? 0.0 : damping;
        f[0] = y[1] + l * y[0];
        f[1] = -std::sin(y[0]) + l * y[1];
    };
    TimeIntegrator::Rhs fi = [damping](double, const double* y, double* f) {
        f[0] = damping * y[0];
        f[1] = damping * y[1];
    };
    TimeIntegrator::LinearSolve solve = [damping](double gamma, const double* b, double* x) {
        x[0] = b[0] / (1.0 - gamma * damping);
        x[1] = b[1] / (1.0 - gamma * damping);
    };
    TimeIntegrator integ(2, c, fe, imex ? fi : TimeIntegrator::Rhs{},
                         imex ? solve : TimeIntegrator::LinearSolve{});
    const double start[2] = {2.0, 0.0};
    integ.reset(0.0, start);
    std::vector<double> y(2);
    integ.advance_to(4.0, y.data());
    return y;
}
} // namespace

TEST(TimeIntegrator, MeasuredOrdersMatchNominalOrders) {
    for (const char* m : {"erk2", "erk3", "erk4", "erk5", "imex3", "imex4", "imex5"}) {
        const double h = nominal_order(parse_method(m)) >= 5 ? 0.1 : 0.05;
        const auto a = pendulum(m, h), b = pendulum(m, h / 2), c = pendulum(m, h / 4);
        const double d1 = std::hypot(a[0] - b[0], a[1] - b[1]);
        const double d2 = std::hypot(b[0] - c[0], b[1] - c[1]);
        const double order = std::log2(d1 / d2);
        EXPECT_NEAR(order, nominal_order(parse_method(m)), 0.3)
            << m << ": differences " << d1 << ", " << d2;
    }
}

TEST(TimeIntegrator, AdaptiveStepsMeetTheTolerance) {
    IntegratorConfig c;
    c.method = Method::imex4;
    c.rtol = 1e-8;
    c.atol = 1e-12;
    TimeIntegrator integ(
        2, c,
        [](double, const double* y, double* f) {
            for (int i = 0; i < 2; ++i) f[i] = -y[i] * y[i];
        },
        [](double, const double* y, double* f) {
            for (int i = 0; i < 2; ++i) f[i] = lambdas[i] * y[i];
        },
        [](double gamma, const double* b, double* x) {
            for (int i = 0; i < 2; ++i) x[i] = b[i] / (1.0 - gamma * lambdas[i]);
        });
    integ.reset(0.0, y0s);
    double y[2];
    integ.advance_to(3.0, y);
    EXPECT_NEAR(y[0], exact(0, 3.0), 1e-6);
    EXPECT_NEAR(y[1], exact(1, 3.0), 1e-6);
    EXPECT_GT(integ.steps(), 3);
    EXPECT_GT(integ.rhs_evaluations(), integ.steps());
}

TEST(TimeIntegrator, ErrorsInTheRightHandSideStopTheRunWithTheirMessage) {
    IntegratorConfig c;
    c.method = Method::erk3;
    TimeIntegrator integ(1, c, [](double t, const double*, double* f) {
        if (t > 0.5) throw std::runtime_error("density lost positivity");
        f[0] = 1.0;
    });
    const double y0 = 0.0;
    integ.reset(0.0, &y0);
    double y;
    try {
        integ.advance_to(1.0, &y);
        FAIL();
    } catch (const std::runtime_error& e) {
        EXPECT_STREQ(e.what(), "density lost positivity");
    }
    EXPECT_THROW(parse_method("rk99"), std::invalid_argument);
    EXPECT_EQ(to_string(parse_method("imex4")), "imex4");
}

// A step budget spent before the output time stops the run with the budget and the step size
// it had fallen to (a slow collapse is told apart from a failed step).
TEST(TimeIntegrator, SpentStepBudgetNamesItselfAndTheStepSize) {
    IntegratorConfig c;
    c.method = Method::erk3;
    c.max_steps = 50;
    c.fixed_step = 1e-3; // 1000 steps to t = 1
    TimeIntegrator integ(1, c, [](double, const double*, double* f) { f[0] = 1.0; });
    const double y0 = 0.0;
    integ.reset(0.0, &y0);
    double y;
    std::string message;
    try {
        integ.advance_to(1.0, &y);
    } catch (const IntegrationError& e) {
        message = e.what();
    }
    EXPECT_NE(message.find("more than 50 steps before the next output time"), std::string::npos)
        << message;
    EXPECT_NE(message.find("fallen to 0.001"), std::string::npos) << message;
}
