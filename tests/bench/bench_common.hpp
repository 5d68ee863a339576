#pragma once
// What the benchmark programs share: medians and this process's resident memory.

#include <algorithm>
#include <fstream>
#include <string>
#include <vector>

namespace granflow::bench {

inline double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

// VmRSS of this process in kB (Linux).
inline long rss_kb() {
    std::ifstream in("/proc/self/status");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
    return 0;
}

} // namespace granflow::bench
