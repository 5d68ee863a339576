#pragma once

namespace granflow {
inline constexpr const char* kVersion = "0.1.0";
}
