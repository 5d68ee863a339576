// The memory floor of the particle engine's access pattern (docs/particle_engine.md), in two
// synthetic event loops over a buffer of random 64-byte lines, each line read and written:
//  - independent: K lines per event whose addresses are known D events ahead (prefetched
//    then), the bound set by how many misses one core keeps in flight;
//  - staged, the engine's shape as first estimated (docs/particle_engine.md counts 6.4 missed
//    lines an event, not 17): an event names 2 records and 2 calendar lines; each record
//    names its slot rows (3 and 2 lines), the first two rows of each name 2 candidates' records
//    (8 in all): 17 lines, known in three dependent stages, fetched as the engine does
//    (records and calendar of event e + 3, the rows of e + 2 from its records, the candidates
//    of e + 1 from its rows), then event e touches all 17.
// The figure at 1 MiB (in cache) is the loops' own work; the rise above it at a buffer size is
// what memory adds to one event when the data are that large.
//
//   memory_bench [--lines K] [--ahead D] [--events E]    (defaults 17, 3, 2e6)
//   memory_bench --translation
//
// Prints, for buffers of 1 MiB to 2 GiB, medians over three passes of ns per event. With
// --translation, instead, what address translation alone adds to a load: a dependent chain
// through lines that stay in the L2 cache, spaced ever wider apart (a random event at large N
// lands on a page the TLB does not hold, whether or not its line is cached).

#include "bench_common.hpp"

#include <sys/mman.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace {

// A fixed mixing of the event and line numbers into a line index (splitmix64's finaliser).
inline std::uint64_t mix(std::uint64_t x) {
    x ^= x >> 33;
    x *= 0xff51afd7ed558ccdULL;
    x ^= x >> 33;
    x *= 0xc4ceb9fe1a85ec53ULL;
    x ^= x >> 33;
    return x;
}

