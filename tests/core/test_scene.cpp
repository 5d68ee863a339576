#include "granflow/scene.hpp"
#include "granflow/system_config.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>

using granflow::InputError;
using granflow::Scene;

namespace {
std::string message_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const InputError& e) {
        return e.what();
    }
    return "";
}
const char* kScene = R"([system]
dimension = 2
N = 100
L = 20
alpha = 0.9

[run]
tau_end = 5.0
)";
} // namespace

TEST(Scene, ReadsTypedValuesAndFallbacks) {
    const auto s = Scene::from_string(kScene, "a.toml");
    EXPECT_EQ(s.get_int("system.N"), 100);
    EXPECT_DOUBLE_EQ(s.get_double("system.L"), 20.0); // integer accepted as a number
    EXPECT_DOUBLE_EQ(s.get_double("run.tau_end"), 5.0);
    EXPECT_DOUBLE_EQ(s.get_double("run.missing", 7.0), 7.0);
    EXPECT_EQ(s.get_string("run.kind", "particles"), "particles");
}

TEST(Scene, UnknownKeyIsAnErrorWithFileLineAndKey) {
    const auto s = Scene::from_string(std::string(kScene) + "tua_end = 3\n", "a.toml");
    (void)granflow::read_system(s, true);
    s.get_double("run.tau_end");
    const auto msg = message_of([&] { s.finish(); });
    EXPECT_EQ(msg,
              "a.toml:9: run.tua_end = 3: unknown key (misspelt, or not used by this kind of run)");
}

TEST(Scene, WrongTypeAndMissingKeysNameTheKey) {
    const auto s = Scene::from_string("[system]\ndimension = \"two\"\n", "b.toml");
    EXPECT_EQ(message_of([&] { s.get_int("system.dimension"); }),
              "b.toml:2: system.dimension = \"two\": expected an integer");
    EXPECT_EQ(message_of([&] { s.get_double("run.tau_end"); }),
              "b.toml: run.tau_end: missing required key");
}

