#pragma once
// Bad input: a malformed scene, an unknown key, an unphysical value, a file that is not what
// it should be. The program prints the message on one line and exits with code 2.

#include <stdexcept>

namespace granflow {

struct InputError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

} // namespace granflow
