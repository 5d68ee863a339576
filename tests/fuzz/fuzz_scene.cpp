// libFuzzer harness: any bytes as a scene, with and without a --set override, read by the
// strict scene reader, its effective text read back, and the [system] / [boundary] readers. Bad
// input must end in InputError; anything else (a crash, a sanitizer report, another exception) is a
// defect.

#include "granflow/scene.hpp"
#include "granflow/system_config.hpp"

#include <cstddef>
#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    // The first line, if short, doubles as a --set override.
    const auto nl = text.find('\n');
    std::vector<std::string> overrides;
    if (nl != std::string::npos && nl < 64) overrides.push_back(text.substr(0, nl));
    for (const auto& o : {std::vector<std::string>{}, overrides}) {
        try {
            const auto scene = granflow::Scene::from_string(text, "fuzz.toml", o);
            // What every output stores must parse again.
            (void)granflow::Scene::from_string(scene.effective_text(), "effective.toml");
            (void)scene.get_string("run.kind", "particles");
            (void)scene.get_numbers("continuum.grid", {32.0});
            (void)scene.get_doubles("observables.fields_tau", {});
            const auto system = granflow::read_system(scene, false);
            (void)granflow::read_walls(scene, system.dimension);
            scene.finish();
        } catch (const granflow::InputError&) {
        }
    }
    return 0;
}
