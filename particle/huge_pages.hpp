#pragma once
// An allocator for the engine's large arrays that asks Linux for transparent huge pages.
//
// Why: a 10^6-disk engine holds ~150 MB, and the first touch of each 4 KiB page is a page
// fault. At N = 10^6 the faults were a fifth of the setup (positions, engine, first
// predictions); with 2 MiB pages they are 512 times fewer (docs/particle_engine.md). The
// kernel grants huge pages only to a region advised (madvise MADV_HUGEPAGE) before it is
// touched and aligned to 2 MiB, which std::allocator does not do. Where the system has
// transparent huge pages disabled, or on other systems, the advice is ignored and the memory
// is ordinary; nothing else changes (the event loop's speed did not change with huge pages on
// this machine: its cost is the memory's latency, not the TLB).
//
// Arrays below kMinBytes come from std::allocator.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace granflow::particle {

template <class T>
struct HugePageAllocator {
    using value_type = T;
    static constexpr std::size_t kHugePage = std::size_t{2} << 20;
    static constexpr std::size_t kMinBytes = 2 * kHugePage;

    HugePageAllocator() = default;
    template <class U>
    HugePageAllocator(const HugePageAllocator<U>&) noexcept {}

    T* allocate(std::size_t n) {
        const std::size_t bytes = n * sizeof(T);
#if defined(__linux__)
        if (bytes >= kMinBytes) {
            // Map a huge page more than needed, keep the 2 MiB-aligned part, advise it.
            const std::size_t size = rounded(bytes);
            void* raw = mmap(nullptr, size + kHugePage, PROT_READ | PROT_WRITE,
                             MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
            if (raw == MAP_FAILED) throw std::bad_alloc();
            const auto begin = reinterpret_cast<std::uintptr_t>(raw);
            const std::uintptr_t aligned = (begin + kHugePage - 1) & ~(kHugePage - 1);
            if (aligned > begin) munmap(raw, aligned - begin);
            const std::uintptr_t end = begin + size + kHugePage;
            if (end > aligned + size)
                munmap(reinterpret_cast<void*>(aligned + size), end - (aligned + size));
            void* p = reinterpret_cast<void*>(aligned);
            madvise(p, size, MADV_HUGEPAGE); // advice: ignored where unavailable
            return static_cast<T*>(p);
        }
#endif
        return std::allocator<T>{}.allocate(n);
    }

    void deallocate(T* p, std::size_t n) noexcept {
#if defined(__linux__)
        if (n * sizeof(T) >= kMinBytes) {
            munmap(p, rounded(n * sizeof(T)));
            return;
        }
#endif
        std::allocator<T>{}.deallocate(p, n);
    }

    friend bool operator==(const HugePageAllocator&, const HugePageAllocator&) {
        return true;
    }

  private:
    static std::size_t rounded(std::size_t bytes) {
        return (bytes + kHugePage - 1) / kHugePage * kHugePage;
    }
};

// A vector of the engine's large arrays.
template <class T>
using HugeVector = std::vector<T, HugePageAllocator<T>>;

} // namespace granflow::particle
