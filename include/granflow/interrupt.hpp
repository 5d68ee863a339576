#pragma once
// Ctrl-C (SIGINT) and SIGTERM end a long run cleanly: the loops finish the chunk they are in,
// write their outputs as usual (marked "interrupted") and the program exits with code 130.

#include <atomic>

namespace granflow {

void install_interrupt_handlers();
bool interrupted();

} // namespace granflow