// A buffer of `bytes` mapped with huge pages advised, as the engine's arrays (or refused, for
// the translation table), filled with random line indices unless the caller lays it out.
struct Buffer {
    std::uint64_t* words = nullptr;
    std::size_t bytes = 0;
    explicit Buffer(std::size_t b, bool huge = true, bool fill = true) : bytes(b) {
        void* p = mmap(nullptr, b, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
        if (p == MAP_FAILED) throw std::runtime_error("memory_bench: mmap of the buffer failed");
        madvise(p, b, huge ? MADV_HUGEPAGE : MADV_NOHUGEPAGE);
        words = static_cast<std::uint64_t*>(p);
        if (fill)
            for (std::size_t i = 0; i < b / 8; ++i) words[i] = mix(i); // random line indices
    }
    ~Buffer() { munmap(words, bytes); }
    Buffer(const Buffer&) = delete;
    Buffer& operator=(const Buffer&) = delete;
};

// ns per event over `events` events of K lines, prefetched `ahead` events early (0: none).
double pass(const Buffer& buf, int K, int ahead, long events, std::uint64_t& sink) {
    const std::uint64_t mask = buf.bytes / 64 - 1;
    auto word = [&](long e, int k) {
        return buf.words + 8 * (mix(static_cast<std::uint64_t>(e) * 64 + k) & mask);
    };
    std::uint64_t acc = sink;
    const auto t0 = std::chrono::steady_clock::now();
    for (long e = 0; e < events; ++e) {
        if (ahead > 0)
            for (int k = 0; k < K; ++k) __builtin_prefetch(word(e + ahead, k), 1);
        for (int k = 0; k < K; ++k) { // read and write each line, as an event does
            std::uint64_t* w = word(e, k);
            *w += acc & 1;
            acc += *w;
        }
    }
    const auto t1 = std::chrono::steady_clock::now();
    sink = acc;
    return std::chrono::duration<double, std::nano>(t1 - t0).count() / static_cast<double>(events);
}

// ns per event of the staged loop (the engine's three dependent stages, 17 lines an event).
double staged_pass(const Buffer& buf, long events, std::uint64_t& sink) {
    const std::uint64_t mask = buf.bytes / 64 - 1;
    std::uint64_t* w = buf.words;
    auto record = [&](long e, int k) {
        return w + 8 * (mix(static_cast<std::uint64_t>(e) * 4 + k) & mask);
    };
    auto calendar = [&](long e, int k) {
        return w + 8 * (mix(static_cast<std::uint64_t>(e) * 4 + k + 2) & mask);
    };
    auto rows = [](int k) { return k == 0 ? 3 : 2; };      // slot rows of the pair's records
    auto candidates = [](int q) { return q < 2 ? 2 : 0; }; // candidates named by a row
    auto touch = [](std::uint64_t* line, std::uint64_t& acc) {
        line[7] += acc & 1;
        acc += line[7];
    };
    std::uint64_t acc = sink;
    const auto t0 = std::chrono::steady_clock::now();
    for (long e = 0; e < events; ++e) {
        for (int k = 0; k < 2; ++k) {
            __builtin_prefetch(record(e + 3, k), 1);
            __builtin_prefetch(calendar(e + 3, k), 1);
            const std::uint64_t* r2 = record(e + 2, k); // arrived one event ago
            for (int q = 0; q < rows(k); ++q) __builtin_prefetch(w + 8 * (r2[q] & mask), 1);
            const std::uint64_t* r1 = record(e + 1, k);
            for (int q = 0; q < rows(k); ++q) {
                const std::uint64_t* row = w + 8 * (r1[q] & mask);
                for (int c = 0; c < candidates(q); ++c)
                    __builtin_prefetch(w + 8 * (row[c] & mask), 1);
            }
        }
        for (int k = 0; k < 2; ++k) {
            std::uint64_t* r = record(e, k);
            touch(r, acc);
            touch(calendar(e, k), acc);
            for (int q = 0; q < rows(k); ++q) {
                std::uint64_t* row = w + 8 * (r[q] & mask);
                touch(row, acc);
                for (int c = 0; c < candidates(q); ++c) touch(w + 8 * (row[c] & mask), acc);
            }
        }
    }
    const auto t1 = std::chrono::steady_clock::now();
    sink = acc;
    return std::chrono::duration<double, std::nano>(t1 - t0).count() / static_cast<double>(events);
}

void* volatile chain_end = nullptr;

// ns per dependent load around a cycle through `lines` lines spaced `stride` bytes apart: the
// lines (512 KiB at the default 8192) stay in the L2 cache however far apart they are, so what
// a load costs above the contiguous case is the address translation of a span of pages that
// wide. Mapped with huge pages advised or refused (huge = false), as the engine's arrays.
double translation_pass(std::size_t lines, std::size_t stride, bool huge) {
    const Buffer buf((lines * stride + (std::size_t{2} << 20) - 1) & ~((std::size_t{2} << 20) - 1),
                     huge, false);
    char* base = reinterpret_cast<char*>(buf.words);
    // A random cyclic order of the lines (Sattolo's shuffle with the fixed mixing above).
    std::vector<std::size_t> order(lines);
    for (std::size_t i = 0; i < lines; ++i) order[i] = i;
    for (std::size_t i = lines - 1; i > 0; --i) std::swap(order[i], order[mix(i) % i]);
    for (std::size_t i = 0; i < lines; ++i)
        *reinterpret_cast<void**>(base + order[i] * stride) =
            base + order[(i + 1) % lines] * stride;
    void* at = base + order[0] * stride;
    for (std::size_t i = 0; i < 2 * lines; ++i) at = *static_cast<void**>(at); // warm
    const long loads = 4000000;
    const auto t0 = std::chrono::steady_clock::now();
    for (long i = 0; i < loads; ++i) at = *static_cast<void**>(at);
    const auto t1 = std::chrono::steady_clock::now();
    chain_end = at; // used, so the loads are kept
    return std::chrono::duration<double, std::nano>(t1 - t0).count() / loads;
}

int translation_table() {
    const std::size_t lines = 8192;
    std::printf("dependent loads over %zu lines (%zu KiB, in L2) spread over a span, ns per "
                "load, medians of 3\n",
                lines, lines * 64 / 1024);
    std::printf("%12s %12s %16s %16s\n", "spacing", "span", "huge pages", "4 KiB pages");
    for (std::size_t stride : {64, 4096, 8192, 16384, 32768}) {
        std::vector<double> huge, small;
        for (int r = 0; r < 3; ++r) {
            huge.push_back(translation_pass(lines, stride, true));
            small.push_back(translation_pass(lines, stride, false));
        }
        std::printf("%10zu B %9.1f MB %16.1f %16.1f\n", stride,
                    static_cast<double>(lines * stride) / (1 << 20), granflow::bench::median(huge),
                    granflow::bench::median(small));
        std::fflush(stdout);
    }
    return 0;
}

long option(int argc, char** argv, const char* name, long fallback) {
    for (int i = 1; i + 1 < argc; ++i)
        if (std::strcmp(argv[i], name) == 0) return std::atol(argv[i + 1]);
    return fallback;
}

} // namespace

int main(int argc, char** argv) {
    for (int i = 1; i < argc; ++i)
        if (std::strcmp(argv[i], "--translation") == 0) return translation_table();
    const int K = static_cast<int>(option(argc, argv, "--lines", 17));
    const int ahead = static_cast<int>(option(argc, argv, "--ahead", 3));
    const long events = option(argc, argv, "--events", 2000000);
    if (K < 1 || K > 64 || ahead < 0 || ahead > 64 || events < 1000) {
        std::fprintf(stderr, "memory_bench: --lines in [1, 64], --ahead in [0, 64], "
                             "--events >= 1000\n");
        return 2;
    }
    std::printf("random read-modify-write lines, ns per event, medians of 3 passes\n");
    std::printf("%10s %14s %14s %14s %14s\n", "buffer", "K, no prefetch", "K, D ahead", "per line",
                "staged (17)");
    std::uint64_t sink = 0;
    for (std::size_t mb : {1, 4, 16, 64, 128, 256, 512, 1024, 2048}) {
        const Buffer buf(mb << 20);
        std::vector<double> none, pre, staged;
        for (int r = 0; r < 3; ++r) {
            none.push_back(pass(buf, K, 0, events, sink));
            pre.push_back(pass(buf, K, ahead, events, sink));
            staged.push_back(staged_pass(buf, events, sink));
        }
        const double a = granflow::bench::median(none), b = granflow::bench::median(pre);
        std::printf("%7zu MB %14.1f %14.1f %14.2f %14.1f\n", mb, a, b, b / K,
                    granflow::bench::median(staged));
        std::fflush(stdout);
    }
    std::printf("checksum %llu\n", static_cast<unsigned long long>(sink)); // keeps the work
    return 0;
}