TEST(Scene, SyntaxErrorIsOneLine) {
    const auto msg = message_of([] { Scene::from_string("[system\nN = 3\n", "c.toml"); });
    EXPECT_NE(msg.find("c.toml"), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
}

TEST(Scene, SetOverridesAndCreatesKeys) {
    const auto s = Scene::from_string(
        kScene, "a.toml", {"system.N=400", "run.kind=particles", "observables.fields_grid=8"});
    EXPECT_EQ(s.get_int("system.N"), 400);
    EXPECT_EQ(s.get_string("run.kind"), "particles"); // bare word taken as a string
    EXPECT_EQ(s.get_int("observables.fields_grid"), 8);
    EXPECT_NE(s.effective_text().find("400"), std::string::npos);
    EXPECT_NE(message_of([] { Scene::from_string(kScene, "a.toml", {"novalue"}); }), "");
}

TEST(Scene, SystemValidationNamesTheKeyAndValue) {
    auto bad = [](const std::string& replace_from, const std::string& replace_to) {
        std::string text = kScene;
        text.replace(text.find(replace_from), replace_from.size(), replace_to);
        const auto s = Scene::from_string(text, "d.toml");
        return message_of([&] { granflow::read_system(s, true); });
    };
    EXPECT_EQ(bad("alpha = 0.9", "alpha = 1.5"),
              "d.toml:5: system.alpha = 1.5: restitution must lie in (0, 1]");
    EXPECT_EQ(bad("N = 100", "N = 1"), "d.toml:3: system.N = 1: need at least 2 particles");
    EXPECT_EQ(bad("L = 20", "L = -3"), "d.toml:4: system.L = -3: box side must be positive");
    EXPECT_EQ(bad("dimension = 2", "dimension = 4"),
              "d.toml:2: system.dimension = 4: must be 2 or 3");
    EXPECT_NE(bad("L = 20", "phi = 0.3\nL = 20"), ""); // both L and phi
    const auto ok = granflow::read_system(Scene::from_string(kScene), true);
    EXPECT_NEAR(ok.phi, 100 * 0.785398163397448 / 400, 1e-12);
    EXPECT_DOUBLE_EQ(ok.alpha, 0.9);
}

// Inputs that crashed, hung or echoed garbage with the previous parser: each is a one-line
// InputError naming the scene and the position, quickly.
TEST(Scene, HostileInputsAreOneLineErrors) {
    auto refused = [](const std::string& text) {
        const auto m = message_of([&] { (void)Scene::from_string(text, "bad.toml"); });
        EXPECT_EQ(m.rfind("bad.toml", 0), 0u) << m;
        EXPECT_EQ(m.find('\n'), std::string::npos) << m;
        for (unsigned char c : m) EXPECT_TRUE(c >= 0x20 && c < 0x7f) << m; // escaped, printable
        return m;
    };
    // A 3-byte literal string holding an invalid UTF-8 byte (a heap overflow in toml11 3.7).
    EXPECT_NE(refused("'\xA0'").find("utf-8"), std::string::npos);
    // Nesting deeper than the parser allows: arrays and inline tables (stack overflows before).
    EXPECT_NE(refused("a = " + std::string(20000, '[') + std::string(20000, ']')).find("depth"),
              std::string::npos);
    std::string tables;
    for (int i = 0; i < 5000; ++i) tables += "x = {";
    refused(tables);
    // Characters toml++ 3.3 classifies through undefined behaviour (found by
    // tests/fuzz/fuzz_scene): refused outside comments, with their code point.
    EXPECT_NE(refused("\xEF\xBB\x9F# a comment\nx = 1").find("U+FEDF"), std::string::npos);
    EXPECT_NE(refused("L = 126\"0\"\"0\xC3\xA9 \n").find("U+00E9"), std::string::npos);
    // In comments they are harmless (phi, accents); other characters pass in strings; a
    // leading byte-order mark is fine.
    EXPECT_EQ(Scene::from_string("\xEF\xBB\xBF# \xCF\x86 = 0.25, \xC3\xA9\nx = \"\xE2\x82\xAC\"\n",
                                 "ok.toml")
                  .get_string("x"),
              "\xE2\x82\xAC");
    // Binary garbage is shown escaped, never raw.
    std::string binary = "a = \"";
    for (int c = 1; c < 256; ++c) binary += static_cast<char>(c);
    refused(binary);
    // More than a scene could ever hold.
    refused(std::string(2u << 20, '#'));
    // 100000 array entries parse in linear time (16 s before): well under a second here.
    std::string many = "[observables]\nfields_tau = [";
    for (int i = 0; i < 100000; ++i) many += std::to_string(i) + ".5,";
    many += "1.0]\n";
    const auto t0 = std::chrono::steady_clock::now();
    const auto s = Scene::from_string(many, "many.toml");
    EXPECT_EQ(s.get_doubles("observables.fields_tau", {}).size(), 100001u);
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 5.0);
    // A directory given as the scene.
    EXPECT_NE(message_of([] { (void)Scene::from_file("/tmp"); }).find("is a directory"),
              std::string::npos);
}

// The effective scene (stored in every output, read back by the analysis) is TOML that parses
// to the same values: small and extreme floats in arrays, escaped strings, nested tables,
// --set overrides.
TEST(Scene, EffectiveTextRoundTrips) {
    const auto s = Scene::from_string(R"(top = 1
[observables]
fields_tau = [0.0, 0.05, 1e-300, 2.5, inf]
[continuum]
transport = "a \"quoted\" \\ name"
[continuum.initial]
kind = "noise"
smoothing = 8.0
)",
                                      "rt.toml", {"system.alpha=0.9", "run.kind=continuum"});
    const auto t = Scene::from_string(s.effective_text(), "effective.toml");
    EXPECT_EQ(t.get_int("top"), 1);
    const auto taus = t.get_doubles("observables.fields_tau", {});
    ASSERT_EQ(taus.size(), 5u);
    EXPECT_EQ(taus[1], 0.05);
    EXPECT_EQ(taus[2], 1e-300);
    EXPECT_TRUE(std::isinf(taus[4]));
    EXPECT_EQ(t.get_string("continuum.transport"), "a \"quoted\" \\ name");
    EXPECT_EQ(t.get_string("continuum.initial.kind"), "noise");
    EXPECT_EQ(t.get_double("continuum.initial.smoothing"), 8.0);
    EXPECT_EQ(t.get_double("system.alpha"), 0.9);
    EXPECT_EQ(t.get_string("run.kind"), "continuum");
}
